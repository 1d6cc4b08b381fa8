"""The default mission with every node in its own process, as the launch file starts it.

Each node runs as ``python -m <module> --ros-args ...`` from the source tree, reading
``config/mission.yaml`` like ``mission.launch.py`` does; a probe node in the test process watches
the task status and queries the nodes' parameters through their parameter services, so a value
given with ``-p`` and one given in a params file are both seen to take effect. The launch file
itself cannot run here (no launch packages): it is executed against small stand-ins for the
launch API and must describe exactly the processes this test starts.
"""

from pathlib import Path
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from rcl_interfaces.srv import GetParameters
from std_msgs.msg import Int32MultiArray, UInt8MultiArray

from launch_stand_ins import load, Record
from mission_common import qos
from mission_common.node_params import agent_names
from mission_planner.node.mission_main import agent_parameters, task_server_config_from_file
from ros_helpers import child_env, NODE_MODULES, spin_until, stop_processes
from task_server.task_server_node import build_mission
from task_server.task_server_params import server_mission

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / 'src' / 'mission_planner' / 'config'
MISSION_YAML = CONFIG / 'mission.yaml'
LAUNCH_FILE = ROOT / 'src' / 'mission_planner' / 'launch' / 'mission.launch.py'

SCALE = 4.0
#: Time scaled by 4 for every node (the step per decision stays 0.74 m).
FAST = ['-p', f'decision_rate:={2.0 * SCALE}', '-p', f'speed:={1.48 * SCALE}',
        '-p', f'odom_rate:={50.0 * SCALE}', '-p', f'cost_rate:={10.0 * SCALE}',
        '-p', f'wander_period:={0.5 / SCALE}']
START_TIMEOUT = 30.0
MISSION_TIMEOUT = 60.0


def process_commands(params_file=MISSION_YAML, extra=()):
    """Return ``name -> argv`` of every process of the mission in ``params_file``.

    That is what the launch file starts, each reading the file and then ``extra`` ROS arguments.
    """
    server = task_server_config_from_file(params_file)
    mission = server_mission(server)
    common = ['--params-file', str(params_file), *extra]
    commands = {'task_server': [NODE_MODULES['task_server'], '--ros-args', *common]}
    for i, name in enumerate(agent_names(server.agents)):
        per_agent = [x for k, v in agent_parameters(mission, i, server.seed).items()
                     for x in ('-p', f'{k}:={v!r}')]
        commands[name] = [NODE_MODULES['agent'], '--ros-args', '-r', f'__ns:=/{name}',
                          '-r', 'allocations:=/allocations', '-r', 'map:=/map', *common,
                          *per_agent]
    commands['planner'] = [NODE_MODULES['planner'], '--ros-args', *common]
    return commands


class Processes:
    def __init__(self, workdir):
        self.workdir = Path(workdir)
        self.procs = {}
        self.logs = {}

    def start(self, name, argv):
        log = self.workdir / f'{name}.log'
        self.logs[name] = log
        with open(log, 'w') as out:
            self.procs[name] = subprocess.Popen(
                [sys.executable, '-m', *argv], env=child_env(), stdin=subprocess.DEVNULL,
                stdout=out, stderr=subprocess.STDOUT)

    def check_alive(self):
        dead = {n: p.returncode for n, p in self.procs.items() if p.poll() is not None}
        assert not dead, f'processes exited: {dead}\n{self.tail()}'

    def tail(self, lines=12):
        return '\n'.join(f'--- {name}\n' + '\n'.join(
            log.read_text(errors='replace').splitlines()[-lines:])
            for name, log in self.logs.items() if log.exists())

    def stop(self):
        stop_processes(self.procs.values(), 10.0, signal.SIGTERM)


@pytest.fixture
def processes(tmp_path):
    procs = Processes(tmp_path)
    try:
        yield procs
    finally:
        procs.stop()


def get_parameters(executor, node, service, names, timeout=START_TIMEOUT):
    """Values of ``names`` from a node's ``get_parameters`` service."""
    client = node.create_client(GetParameters, service)
    try:
        assert spin_until(executor, client.service_is_ready, timeout), f'{service} not up'
        future = client.call_async(GetParameters.Request(names=list(names)))
        assert spin_until(executor, future.done, 10.0), f'{service} did not answer'
        values = future.result().values
        out = {}
        for name, v in zip(names, values):
            out[name] = {1: v.bool_value, 2: v.integer_value, 3: v.double_value,
                         4: v.string_value, 9: list(v.string_array_value)}.get(v.type)
        return out
    finally:
        node.destroy_client(client)


