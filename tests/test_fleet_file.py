"""One fleet file drives the task server, the simulated agents and the planner.

Every node is started as its executable would be, from a params file alone (``cli_args``):
the file's ``/**`` section names the fleet file, nothing else repeats the robots. A
disagreement between a node's parameters and the fleet is one line and exit 2.
"""

from pathlib import Path
import subprocess
import sysconfig

import numpy as np
import yaml

from agent_sim.agent_node import Agent
from mission_planner.node.planner_node import Planner
from ros_helpers import child_env, spin_until
from task_server.task_server_node import TaskServer

SCRIPTS = Path(sysconfig.get_path('scripts'))
DONE = 2
#: 5 robots, 3 speeds, 2 capabilities.
FLEET = [
    {'name': 'lifter1', 'speed': 0.9, 'capabilities': ['lift'], 'x': 0.4, 'y': 0.4},
    {'name': 'lifter2', 'speed': 0.9, 'capabilities': ['lift'], 'x': 3.6, 'y': 0.4},
    {'name': 'scout1', 'speed': 2.2, 'capabilities': ['camera'], 'x': 0.4, 'y': 3.6},
    {'name': 'scout2', 'speed': 2.2, 'capabilities': ['camera'], 'x': 3.6, 'y': 3.6},
    {'name': 'rover', 'speed': 1.48, 'capabilities': ['camera'], 'x': 2.0, 'y': 2.0},
]
TASKS = [
    {'name': 'crate_a', 'x': 1.0, 'y': 1.0, 'coupling': {'required_capability': 'lift'}},
    {'name': 'crate_b', 'x': 3.0, 'y': 1.2, 'coupling': {'required_capability': 'lift'}},
    {'name': 'photo_a', 'x': 0.8, 'y': 3.0, 'coupling': {'required_capability': 'camera'}},
    {'name': 'photo_b', 'x': 3.2, 'y': 3.0, 'coupling': {'required_capability': 'camera'}},
    {'name': 'photo_c', 'x': 2.4, 'y': 2.6, 'coupling': {'required_capability': 'camera'}},
    {'name': 'any', 'x': 2.0, 'y': 1.0},
]


def write_files(tmp_path, fleet=FLEET, tasks=TASKS, names_fleet=True):
    """Write the mission (its agents are the fleet) and a params file naming it once."""
    mission = tmp_path / 'mission.yaml'
    mission.write_text(yaml.safe_dump({'world_size': 4.0, 'agents': fleet, 'tasks': tasks}))
    shared = {'fleet_file': str(mission)} if names_fleet else {}
    params = tmp_path / 'params.yaml'
    params.write_text(yaml.safe_dump({
        '/**/task_server': {'ros__parameters': {'mission_file': str(mission)}},
        '/**/planner': {'ros__parameters': {'fallback': 'greedy'}},
        '/**': {'ros__parameters': shared},
    }))
    return mission, params


def test_a_fleet_file_of_5_robots_drives_every_node(spawn, executor, tmp_path):
    _, params = write_files(tmp_path)
    args = ['--ros-args', '--params-file', str(params)]
    names = tuple(a['name'] for a in FLEET)
    speeds = tuple(a['speed'] for a in FLEET)
    server = spawn(TaskServer, cli_args=args)
    agents = [spawn(Agent, namespace=f'/{name}',
                    cli_args=[*args, '-r', 'allocations:=/allocations']) for name in names]
    planner = spawn(Planner, cli_args=args)

    assert server.config.agents == names and server.board.agent_names == names
    assert [spec.capabilities for spec in server.board.mission.agents] == [
        tuple(a['capabilities']) for a in FLEET]
    for agent, spec in zip(agents, FLEET):
        assert agent.config.speed == spec['speed'] and agent.config.agents == names
        np.testing.assert_allclose(agent.position, [spec['x'], spec['y']])
    assert planner.config.agents == names
    assert planner.core.config.speeds == speeds
    # The observer starts each robot at its own speed, relative to the modelled agent_speed.
    np.testing.assert_allclose(planner.core.model.observer.speed_factor,
                               np.array(speeds) / planner.config.agent_speed)

    assert spin_until(executor, lambda: (server.task_status == DONE).all(), 40.0), \
        server.task_status
    done_by = {TASKS[j]['name']: server.board.record(j).completed_by for j in range(len(TASKS))}
    assert {done_by['crate_a'], done_by['crate_b']} <= {'lifter1', 'lifter2'}, done_by
    assert not {done_by[k] for k in ('photo_a', 'photo_b', 'photo_c')} & {'lifter1', 'lifter2'}
    assert not planner.rejected and not server.rejected


def run(exe, *args):
    return subprocess.run([str(SCRIPTS / exe), *args], stdin=subprocess.DEVNULL,
                          capture_output=True, text=True, timeout=120, env=child_env())


def one_line_exit_2(proc, exe, *words):
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2, proc.stderr
    assert len(lines) == 1 and lines[0].startswith(f'{exe}: '), proc.stderr
    for word in words:
        assert word in lines[0], lines[0]


def test_a_mission_file_naming_other_agents_is_refused_not_defaulted(tmp_path):
    fleet = [{'name': 'alpha', 'x': 1.0, 'y': 1.0}, {'name': 'beta', 'x': 3.0, 'y': 1.0}]
    mission, _ = write_files(tmp_path, fleet=fleet, tasks=TASKS[-1:])
    proc = run('task_server', '--ros-args', '-p', f'mission_file:={mission}')
    one_line_exit_2(proc, 'task_server', 'robot1, robot2 not in the file', 'alpha, beta',
                    'fleet_file')


def test_every_node_refuses_parameters_that_disagree_with_the_fleet(tmp_path):
    mission, params = write_files(tmp_path)
    base = ['--ros-args', '--params-file', str(params)]
    one_line_exit_2(run('planner', *base, '-p', 'agents:=[lifter1, rover]'), 'planner',
                    'parameter agents is', "'rover']", 'lifter1', str(mission))
    one_line_exit_2(run('task_server', *base, '-p', 'pose_sources:=[odom, odom, odom, odom, '
                        'amcl_pose]'), 'task_server', 'parameter pose_sources is')
    one_line_exit_2(run('agent', *base, '-r', '__ns:=/scout1', '-p', 'speed:=1.0'), 'agent',
                    'parameter speed is 1.0', 'says 2.2')
    one_line_exit_2(run('agent', *base, '-r', '__ns:=/robot9'), 'agent',
                    "agent 'robot9' is not in")
    # A mission file whose agents differ from the fleet's.
    other = tmp_path / 'other.yaml'
    other.write_text(yaml.safe_dump({'agents': [dict(a, speed=1.0) for a in FLEET]}))
    one_line_exit_2(run('task_server', *base, '-p', f'fleet_file:={other}'), 'task_server',
                    'agent lifter1 speed is 0.9 in the file but 1.0')
