"""The installed packages: ament index, data files, executables; a colcon build.

`colcon test` of a built copy is its own step of `make test` (`make colcon-test`).

What package.xml must declare is each package's own test/test_package_xml.py.
"""

import importlib.util
import os
from pathlib import Path
import shutil
import subprocess
import sys
import sysconfig
import xml.etree.ElementTree as ET

from ament_index_python.packages import get_package_prefix, get_package_share_directory
import pytest

REPO = Path(__file__).resolve().parents[1]
SRC = REPO / 'src'

# package -> executables `ros2 run <package> <exe>` finds in <prefix>/lib/<package>/
EXECUTABLES = {
    'mission_common': [],
    'task_server': ['task_server'],
    'agent_sim': ['agent'],
    'mission_planner': ['planner', 'mission', 'mission-planner'],
    'mission_dashboard': ['dashboard'],
}
PACKAGES = list(EXECUTABLES)
PACKAGE_EXES = [(pkg, exe) for pkg, exes in EXECUTABLES.items() for exe in exes]
# console scripts pip puts in <venv>/bin
CONSOLE_SCRIPTS = [exe for _, exe in PACKAGE_EXES]

STALE = 'installed copy differs from the source tree: run `make install`'



def run_help(cmd, env=None):
    cmd = [str(c) for c in cmd] + ['--help']
    proc = subprocess.run(
        cmd,
        stdin=subprocess.DEVNULL,
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )
    output = proc.stdout + proc.stderr
    shown = ' '.join(cmd)
    assert proc.returncode == 0, f'`{shown}` exited {proc.returncode}:\n{output}'
    assert 'usage' in output.lower(), f'`{shown}` printed no usage:\n{output}'


def env_without_venv_on_path():
    """Environment whose PATH lacks this interpreter's bin/: wrappers must find it themselves."""
    env = dict(os.environ)
    scripts = os.path.realpath(sysconfig.get_path('scripts'))
    env['PATH'] = os.pathsep.join(
        p for p in env.get('PATH', '').split(os.pathsep) if p and os.path.realpath(p) != scripts
    )
    return env


def site_packages(prefix):
    version = f'python{sys.version_info.major}.{sys.version_info.minor}'
    return Path(prefix) / 'lib' / version / 'site-packages'


def package_files(pkg):
    """(source file, path relative to the install prefix) for what setup.py installs."""
    src = SRC / pkg
    pairs = [(src / 'package.xml', Path('share', pkg, 'package.xml'))]
    for pattern in ['config/*.yaml', 'config/missions/*.yaml', 'launch/*.launch.py',
                    'lint/*.toml', 'rviz/*.rviz']:
        pairs += [(f, Path('share', pkg, f.relative_to(src))) for f in sorted(src.glob(pattern))]
    lib = site_packages('.')
    patterns = ['**/*.py'] + {'mission_planner': ['policies/*.npz'],
                              'mission_dashboard': ['static/*']}.get(pkg, [])
    for pattern in patterns:
        for f in sorted((src / pkg).glob(pattern)):
            pairs.append((f, lib / pkg / f.relative_to(src / pkg)))
    return pairs


@pytest.mark.parametrize('pkg', PACKAGES)
def test_package_in_ament_index(pkg):
    prefix = Path(get_package_prefix(pkg))
    share = Path(get_package_share_directory(pkg))
    assert share == prefix / 'share' / pkg
    manifest = ET.parse(share / 'package.xml').getroot()
    assert manifest.get('format') == '3'
    assert manifest.findtext('name') == pkg
    assert manifest.findtext('export/build_type') == 'ament_python'


@pytest.mark.parametrize('pkg', PACKAGES)
def test_installed_files_match_source(pkg):
    prefix = Path(get_package_prefix(pkg))
    for source, rel in package_files(pkg):
        installed = prefix / rel
        assert installed.is_file(), f'{installed} missing; {STALE}'
        assert installed.read_bytes() == source.read_bytes(), f'{installed}: {STALE}'


@pytest.mark.parametrize(('pkg', 'exe'), PACKAGE_EXES)
def test_ros2_run_executable(pkg, exe):
    path = Path(get_package_prefix(pkg)) / 'lib' / pkg / exe
    assert path.is_file(), f'{path} missing (where `ros2 run {pkg} {exe}` looks)'
    assert os.access(path, os.X_OK), f'{path} is not executable'
    run_help([path], env=env_without_venv_on_path())


@pytest.mark.parametrize('name', CONSOLE_SCRIPTS)
def test_console_script(name):
    path = Path(sysconfig.get_path('scripts')) / name
    assert path.is_file(), f'{path} missing'
    assert os.access(path, os.X_OK), f'{path} is not executable'
    run_help([path])


def run_colcon(workspace, env, *args, timeout=240):
    """Run ``colcon <args>`` in ``workspace``; return the completed process (output in stdout)."""
    cmd = [str(Path(sysconfig.get_path('scripts')) / 'colcon'), *args]
    return subprocess.run(cmd, cwd=workspace, env=env, stdin=subprocess.DEVNULL,
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                          timeout=timeout)


@pytest.fixture(scope='module')
def colcon_workspace(tmp_path_factory):
    """Return ``(workspace, env)``: a copy of src/ built by colcon, as the README says.

    ``mkdir -p ws/src && cp -r src/* ws/src/ && colcon build``, outside this repository (so
    nothing of its configuration is read), with no user colcon configuration.
    """
    if importlib.util.find_spec('colcon_core') is None:
        pytest.skip('colcon is not installed in this interpreter (see requirements.txt)')
    workspace = tmp_path_factory.mktemp('ws')
    skip = shutil.ignore_patterns('build', '*.egg-info', '__pycache__', '.pytest_cache',
                                  '.hypothesis')
    for pkg in PACKAGES:
        shutil.copytree(SRC / pkg, workspace / 'src' / pkg, ignore=skip)
    env = dict(os.environ)
    env['PATH'] = os.pathsep.join([sysconfig.get_path('scripts'), env.get('PATH', '')])
    env['COLCON_HOME'] = str(workspace / 'colcon_home')
    proc = run_colcon(workspace, env, 'build', '--event-handlers', 'console_direct+')
    assert proc.returncode == 0, f'colcon build failed:\n{proc.stdout[-6000:]}'
    return workspace, env


@pytest.mark.slow
def test_colcon_build(colcon_workspace):
    workspace, env = colcon_workspace
    install = workspace / 'install'
    for pkg in PACKAGES:
        assert (install / pkg / 'share' / pkg / 'package.xml').is_file()
        marker = install / pkg / 'share' / 'ament_index' / 'resource_index' / 'packages' / pkg
        assert marker.is_file()

    # The built workspace runs: its own packages first on the python path and ament prefix.
    run_env = dict(env)
    for var, paths in [
        ('PYTHONPATH', [site_packages(install / pkg) for pkg in PACKAGES]),
        ('AMENT_PREFIX_PATH', [install / pkg for pkg in PACKAGES]),
    ]:
        paths = [str(p) for p in paths] + env.get(var, '').split(os.pathsep)
        run_env[var] = os.pathsep.join(p for p in paths if p)
    for pkg, exe in PACKAGE_EXES:
        path = install / pkg / 'lib' / pkg / exe
        assert path.is_file(), f'{path} missing'
        assert os.access(path, os.X_OK), f'{path} is not executable'
        run_help([path], env=run_env)