def record_status_and_allocations(probe):
    """Return the lists ``probe`` appends every task status and allocation to (latched)."""
    status, allocs = [], []
    probe.create_subscription(UInt8MultiArray, '/tasks/status',
                              lambda m: status.append(list(bytes(m.data))), qos.LATCHED)
    probe.create_subscription(Int32MultiArray, '/allocations',
                              lambda m: allocs.append(list(m.data)), qos.LATCHED)
    return status, allocs


def test_the_mission_completes_with_every_node_in_its_own_process(
        processes, make_node, executor, tmp_path):
    probe = make_node('multiprocess_probe')
    status, allocs = record_status_and_allocations(probe)
    # A params file of the user's, after mission.yaml, and -p values after both.
    user_params = tmp_path / 'user.yaml'
    user_params.write_text('/**/planner:\n  ros__parameters:\n    livelock_steps: 33\n'
                           '/**/agent:\n  ros__parameters:\n    odom_rate: 200.0\n')
    extra = [*FAST, '--params-file', str(user_params), '-p', 'goal_retry_s:=0.4',
             '-p', 'odom_timeout:=0.5']
    for name, argv in process_commands(extra=extra).items():
        processes.start(name, argv)
    t0 = time.monotonic()

    def done():
        processes.check_alive()
        # The latched allocations reach the probe too, however late it discovers the planner.
        return (bool(status) and len(status[-1]) == 3 and all(s == 2 for s in status[-1])
                and bool(allocs))

    assert spin_until(executor, done, START_TIMEOUT + MISSION_TIMEOUT, 0.02), (
        f'mission not complete: status {status[-1:]} allocations {allocs[-1:]}\n'
        f'{processes.tail()}')
    assert allocs and all(len([j for j in a if j >= 0]) == len({j for j in a if j >= 0})
                          for a in allocs)
    assert time.monotonic() - t0 < START_TIMEOUT + MISSION_TIMEOUT
    planner = get_parameters(executor, probe, '/planner/get_parameters',
                             ['decision_rate', 'livelock_steps', 'goal_retry_s',
                              'odom_timeout', 'agents', 'policy'])
    assert planner == {'decision_rate': 2.0 * SCALE, 'livelock_steps': 33, 'goal_retry_s': 0.4,
                       'odom_timeout': 0.5, 'agents': ['robot1', 'robot2'], 'policy': 'learned'}
    agent = get_parameters(executor, probe, '/robot2/agent/get_parameters',
                           ['speed', 'odom_rate', 'start_x', 'agents'])
    mission = build_mission(task_server_config_from_file(MISSION_YAML))
    assert agent['speed'] == pytest.approx(1.48 * SCALE) and agent['odom_rate'] == 200.0
    assert agent['start_x'] == pytest.approx(mission.agents[1].x)
    server = get_parameters(executor, probe, '/task_server/get_parameters',
                            ['cost_rate', 'random_tasks', 'odom_timeout'])
    assert server == {'cost_rate': 10.0 * SCALE, 'random_tasks': 3, 'odom_timeout': 0.5}


FLEET = [f'robot{k}' for k in range(1, 7)]
FLEET_TASKS = 12


def test_six_agents_and_twelve_tasks_each_in_its_own_process(
        processes, make_node, executor, tmp_path):
    """A fleet no Q-table covers: 8 processes, the default planner (the learned fleet layer)."""
    params = tmp_path / 'fleet.yaml'
    text = MISSION_YAML.read_text()
    for old, new in (('agents: [robot1, robot2]', f'agents: [{", ".join(FLEET)}]'),
                     ('random_tasks: 3', f'random_tasks: {FLEET_TASKS}')):
        assert old in text, old
        text = text.replace(old, new)
    params.write_text(text)
    probe = make_node('fleet_probe')
    status, allocs = record_status_and_allocations(probe)
    for name, argv in process_commands(params, [*FAST, '-p', 'odom_timeout:=2.0']).items():
        processes.start(name, argv)
    assert len(processes.procs) == len(FLEET) + 2

    def done():
        processes.check_alive()
        # The latched allocations reach the probe too, however late it discovers the planner.
        return bool(status) and len(status[-1]) == FLEET_TASKS and all(
            s == 2 for s in status[-1]) and bool(allocs)

    assert spin_until(executor, done, 2 * START_TIMEOUT + MISSION_TIMEOUT, 0.02), (
        f'mission not complete: status {status[-1:]} allocations {allocs[-1:]}\n'
        f'{processes.tail()}')
    assert allocs and all(len(a) == len(FLEET) for a in allocs)
    dual = [a for a in allocs if len([j for j in a if j >= 0]) != len({j for j in a if j >= 0})]
    assert not dual, f'two agents on one task: {dual[:3]}'
    planner = get_parameters(executor, probe, '/planner/get_parameters', ['agents', 'policy'])
    assert planner == {'agents': FLEET, 'policy': 'learned'}


