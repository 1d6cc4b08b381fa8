# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The checks every package of the stack carries in its ``test/`` folder, written once.

Each check takes the package folder (the one holding ``package.xml``; in a colcon workspace, the
package's source folder) and returns ``(tool, problems)``: the tool that checked and one line
per problem. :class:`CheckUnavailable` says that no tool for the check is installed.

- :func:`flake8_problems`: code style, with ruff and the stack's lint rules
  (``share/mission_common/lint/ruff.toml``) minus the docstring ones, else ``ament_flake8``.
- :func:`pep257_problems`: docstrings, with ruff's pydocstyle rules of the same file, else
  ``ament_pep257``.
- :func:`copyright_problems`: every ``.py`` file starts (after a shebang) with a copyright line
  and an SPDX license identifier naming a license of package.xml.
- :func:`manifest_problems`: package.xml against the structure of package_format3.xsd (format,
  elements, their order and value patterns), the folder name, the ament_python build type,
  setup.cfg's name, version and pytest test requirement, a dependency for every import, and
  catkin_pkg's validation where it is installed.
"""

import ast
import configparser
from contextlib import redirect_stderr, redirect_stdout
import importlib
import io
import json
from pathlib import Path
import re
import shutil
import subprocess
import tempfile
import xml.etree.ElementTree as ET

from mission_common.package_files import package_file

#: The stack's packages (first-party imports everywhere).
FIRST_PARTY = ('mission_common', 'task_server', 'agent_sim', 'mission_planner',
               'mission_dashboard')
#: Folders that hold build output or caches, never package sources.
SKIP_DIRS = {'build', 'install', 'log', '__pycache__', '.pytest_cache', '.ruff_cache',
             '.hypothesis'}
#: The stack's lint rules, installed as ``share/mission_common/<LINT_CONFIG>``.
LINT_CONFIG = Path('lint', 'ruff.toml')
#: Python modules -> rosdep keys of the non-ROS dependencies the packages declare.
ROSDEP_KEYS = {'numpy': 'python3-numpy', 'yaml': 'python3-yaml',
               'matplotlib': 'python3-matplotlib', 'tqdm': 'python3-tqdm',
               'scipy': 'python3-scipy', 'PIL': 'python3-pil', 'aiohttp': 'python3-aiohttp'}
#: Rosdep keys of the test-only dependencies.
TEST_ROSDEP_KEYS = {'pytest': 'python3-pytest', 'hypothesis': 'python3-hypothesis',
                    'selenium': 'python3-selenium'}
COPYRIGHT_LINE = re.compile(r'# Copyright (\d{4})(-\d{4})?(, \d{4}(-\d{4})?)* \S.*')
SPDX_LINE = re.compile(r'# SPDX-License-Identifier: (\S.*)')
DEPENDENCY_TAGS = {'build_depend', 'build_export_depend', 'buildtool_depend',
                   'buildtool_export_depend', 'exec_depend', 'depend', 'doc_depend',
                   'test_depend', 'conflict', 'replace'}
#: package_format3.xsd: the children of <package>, in order, as (names, min, max occurrences).
MANIFEST_SEQUENCE = [
    ({'name'}, 1, 1), ({'version'}, 1, 1), ({'description'}, 1, 1),
    ({'maintainer'}, 1, None), ({'license'}, 1, None), ({'url'}, 0, None),
    ({'author'}, 0, None), (DEPENDENCY_TAGS, 0, None), ({'group_depend'}, 0, None),
    ({'member_of_group'}, 0, None), ({'export'}, 0, 1),
]
NAME_PATTERN = re.compile(r'[a-z](_?[a-z0-9]+)*')
VERSION_PATTERN = re.compile(r'(0|[1-9][0-9]*)(\.(0|[1-9][0-9]*)){2}')
VERSION_LIMIT_PATTERN = re.compile(r'(0|[1-9][0-9]*)(\.(0|[1-9][0-9]*)){0,2}')
EMAIL_PATTERN = re.compile(r'[-a-zA-Z0-9_%+]+(\.[-a-zA-Z0-9_%+]+)*@[-a-zA-Z0-9%]+'
                           r'(\.[-a-zA-Z0-9%]+)*\.[a-zA-Z]{2,}')
SCHEMA = 'http://download.ros.org/schema/package_format3.xsd'


class CheckUnavailable(Exception):
    """No tool for a check is installed; ``str`` says which ones were looked for."""


def imports_of(path) -> set:
    """Return the top-level names of the modules ``path`` imports (absolute imports only)."""
    names = set()
    for node in ast.walk(ast.parse(Path(path).read_bytes(), filename=str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name.split('.')[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split('.')[0])
    return names


def python_files(package_dir) -> list:
    """Return every ``.py`` file of the package, outside build output and caches, sorted."""
    root = Path(package_dir)
    return sorted(p for p in root.rglob('*.py')
                  if not any(part in SKIP_DIRS or part.endswith('.egg-info')
                             for part in p.relative_to(root).parts[:-1]))


# -- style and docstrings ---------------------------------------------------------------------

def flake8_problems(package_dir):
    """Check code style: ruff's non-docstring rules of the stack, else ament_flake8.

    ruff first: its rules are the ones the stack is written to (``make test`` enforces them);
    ament_flake8's plugins flag a few more shapes (continuation indents, ...) than ruff does.
    """
    try:
        ament = None if ruff_command() else importlib.import_module('ament_flake8.main')
    except ImportError:
        ament = None
    if ament is None:
        return 'ruff', [p for p in ruff_problems(package_dir) if not _is_docstring_rule(p)]
    with tempfile.TemporaryDirectory() as tmp:
        config = Path(tmp, 'flake8.ini')
        config.write_text(ament_flake8_config(ament, package_dir), encoding='utf-8')
        rc, problems = ament.main_with_errors(argv=['--config', str(config), str(package_dir)])
    return 'ament_flake8', problems or ([] if rc == 0 else [f'ament_flake8 exited {rc}'])


def ament_flake8_config(ament, package_dir):
    """Return ament_flake8's own configuration with the stack's choices of lint/ruff.toml.

    Those are: its line length, its ignored rules, and a group of their own (after the
    third-party one) for the stack's packages and the tests' helper modules.
    """
    cfg = configparser.ConfigParser(interpolation=None)
    cfg.read(Path(ament.__file__).parent / 'configuration' / 'ament_flake8.ini')
    rules = lint_rules()
    section = cfg['flake8']
    section['max-line-length'] = str(rules.get('line-length', 99))
    ignored = [c for c in section.get('extend-ignore', '').split(',') if c.strip()]
    ignored += [c for c in rules.get('lint', {}).get('ignore', []) if c not in ignored]
    section['extend-ignore'] = ','.join(ignored)
    helpers = sorted(p.stem for p in Path(package_dir, 'test').glob('*.py')
                     if p.stem != 'conftest' and not p.stem.startswith('test_'))
    section['application-import-names'] = ','.join([*FIRST_PARTY, *helpers])
    text = io.StringIO()
    cfg.write(text)
    return text.getvalue()


def pep257_problems(package_dir):
    """Check docstrings: ruff's rules, else ament_pep257 (ignoring what lint/ruff.toml does)."""
    try:
        ament = None if ruff_command() else importlib.import_module('ament_pep257.main')
    except ImportError:
        ament = None
    if ament is None:
        return 'ruff', [p for p in ruff_problems(package_dir) if _is_docstring_rule(p)]
    ignored = [c for c in lint_rules().get('lint', {}).get('ignore', []) if c.startswith('D')]
    out = io.StringIO()
    with redirect_stdout(out), redirect_stderr(out):
        rc = ament.main(argv=[str(package_dir), *(['--add-ignore', *ignored] if ignored else [])])
    problems = [line for line in out.getvalue().splitlines() if re.search(r': D\d{3}: ', line)]
    return 'ament_pep257', problems or ([] if rc == 0 else [f'ament_pep257 exited {rc}'])


def _is_docstring_rule(problem):
    return problem.split(': ', 1)[1].startswith('D')


def ruff_command():
    """Return the ruff executable (ruff's own package, else PATH), or None."""
    try:
        found = importlib.import_module('ruff.__main__').find_ruff_bin()
    except (ImportError, FileNotFoundError):
        found = shutil.which('ruff')
    return str(found) if found else None


def lint_config() -> Path:
    """Return the stack's ruff configuration: the installed copy, else mission_common's source."""
    source = Path(__file__).resolve().parents[1]
    path = package_file('mission_common', LINT_CONFIG, source)
    if path is None:
        raise CheckUnavailable(f'mission_common has no {LINT_CONFIG} (installed or in {source})')
    return path


def lint_rules() -> dict:
    """Return the stack's lint rules: :func:`lint_config` as a dict."""
    # Imported here: flake8-import-order 0.18 (Ubuntu 24.04's, under ament_flake8) does not know
    # tomllib is in the standard library.
    import tomllib

    with lint_config().open('rb') as f:
        return tomllib.load(f)


def ruff_problems(package_dir):
    """Return ruff's findings over the package with the stack's rules, one line each."""
    ruff = ruff_command()
    if ruff is None:
        raise CheckUnavailable('neither the ament linter nor ruff is installed')
    root = Path(package_dir).resolve()
    # The rules come from the one file; first-party modules are the package's and its tests'
    # helpers (the stack's packages are named in the file).
    src = json.dumps([str(root), str(root / 'test')])
    # A package's tests may look inside what they test (SLF001).
    tests = '{%s = ["SLF001"]}' % json.dumps(str(root / 'test' / '**'))
    cmd = [ruff, 'check', '--no-cache', '--exit-zero', '--output-format', 'json',
           '--config', str(lint_config()), '--config', f'src = {src}',
           '--config', f'lint.per-file-ignores = {tests}', str(root)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    if proc.returncode != 0:
        return [f'ruff exited {proc.returncode}: {proc.stderr.strip()}']
    problems = []
    for item in json.loads(proc.stdout or '[]'):
        where = Path(item['filename']).resolve().relative_to(root)
        loc = item.get('location') or {}
        problems.append(f"{where}:{loc.get('row', 0)}:{loc.get('column', 0)}: "
                        f"{item.get('code') or 'E999'} {item['message']}")
    return problems


# -- copyright and license --------------------------------------------------------------------

def copyright_problems(package_dir):
    """Check every ``.py`` file's header: a copyright line, then an SPDX id of package.xml."""
    root = Path(package_dir)
    licenses = {e.text.strip() for e in ET.parse(root / 'package.xml').getroot().iter('license')
                if e.text}
    problems = []
    for path in python_files(root):
        problem = header_problem(path.read_text(encoding='utf-8'), licenses)
        if problem:
            problems.append(f'{path.relative_to(root)}: {problem}')
    return 'copyright header check', problems


def header_problem(text, licenses):
    """Return what is wrong with the header of a file's ``text``, or None.

    :param licenses: the SPDX identifiers the license expression may use.
    """
    lines = text.splitlines()
    if lines and lines[0].startswith('#!'):
        lines = lines[1:]
    if not lines or not COPYRIGHT_LINE.fullmatch(lines[0]):
        return 'does not start with a "# Copyright <year> <holder>" line'
    spdx = SPDX_LINE.fullmatch(lines[1]) if len(lines) > 1 else None
    if spdx is None:
        return 'the copyright line is not followed by "# SPDX-License-Identifier: <license>"'
    used = set(re.split(r'\s+(?:AND|OR|WITH)\s+', spdx.group(1).strip('() ')))
    if not used <= licenses:
        return f'license {spdx.group(1)!r} is not the license of package.xml {sorted(licenses)}'
    return None


# -- package.xml and setup.cfg ----------------------------------------------------------------

def manifest_problems(package_dir):
    """Check package.xml (format 3 schema structure, contents) and setup.cfg agree."""
    root = Path(package_dir)
    text = (root / 'package.xml').read_text(encoding='utf-8')
    try:
        manifest = ET.fromstring(text)
    except ET.ParseError as err:
        return 'package.xml check', [f'package.xml: not well-formed XML: {err}']
    problems = [f'package.xml: {p}' for p in schema_problems(manifest)]
    if SCHEMA not in text:
        problems.append(f'package.xml: no <?xml-model href="{SCHEMA}" ...?> schema reference')
    name = manifest.findtext('name', '').strip()
    if name != root.name:
        problems.append(f'package.xml: name {name!r} differs from the folder {root.name!r}')
    if manifest.findtext('export/build_type', '').strip() != 'ament_python':
        problems.append('package.xml: <export><build_type> is not ament_python')
    problems += setup_cfg_problems(root, manifest)
    problems += dependency_problems(root, manifest)
    problems += catkin_pkg_problems(root)
    return 'package.xml check', problems


def schema_problems(manifest):
    """List what in ``manifest`` (the <package> element) disagrees with package_format3.xsd."""
    problems = []
    if manifest.tag != 'package':
        return [f'root element is <{manifest.tag}>, not <package>']
    if manifest.get('format') != '3':
        problems.append(f'format is {manifest.get("format")!r}, not "3"')
    children = list(manifest)
    step, count = 0, 0
    for child in children:
        while step < len(MANIFEST_SEQUENCE) and child.tag not in MANIFEST_SEQUENCE[step][0]:
            if count < MANIFEST_SEQUENCE[step][1]:
                problems.append(f'<{child.tag}> where <{_names(step)}> is required')
            step, count = step + 1, 0
        if step == len(MANIFEST_SEQUENCE):
            problems.append(f'<{child.tag}> is unknown or out of order')
            break
        count += 1
        if MANIFEST_SEQUENCE[step][2] is not None and count > MANIFEST_SEQUENCE[step][2]:
            problems.append(f'more than {MANIFEST_SEQUENCE[step][2]} <{child.tag}>')
    else:
        for index in range(step, len(MANIFEST_SEQUENCE)):
            if MANIFEST_SEQUENCE[index][1] > (count if index == step else 0):
                problems.append(f'<{_names(index)}> is missing')
    problems += _value_problems(manifest)
    return problems


def _names(step):
    return '|'.join(sorted(MANIFEST_SEQUENCE[step][0]))


def _value_problems(manifest):
    problems = []
    checks = [('name', NAME_PATTERN), ('version', VERSION_PATTERN)]
    for tag, pattern in checks:
        for element in manifest.findall(tag):
            if not pattern.fullmatch((element.text or '').strip()):
                problems.append(f'<{tag}> {element.text!r} does not match {pattern.pattern}')
    for element in manifest.findall('maintainer'):
        if not EMAIL_PATTERN.fullmatch(element.get('email', '')):
            problems.append(f'<maintainer> {element.text!r} lacks a valid email attribute')
    for element in manifest.findall('author'):
        if 'email' in element.attrib and not EMAIL_PATTERN.fullmatch(element.get('email')):
            problems.append(f'<author> {element.text!r} has an invalid email attribute')
    for element in manifest.findall('url'):
        if element.get('type', 'website') not in {'website', 'bugtracker', 'repository'}:
            problems.append(f'<url> type {element.get("type")!r} is not a url type')
    for tag in ('description', 'license', *sorted(DEPENDENCY_TAGS)):
        for element in manifest.findall(tag):
            if not ''.join(element.itertext()).strip():
                problems.append(f'<{tag}> is empty')
            for attr, value in element.attrib.items():
                if attr.startswith('version_') and not VERSION_LIMIT_PATTERN.fullmatch(value):
                    problems.append(f'<{tag}> {attr}={value!r} is not a version limit')
    return problems


def setup_cfg_problems(root, manifest):
    """Check that setup.cfg names the same package and version and requires pytest for tests.

    colcon runs a package's tests with pytest only when setup.cfg (or setup.py) lists pytest
    in ``extras_require`` ``test`` (or ``tests_require``); otherwise it runs none.
    """
    cfg = configparser.ConfigParser(interpolation=None)
    if not cfg.read(root / 'setup.cfg', encoding='utf-8'):
        return ['setup.cfg: missing']
    problems = []
    for key in ('name', 'version'):
        if cfg.get('metadata', key, fallback=None) != manifest.findtext(key, '').strip():
            problems.append(f'setup.cfg: metadata {key} differs from package.xml <{key}>')
    requirements = (cfg.get('options.extras_require', 'test', fallback='')
                    + cfg.get('options', 'tests_require', fallback=''))
    if 'pytest' not in re.split(r'[\s,;<>=!]+', requirements):
        problems.append('setup.cfg: [options.extras_require] test does not list pytest '
                        '(colcon test would run no tests)')
    return problems


def dependency_problems(root, manifest):
    """Check every import of the code has a <depend>/<exec_depend>; of the tests, <test_depend>."""
    try:   # here: ament_index_python is only on a sourced ROS install
        from ament_index_python.packages import get_packages_with_prefixes
        ros_packages = set(get_packages_with_prefixes())
    except (ImportError, OSError, LookupError):
        ros_packages = set()
    ros_packages.update(FIRST_PARTY)

    def declared(*tags):
        return {e.text.strip() for tag in tags for e in manifest.iter(tag) if e.text}

    def keys(names, rosdep):
        return {n if n in ros_packages else rosdep[n]
                for n in names - {root.name} if n in ros_packages or n in rosdep}

    files = [p for p in python_files(root) if p.parent != root]
    tests = [p for p in files if p.relative_to(root).parts[0] == 'test']
    code = set().union(set(), *(imports_of(p) for p in files if p not in tests))
    tested = set().union(set(), *(imports_of(p) for p in tests))
    problems = []
    missing = sorted(keys(code, ROSDEP_KEYS) - declared('depend', 'exec_depend'))
    if missing:
        problems.append(f'package.xml: no <exec_depend> for {missing} (imported by the code)')
    needed = keys(tested, {**ROSDEP_KEYS, **TEST_ROSDEP_KEYS}) | {'python3-pytest'}
    missing = sorted(needed - declared('depend', 'exec_depend', 'test_depend'))
    if missing:
        problems.append(f'package.xml: no <test_depend> for {missing} (imported by the tests)')
    return problems


def catkin_pkg_problems(root):
    """Validate package.xml with catkin_pkg (errors and warnings), where it is installed."""
    try:   # here: catkin_pkg is optional (colcon brings it)
        from catkin_pkg.package import InvalidPackage, parse_package
    except ImportError:
        return []
    warnings = []
    try:
        parse_package(str(root / 'package.xml'), warnings=warnings)
    except InvalidPackage as err:
        return [f'package.xml (catkin_pkg): {line}' for line in str(err).splitlines() if line]
    return [f'package.xml (catkin_pkg): {w}' for w in warnings]
