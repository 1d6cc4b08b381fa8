"""docs/design.md is the contract: the code must agree with it, and with the package layering."""

import ast
from pathlib import Path
import re
import subprocess
import sys

import pytest

from agent_sim.agent_node import AgentConfig
from mission_common import topics
from mission_common.params_file import defaults, read_section
from mission_planner.node.params import PlannerParams
from source_tree import imports_of
from task_server.task_server_node import TaskServerConfig
from write_params_files import params_files

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / 'src'
DESIGN = (ROOT / 'docs' / 'design.md').read_text()
NODE_PACKAGES = ('task_server', 'agent_sim', 'mission_planner', 'mission_dashboard')
#: Modules that may import only the standard library, numpy and these extras.
PURE_EXTRAS = {'yaml', 'matplotlib', 'gymnasium', 'tqdm', 'scipy', 'ortools', 'PIL'}
ROS_MODULES = ('rclpy', 'rcl_interfaces', 'builtin_interfaces', 'std_msgs', 'geometry_msgs',
               'nav_msgs', 'diagnostic_msgs', 'visualization_msgs', 'ament_index_python')


def design_topic_rows():
    """``(topic, type, qos)`` of every row of the ROS graph table in docs/design.md."""
    rows = []
    for line in DESIGN.splitlines():
        cells = [c.strip() for c in line.strip().strip('|').split('|')]
        if len(cells) >= 4 and cells[0].startswith('`') and '/' in cells[1]:
            rows.append((cells[0].strip('`'), cells[1], cells[2]))
    return rows


def module_path(name: str) -> Path:
    """Return the source file of the dotted module ``name`` (a package: its ``__init__.py``)."""
    pkg, *parts = name.split('.')
    base = SRC.joinpath(pkg, pkg, *parts)
    return base / '__init__.py' if base.is_dir() else base.with_suffix('.py')


def pure_modules():
    """Dotted names of the modules docs/design.md's layout marks ``pure`` (a folder: all in it)."""
    names = []
    for path, kind in re.findall(r'^\s+(\w+(?:/\w+)*)(\.py|/)\s+pure\b', DESIGN,
                                 flags=re.MULTILINE):
        if kind == '.py':
            names.append(path.replace('/', '.'))
            continue
        pkg = path.split('/')[0]
        for source in sorted((SRC / pkg / path).rglob('*.py')):
            parts = source.relative_to(SRC / pkg).with_suffix('').parts
            names.append('.'.join(parts[:-1] if parts[-1] == '__init__' else parts))
    return names


def source_files(pkg):
    """Return the package's code files (its own tests check its test files)."""
    return sorted(p for p in (SRC / pkg).rglob('*.py') if not {'build', 'test'} & set(p.parts))


def test_design_topic_table_is_the_topic_constants():
    documented = sorted(design_topic_rows())
    declared = sorted((t.shown, t.type_name, t.qos_name) for t in topics.ALL)
    assert documented == declared


def test_design_names_pure_modules_of_every_package():
    packages = {name.split('.')[0] for name in pure_modules()}
    assert {'mission_common', 'task_server', 'mission_planner'} <= packages
    for name in pure_modules():
        assert module_path(name).is_file(), f'docs/design.md names {name}'


@pytest.mark.slow
def test_pure_modules_import_without_ros():
    # A fresh interpreter in which importing any ROS package fails: a pure module that
    # imports one (directly or through another module) fails to import.
    blocker = (
        'import importlib.abc, sys\n'
        'class Block(importlib.abc.MetaPathFinder):\n'
        '    def find_spec(self, name, path=None, target=None):\n'
        f'        if name.split(".")[0] in {ROS_MODULES!r}:\n'
        '            raise ImportError(f"pure module imported {name}")\n'
        'sys.meta_path.insert(0, Block())\n'
        f'sys.path[:0] = {[str(SRC / p) for p in ("mission_common", *NODE_PACKAGES)]!r}\n'
        'import importlib\n'
        f'for name in {pure_modules()!r}:\n'
        '    importlib.import_module(name)\n'
        'print("ok")\n')
    proc = subprocess.run([sys.executable, '-c', blocker], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0 and proc.stdout.strip() == 'ok', proc.stderr[-3000:]


@pytest.mark.parametrize('name', pure_modules())
def test_pure_module_imports_only_stdlib_numpy_and_pure_siblings(name):
    pkg = name.split('.')[0]
    pure = set(pure_modules())
    allowed = set(sys.stdlib_module_names) | {'numpy'} | PURE_EXTRAS | {'mission_common', pkg}
    source = module_path(name)
    assert imports_of(source) <= allowed
    tree = ast.parse(source.read_bytes())
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith(pkg + '.'):
            assert node.module in pure, f'{name} imports {node.module}'


@pytest.mark.parametrize('pkg', ('mission_common', 'task_server', 'agent_sim',
                                 'mission_dashboard'))
def test_packages_below_the_planner_import_no_other_node_package(pkg):
    others = set(NODE_PACKAGES) - {pkg}
    for path in source_files(pkg):
        assert not imports_of(path) & others, path
    assert not any(f'<exec_depend>{other}</exec_depend>' in (SRC / pkg / 'package.xml').read_text()
                   for other in others)


def test_only_the_runner_and_launch_file_start_other_node_packages():
    starters = {SRC / 'mission_planner' / 'mission_planner' / 'node' / 'mission_main.py',
                SRC / 'mission_planner' / 'mission_planner' / 'node' / 'dashboard_option.py',
                SRC / 'mission_planner' / 'launch' / 'mission.launch.py'}
    for path in source_files('mission_planner'):
        if path not in starters:
            assert not imports_of(path) & {'task_server', 'agent_sim', 'mission_dashboard'}, path


def test_shipped_params_files_are_generated_from_the_dataclasses():
    for path, text in params_files().items():
        assert path.read_text() == text, f'{path} is stale: run `make params`'


@pytest.mark.parametrize(('node', 'cls'), [('task_server', TaskServerConfig),
                                           ('agent', AgentConfig), ('planner', PlannerParams)])
def test_mission_yaml_holds_only_defaults(node, cls):
    given = read_section(SRC / 'mission_planner' / 'config' / 'mission.yaml', node)
    expected = defaults(cls)
    mine = {k: v for k, v in given.items() if k in expected}
    assert mine, f'mission.yaml gives {node} nothing'
    for name, value in mine.items():
        default = expected[name]
        assert (tuple(value) if isinstance(value, list) else value) == default, name


def test_no_policy_is_probed_copied_or_patched():
    # One interface per role: a policy is asked through its protocol, never probed for
    # attributes, copied to ask it without effect, or given attributes from outside.
    found = []
    for path in source_files('mission_planner'):
        for node in ast.walk(ast.parse(path.read_bytes())):
            if not isinstance(node, ast.Call):
                continue
            name = ast.unparse(node.func)
            first = ast.unparse(node.args[0]) if node.args else ''
            if name in ('getattr', 'hasattr', 'setattr') and 'polic' in first:
                found.append(f'{path.name}:{node.lineno}: {ast.unparse(node)}')
            if name in ('copy.deepcopy', 'deepcopy', 'copy.copy'):
                found.append(f'{path.name}:{node.lineno}: {ast.unparse(node)}')
    assert not found