# -- the launch file -------------------------------------------------------------------------

def test_the_launch_file_starts_these_processes_with_the_same_parameters(monkeypatch,
                                                                         tmp_path):
    description = load(LAUNCH_FILE, monkeypatch)
    args = {a.args[0]: a.kwargs['default_value'] for a in description
            if isinstance(a, Record) and a.args}
    assert Path(args['params_file']) == MISSION_YAML
    opaque = [a for a in description if isinstance(a, Record) and 'function' in a.kwargs]
    nodes = opaque[0].kwargs['function']({'params_file': str(MISSION_YAML),
                                          'executor': 'events', 'rviz': 'false',
                                          'dashboard': 'false'})
    described = {}
    for node in nodes:
        kw = node.kwargs
        name = kw.get('namespace') or kw['name']
        described[name] = kw
    commands = process_commands()
    assert set(described) == set(commands) == {'task_server', 'robot1', 'robot2', 'planner'}
    for name, kw in described.items():
        argv = commands[name]
        module = {'task_server': 'task_server', 'agent_sim': 'agent',
                  'mission_planner': 'planner'}[kw['package']]
        assert NODE_MODULES[module] == argv[0] and kw['executable'] == module
        assert str(kw['parameters'][0]) == str(MISSION_YAML)
        if module == 'agent':
            assert kw['remappings'] == [('allocations', '/allocations'), ('map', '/map')]
            assert f'__ns:=/{name}' in argv and kw['name'] == 'agent'
            per_agent = kw['parameters'][1]
            for key, value in per_agent.items():
                assert f'{key}:={value!r}' in argv
    mission = build_mission(task_server_config_from_file(MISSION_YAML))
    starts = [(described[a]['parameters'][1]['start_x'], described[a]['parameters'][1]['start_y'])
              for a in ('robot1', 'robot2')]
    np.testing.assert_allclose(starts, mission.agent_xy())
    # rviz:=true without rviz2: nothing is started, one line says how to install it.
    launch_with_rviz = {'params_file': str(MISSION_YAML), 'executor': 'events', 'rviz': 'true',
                        'dashboard': 'false'}
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(tmp_path / 'no_rviz'))
    with pytest.raises(RuntimeError, match='apt install ros-jazzy-rviz2'):
        opaque[0].kwargs['function'](launch_with_rviz)
    # With rviz2 in the ament index: the four nodes and RViz.
    index = tmp_path / 'ros' / 'share' / 'ament_index' / 'resource_index' / 'packages'
    index.mkdir(parents=True)
    (index / 'rviz2').write_text('')
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(tmp_path / 'ros'))
    with_rviz = opaque[0].kwargs['function'](launch_with_rviz)
    rviz = [n.kwargs for n in with_rviz if n.kwargs['package'] == 'rviz2']
    assert len(with_rviz) == len(nodes) + 1 and len(rviz) == 1
    assert rviz[0]['arguments'] == ['-d', str(ROOT / 'src' / 'mission_planner' / 'rviz' /
                                               'mission.rviz')]
    # dashboard:=true: the four nodes and the dashboard, with the mission's params file.
    with_dashboard = opaque[0].kwargs['function']({**launch_with_rviz, 'rviz': 'false',
                                                   'dashboard': 'true'})
    dashboard = [n.kwargs for n in with_dashboard if n.kwargs['package'] == 'mission_dashboard']
    assert len(with_dashboard) == len(nodes) + 1 and len(dashboard) == 1
    assert dashboard[0]['executable'] == 'dashboard'
    assert str(dashboard[0]['parameters'][0]) == str(MISSION_YAML)
