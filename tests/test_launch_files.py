"""The launch files, checked without the launch packages (no wheels of them exist).

Statically (``ast``): each parses, every ``DeclareLaunchArgument`` has a description (what
``ros2 launch ... -s`` prints), every ``LaunchConfiguration`` names a declared argument, every
``Node`` of this stack names an installed executable of its package, and every parameter key a
launch file sets on such a node is a declared parameter of that node. Then ``fleet.launch.py``
is executed against stand-ins for launch / launch_ros: the task server and the planner, no
simulated agents, the fleet and mission files handed to both, a map server only with a map.
"""

import ast
import dataclasses
from pathlib import Path
import sysconfig

import pytest

from agent_sim.agent_node import AgentConfig
from launch_stand_ins import load
from mission_common.launch_checks import operator_nodes
from mission_dashboard.dashboard_params import DashboardParams
from mission_planner.node.params import PlannerParams
from task_server.task_server_params import TaskServerConfig

ROOT = Path(__file__).resolve().parents[1]
LAUNCH = ROOT / 'src' / 'mission_planner' / 'launch'
LAUNCH_FILES = sorted(LAUNCH.glob('*.launch.py'))
#: This stack's executables and the parameters each declares.
OURS = {('task_server', 'task_server'): TaskServerConfig, ('agent_sim', 'agent'): AgentConfig,
        ('mission_planner', 'planner'): PlannerParams,
        ('mission_dashboard', 'dashboard'): DashboardParams}
#: Executables of other packages a launch file may start (installed with RViz 2).
OTHERS = {('rviz2', 'rviz2')}


def calls(tree, name):
    return [n for n in ast.walk(tree) if isinstance(n, ast.Call)
            and isinstance(n.func, ast.Name) and n.func.id == name]


def keyword(call, name):
    return next((k.value for k in call.keywords if k.arg == name), None)


def constant(node):
    return node.value if isinstance(node, ast.Constant) else None


@pytest.mark.parametrize('path', LAUNCH_FILES, ids=lambda p: p.name)
def test_a_launch_file_declares_described_arguments_and_names_what_exists(path):
    tree = ast.parse(path.read_text(), str(path))
    declared = {}
    for call in calls(tree, 'DeclareLaunchArgument'):
        name = constant(call.args[0])
        description = constant(keyword(call, 'description'))
        assert name and description, f'{path.name}: argument {name!r} has no description'
        declared[name] = description
    used = {constant(c.args[0]) for c in calls(tree, 'LaunchConfiguration')}
    assert used and used <= set(declared), used - set(declared)
    assert set(declared) <= used, f'declared, never used: {set(declared) - used}'
    # Node(**spec) starts what mission_common.launch_checks.operator_nodes gives (its test).
    nodes = [c for c in calls(tree, 'Node') if keyword(c, 'package') is not None]
    assert nodes
    exe_dir = Path(sysconfig.get_path('data')) / 'lib'
    for call in nodes:
        package, executable = (constant(keyword(call, k)) for k in ('package', 'executable'))
        assert (package, executable) in OURS or (package, executable) in OTHERS, \
            (package, executable)
        if (package, executable) not in OURS:
            continue
        assert (exe_dir / package / executable).is_file(), f'{package} has no {executable}'
        fields = {f.name for f in dataclasses.fields(OURS[package, executable])}
        for item in ast.walk(keyword(call, 'parameters')):
            if isinstance(item, ast.Dict):
                keys = {constant(k) for k in item.keys}
                assert None not in keys and keys <= fields, (path.name, executable, keys)


def test_the_fleet_launch_file_starts_no_simulated_agent_and_hands_both_nodes_the_fleet(
        monkeypatch, tmp_path):
    description = load(LAUNCH / 'fleet.launch.py', monkeypatch)
    defaults = {a.args[0]: a.kwargs['default_value'] for a in description if a.args}
    stack = next(a for a in description if 'function' in a.kwargs).kwargs['function']

    nodes = stack(dict(defaults))
    assert [n.kwargs['executable'] for n in nodes] == ['task_server', 'planner']
    # Empty arguments leave the params file (the package's mission.yaml) to say.
    assert [n.kwargs['parameters'] for n in nodes] == [[defaults['params_file'], {}]] * 2

    given = dict(defaults, fleet_file='/f/fleet.yaml', mission_file='/f/mission.yaml',
                 map_file='/f/map.yaml', rviz='true', dashboard='true')
    # rviz:=true without rviz2 in the ament index: nothing starts, one line says why.
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(tmp_path / 'no_rviz'))
    with pytest.raises(RuntimeError, match='apt install ros-jazzy-rviz2'):
        stack(given)
    index = tmp_path / 'ros' / 'share' / 'ament_index' / 'resource_index' / 'packages'
    index.mkdir(parents=True)
    (index / 'rviz2').write_text('')
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(tmp_path / 'ros'))
    nodes = {n.kwargs['executable']: n.kwargs for n in stack(given)}
    assert set(nodes) == {'task_server', 'planner', 'dashboard', 'rviz2'}
    # The map file goes to both nodes (the task server publishes it on map).
    assert nodes['task_server']['parameters'][1] == {'fleet_file': '/f/fleet.yaml',
                                                     'mission_file': '/f/mission.yaml',
                                                     'map_file': '/f/map.yaml'}
    assert nodes['planner']['parameters'][1] == {'fleet_file': '/f/fleet.yaml',
                                                 'map_file': '/f/map.yaml'}


def test_the_operator_nodes_are_installed_executables_with_declared_parameters():
    specs = operator_nodes(dashboard=True, rviz=True, params_file='/p.yaml', rviz_config='/r')
    assert [(s['package'], s['executable']) for s in specs] == [
        ('mission_dashboard', 'dashboard'), ('rviz2', 'rviz2')]
    exe_dir = Path(sysconfig.get_path('data')) / 'lib'
    assert (exe_dir / 'mission_dashboard' / 'dashboard').is_file()
    assert specs[0]['parameters'] == ['/p.yaml'] and specs[1]['arguments'] == ['-d', '/r']
    assert operator_nodes(dashboard=False, rviz=False, params_file='', rviz_config='') == []
