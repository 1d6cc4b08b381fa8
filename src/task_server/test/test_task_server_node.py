# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The task server node against its topic contract (docs/design.md), in process.

The fake fleet (``task_server_support``) stands in for the agents and the planner; persistence
and restarts are in test_task_server_restart.py.
"""

import math

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray
import numpy as np
import pytest
from rclpy.parameter import Parameter
from std_msgs.msg import Float32MultiArray, MultiArrayDimension, UInt8MultiArray
import yaml

from mission_common import messages, qos
from mission_common.costs import CostWeights, coupling_costs
from mission_common.mission import load_mission, Mission, random_mission
from mission_common.node_params import read_config
from mission_common.testing import (
    overrides,
    send_until_counted,
    shadowed_node_attributes,
    spin_until,
)
from task_server import task_server_node
from task_server.store import MissionStore
from task_server.task_server_node import main, TaskServer, TaskServerConfig
from task_server_support import (
    CONFIG,
    costs_of,
    expected_costs,
    FakeFleet,
    latest,
    MISSIONS,
    status_of,
    wait_status,
    write_mission,
    write_plain_mission,
)


def diagnostics_values(executor, node, predicate, timeout_sec=4.0):
    def values(msg):
        return {kv.key: kv.value for s in msg.status if s.name.startswith('task_server')
                for kv in s.values}

    msg = latest(executor, node, DiagnosticArray, '/diagnostics',
                 lambda m: bool(values(m)) and predicate(values(m)), timeout_sec, qos.RELIABLE)
    return values(msg)


@pytest.fixture
def plain_mission(tmp_path):
    return write_plain_mission(tmp_path)


def test_latched_topics_reach_a_late_joiner(spawn, executor, make_node):
    server = spawn(TaskServer, parameter_overrides=overrides(seed=7, random_tasks=4))
    spin_until(executor, lambda: server.mission_time > 0.3)
    late = make_node('late_joiner')
    poses = latest(executor, late, PoseArray, 'tasks/poses')
    costs = latest(executor, late, Float32MultiArray, 'tasks/costs')
    status = latest(executor, late, UInt8MultiArray, 'tasks/status')
    assert len(poses.poses) == 4 and poses.header.frame_id == 'map'
    assert [d.label for d in costs.layout.dim] == ['agents', 'tasks']
    assert costs_of(costs).shape == (2, 4)
    assert status_of(status) == [0, 0, 0, 0]
    # The random mission is the seeded core one.
    ref = random_mission(np.random.default_rng(7), 2, 4, world_size=4.0, radius=0.05,
                         agent_names=['robot1', 'robot2'])
    xy = np.array([[p.position.x, p.position.y] for p in poses.poses])
    np.testing.assert_allclose(xy, ref.task_arrays().xy)


def test_cost_matrix_matches_the_core_model_for_the_shipped_mission(spawn, executor, make_node):
    mission = load_mission(MISSIONS / 'constrained.yaml')
    weights = CostWeights(lateness=1.0, dwell=0.2)
    # Rows follow the `agents` parameter, not the file: reverse them.
    agents = ['robot2', 'robot1']
    xy = [(3.0, 1.0), (0.2, 0.4)]
    mission = Mission(tuple(next(a for a in mission.agents if a.name == n) for n in agents),
                      mission.tasks, mission.world_size)
    spawn(FakeFleet, agents=agents, xy=xy)
    spawn(TaskServer, parameter_overrides=overrides(
        agents=agents, mission_file=str(MISSIONS / 'constrained.yaml'), lateness_weight=1.0,
        dwell_weight=0.2))
    probe = make_node('probe')
    want = expected_costs(mission, xy, weights=weights)
    assert np.isinf(want).sum() == 2  # the couplings forbid two pairs
    msg = latest(executor, probe, Float32MultiArray, 'tasks/costs',
                 lambda m: np.allclose(costs_of(m), want, rtol=1e-6))
    n, m = len(agents), len(mission.tasks)
    dims = msg.layout.dim
    assert [(d.label, d.size, d.stride) for d in dims] == [('agents', n, n * m),
                                                           ('tasks', m, m)]
    np.testing.assert_array_equal(np.isinf(costs_of(msg)), np.isinf(want))


def test_wait_weight_is_applied_over_time(spawn, executor, make_node, tmp_path):
    path = write_mission(tmp_path / 'window.yaml', [{'name': 'robot1'}],
                         [{'x': 1.0, 'y': 0.0, 'window_open': 5.0, 'priority': 2.0}])
    mission = load_mission(path)
    weights = CostWeights(wait=0.5)
    spawn(FakeFleet, agents=['robot1'], xy=[(0.0, 0.0)])
    server = spawn(TaskServer, parameter_overrides=overrides(
        agents=['robot1'], mission_file=path, wait_weight=0.5, cost_rate=50.0))
    probe = make_node('probe')
    plain = expected_costs(mission, [(0.0, 0.0)])

    def within_envelope(msg):
        c, t = costs_of(msg), server.mission_time
        # The wait cost falls with time: the message lies between now and 0.5 s ago.
        lo = expected_costs(mission, [(0.0, 0.0)], t=t, weights=weights)
        hi = expected_costs(mission, [(0.0, 0.0)], t=max(t - 0.5, 0.0), weights=weights)
        return bool((c >= lo - 1e-4).all() and (c <= hi + 1e-4).all())

    msg = latest(executor, probe, Float32MultiArray, 'tasks/costs', within_envelope)
    assert costs_of(msg)[0, 0] > plain[0, 0] + 0.5  # 0.5 * (5 - t) / 2 with t < 3


def test_status_open_in_progress_done_with_dwell_and_window(spawn, executor, make_node,
                                                            tmp_path):
    db = tmp_path / 'mission.db'
    path = write_mission(tmp_path / 'm.yaml',
                         [{'name': 'robot1', 'x': 0.0, 'y': 0.0},
                          {'name': 'robot2', 'x': 2.0, 'y': 0.5}],
                         [{'x': 1.0, 'y': 1.0},
                          {'x': 3.0, 'y': 3.0, 'dwell': 0.3},
                          {'x': 2.0, 'y': 0.5, 'window_open': 1.0}])
    fleet = spawn(FakeFleet, agents=['robot1', 'robot2'], xy=[(0.0, 0.0), (2.0, 0.5)])
    server = spawn(TaskServer, parameter_overrides=overrides(mission_file=path,
                                                             database=str(db)))
    probe = make_node('probe')
    assert wait_status(executor, probe, lambda s: s == [0, 0, 0]) == [0, 0, 0]

    # robot2 sits on task 2 from the start, but its window opens at t = 1 s.
    fleet.allocate([0, 2])
    assert wait_status(executor, probe, lambda s: s[0] == 1 and s[2] == 1) == [1, 0, 1]
    fleet.xy['robot1'] = (1.0, 1.0)
    assert wait_status(executor, probe, lambda s: s[0] == 2)[0] == 2
    early = server.mission_time
    if early < 0.9:
        assert server.task_status[2] == 1, 'task 2 done before its window opened'

    # Dwell: 0.3 s within the radius.
    fleet.allocate([1, 2])
    t_move = server.mission_time
    fleet.xy['robot1'] = (3.0, 3.0)
    assert wait_status(executor, probe, lambda s: s[1] == 1)[1] == 1
    assert wait_status(executor, probe, lambda s: s == [2, 2, 2]) == [2, 2, 2]

    with MissionStore(str(db)) as store:
        records = store.tasks()
    assert [r.done for r in records] == [True, True, True]
    assert [r.completed_by for r in records] == ['robot1', 'robot1', 'robot2']
    assert records[1].completed_at >= t_move + 0.3 - 1e-6
    assert records[1].dwell_done >= 0.3 - 1e-9
    assert records[2].completed_at >= 1.0
    assert records[0].completed_at <= records[1].completed_at
    # Costs of done tasks are exactly 0, and were republished on the status change.
    costs = latest(executor, probe, Float32MultiArray, 'tasks/costs',
                   lambda m: not costs_of(m).any())
    assert costs_of(costs).shape == (2, 3)


def test_bad_inputs_are_counted_per_reason_and_state_is_kept(spawn, executor, make_node,
                                                             plain_mission):
    fleet = spawn(FakeFleet, agents=['robot1', 'robot2'], xy=[(0.0, 0.0), (4.0, 4.0)])
    server = spawn(TaskServer, parameter_overrides=overrides(mission_file=plain_mission,
                                                             max_add_rate=2.0))
    probe = make_node('probe')
    want = expected_costs(load_mission(plain_mission), [(0.0, 0.0), (4.0, 4.0)])
    latest(executor, probe, Float32MultiArray, 'tasks/costs',
           lambda m: np.allclose(costs_of(m), want))
    fleet.allocate([1, -1])
    assert wait_status(executor, probe, lambda s: s == [0, 1, 0]) == [0, 1, 0]
    fleet.running = False  # from here on only bad odometry arrives

    def odom(x, y, frame='map'):
        return lambda: fleet.send_odom('robot1', x, y, frame)

    bad_odom = {'non_finite_pose': odom(math.nan, 1.0), 'empty_frame_id': odom(1.0, 1.0, ''),
                'wrong_frame_id': odom(1.0, 1.0, 'odom')}
    for reason, publish in bad_odom.items():
        send_until_counted(executor, server, f'robot1/odom:{reason}', publish)
    send_until_counted(executor, server, 'robot2/odom:non_finite_pose',
                       lambda: fleet.send_odom('robot2', 1.0, math.inf))

    wrong_layout = messages.allocation_msg([0, -1])
    wrong_layout.layout.dim = [MultiArrayDimension(label='tasks', size=2, stride=2)]
    bad_alloc = {'unknown_agent': messages.allocation_msg([0]),
                 'unknown_task': messages.allocation_msg([3, -1]),
                 'dual_allocation': messages.allocation_msg([2, 2]),
                 'wrong_layout': wrong_layout}
    for reason, msg in bad_alloc.items():
        send_until_counted(executor, server, f'allocations:{reason}',
                           lambda msg=msg: fleet.alloc_pub.publish(msg))

    def add(x, y, frame):
        return lambda: fleet.add_pub.publish(messages.pose_stamped_msg(
            x, y, frame, probe.get_clock().now().to_msg()))

    for reason, publish in {'non_finite_pose': add(math.nan, 0.0, 'map'),
                            'empty_frame_id': add(1.0, 1.0, ''),
                            'wrong_frame_id': add(1.0, 1.0, 'base_link')}.items():
        send_until_counted(executor, server, f'tasks/add:{reason}', publish)
    flood = add(1.0, 1.0, 'odom')
    send_until_counted(executor, server, 'tasks/add:flood',
                       lambda: [flood() for _ in range(20)])

    # Last good state kept: positions, allocation, tasks.
    np.testing.assert_allclose(server.costs(), want)
    assert list(server.task_status) == [0, 1, 0]
    poses = latest(executor, probe, PoseArray, 'tasks/poses')
    assert len(poses.poses) == 3
    keys = [f'rejected/robot1/odom:{r}' for r in bad_odom] + [
        f'rejected/allocations:{r}' for r in bad_alloc] + [
        f'rejected/tasks/add:{r}' for r in ('non_finite_pose', 'empty_frame_id',
                                            'wrong_frame_id', 'flood')]
    values = diagnostics_values(executor, probe,
                                lambda v: all(int(v.get(k, 0)) >= 1 for k in keys))
    assert int(values['inputs_rejected']) >= len(keys)
    assert (values['tasks'], values['open'], values['in_progress'], values['done']) == (
        '3', '2', '1', '0')
    assert values['allocation'] == '1 -1'


def test_parameter_updates_are_validated_and_take_effect(spawn, executor, make_node,
                                                         tmp_path):
    path = write_mission(tmp_path / 'dwell.yaml', [{'name': 'robot1'}],
                         [{'x': 1.0, 'y': 0.0, 'dwell': 2.0}])
    spawn(FakeFleet, agents=['robot1'], xy=[(0.0, 0.0)])
    server = spawn(TaskServer, parameter_overrides=overrides(agents=['robot1'],
                                                             mission_file=path))
    probe = make_node('probe')
    for name, value, why in [('cost_rate', 0.0, 'cost_rate'), ('cost_rate', -3.0, 'cost_rate'),
                             ('odom_timeout', 0.0, 'odom_timeout'),
                             ('wait_weight', -1.0, 'wait'),
                             ('dwell_weight', math.nan, 'dwell'),
                             ('max_add_rate', 0.0, 'max_add_rate'),
                             ('agents', ['robot1', 'robot1'], 'read-only'),
                             ('random_tasks', 5, 'read-only')]:
        result = server.set_parameters([Parameter(name, value=value)])[0]
        assert not result.successful, name
        assert why in result.reason, (name, result.reason)
    assert server.get_parameter('cost_rate').value == 10.0
    assert server.get_parameter('wait_weight').value == 0.0

    mission = load_mission(path)
    assert server.set_parameters([Parameter('dwell_weight', value=1.5)])[0].successful
    want = expected_costs(mission, [(0.0, 0.0)], weights=CostWeights(dwell=1.5),
                          dwell_done=np.zeros(1))
    msg = latest(executor, probe, Float32MultiArray, 'tasks/costs',
                 lambda m: np.allclose(costs_of(m), want))
    assert costs_of(msg)[0, 0] == pytest.approx(0.95 + 1.5 * 2.0, rel=1e-6)
    assert server.set_parameters([Parameter('cost_rate', value=40.0)])[0].successful
    assert server._cost_timer.timer_period_ns == 25_000_000


def test_params_file_takes_effect(spawn, executor, make_node, tmp_path):
    path = tmp_path / 'params.yaml'
    path.write_text(yaml.safe_dump({'task_server': {'ros__parameters': {
        'agents': ['a', 'b', 'c'], 'random_tasks': 5, 'seed': 3, 'frame_id': 'world'}}}))
    server = spawn(TaskServer, cli_args=['--ros-args', '--params-file', str(path)])
    assert server.get_parameter('agents').value == ['a', 'b', 'c']
    poses = latest(executor, make_node('probe'), PoseArray, 'tasks/poses')
    assert len(poses.poses) == 5 and poses.header.frame_id == 'world'
    assert server.costs().shape == (3, 5)


def test_shipped_params_file_is_the_defaults(spawn):
    server = spawn(TaskServer, cli_args=['--ros-args', '--params-file',
                                         str(CONFIG / 'task_server.yaml')])
    assert read_config(server, TaskServerConfig) == TaskServerConfig()
    data = yaml.safe_load((CONFIG / 'task_server.yaml').read_text())
    fields = set(TaskServerConfig.__dataclass_fields__)
    assert set(data['/**/task_server']['ros__parameters']) == fields


def test_shipped_missions_load():
    files = sorted(MISSIONS.glob('*.yaml'))
    assert files
    for f in files:
        mission = load_mission(f)
        assert len(mission.agents) == 2 and len(mission.tasks) == 3
    constrained = load_mission(MISSIONS / 'constrained.yaml')
    assert any(k.dwell > 0 for k in constrained.tasks)
    assert any(k.window_open > 0 or math.isfinite(k.window_close) for k in constrained.tasks)
    assert np.isinf(coupling_costs(constrained)).any()


def test_bad_startup_parameters_are_refused(ros_context):
    for params in [overrides(agents=['']), overrides(cost_rate=0.0), overrides(world_size=-1.0),
                   overrides(mission_file='/nonexistent/mission.yaml')]:
        with pytest.raises(ValueError):
            TaskServer(context=ros_context, parameter_overrides=params)


def test_help_prints_usage_without_ros(capsys):
    import rclpy
    assert main(['task_server', '--help', '--ros-args', '-p', 'seed:=1']) == 0
    out = capsys.readouterr().out
    assert 'usage: task_server' in out
    for name in TaskServerConfig.__dataclass_fields__:
        assert f'  {name} (' in out
    for topic in ('tasks/poses', 'tasks/costs', 'tasks/status', 'tasks/add', 'allocations',
                  '<agent>/odom', '/diagnostics'):
        assert topic in out
    assert not rclpy.ok()


def test_node_attributes_do_not_shadow_node_properties(make_node):
    assert not shadowed_node_attributes(task_server_node, make_node('plain'))
