# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The planner node against its topic contract (docs/design.md), in process.

The fake task server and agents are planner_stack.py; policies and startup errors are
test_planner_startup.py.
"""

import dataclasses
from dataclasses import replace
import math
from pathlib import Path
import time

from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
from rclpy.parameter import Parameter
from std_msgs.msg import Int32MultiArray, MultiArrayDimension

from mission_common import messages, qos
from mission_common.node_params import read_config
from mission_common.testing import spin_for, spin_until
from mission_planner.node.planner_node import decision_time_values, Planner, PlannerParams
from mission_planner.policy.protocol import DecidedBy
from planner_helpers import AGENTS, distance_costs, TASKS
from planner_stack import odom, overrides, policy_for_tests, stack_factory, stamp

#: The planner parameters that only take effect at startup.
STARTUP_ONLY = {'agents', 'pose_sources', 'policy', 'policy_file', 'encoding', 'fallback',
                'world_size', 'frame_id', 'odom_frame_id', 'task_radius', 'model_grid',
                'model_region_prior', 'model_file', 'fleet', 'fleet_file', 'goal_interfaces',
                'world_bounds', 'map_file', 'path_costs', 'robot_radius', 'planning_resolution'}

# The fake stack and the 2 x 3 policy of planner_stack.py, as this module's fixtures.
stack = pytest.fixture(stack_factory, name='stack')
policy_path = pytest.fixture(policy_for_tests, scope='module', name='policy_path')
# The package's own config folder (colcon runs the tests from the package's source folder).
CONFIG = Path(__file__).resolve().parents[1] / 'config'


# -- the contract ----------------------------------------------------------------------------

def test_allocations_follow_the_policy_respect_masks_and_are_latched(stack, executor):
    planner, fake = stack(positions=((0.5, 0.5), (3.5, 3.4)))
    assert spin_until(executor, lambda: fake.last_alloc == [0, 1], 3.0), fake.allocs
    # robot2 may not do task 1 (inf), task 0 is done: robot2 takes task 2, robot1 task 1.
    costs = distance_costs([fake.xy[a] for a in AGENTS], TASKS)
    costs[1, 1] = math.inf
    fake.publish_status([2, 0, 0])
    fake.publish_costs(costs)
    assert spin_until(executor, lambda: fake.last_alloc == [1, 2], 3.0), fake.allocs
    since = len(fake.allocs) - 1
    spin_for(executor, 0.3)
    assert fake.allocs[since:] and all(a[1] != 1 and 0 not in a for a in fake.allocs[since:])
    # Published on change only (latched): never the same allocation twice in a row.
    assert all(a != b for a, b in zip(fake.allocs, fake.allocs[1:])), fake.allocs
    assert planner.core.counters['timer_decisions'] > len(fake.allocs)
    # A late joiner gets the last allocation (latched).
    late = []
    sub = fake.create_subscription(Int32MultiArray, 'allocations',
                                   lambda m: late.append(list(m.data)), qos.LATCHED)
    assert spin_until(executor, lambda: late, 3.0)
    assert late[0] == [1, 2]
    fake.destroy_subscription(sub)


def test_goal_pose_is_sent_on_change_and_resent_without_progress(stack, executor):
    # goal_retry_s well above one spin step below, so a loaded machine's slow spin is no stall.
    planner, fake = stack(goal_retry_s=0.4)
    assert spin_until(executor, lambda: fake.goals['robot1'] and fake.goals['robot2'], 3.0)
    goal = fake.goals['robot1'][0]
    assert goal.header.frame_id == 'map'
    assert (goal.pose.position.x, goal.pose.position.y) == (1.0, 1.0)
    assert (fake.goals['robot2'][0].pose.position.x,
            fake.goals['robot2'][0].pose.position.y) == (3.0, 3.0)
    # Nobody moves: the goals are sent again every goal_retry_s.
    n1 = len(fake.goals['robot1'])
    assert spin_until(executor, lambda: len(fake.goals['robot1']) >= n1 + 2, 5.0)
    # robot1 drives toward its goal: no resend while it progresses.
    n1 = len(fake.goals['robot1'])
    for k in range(1, 11):
        fake.move('robot1', (0.5 + 0.04 * k, 0.5 + 0.04 * k), costs=False)
        spin_for(executor, 0.05)
    assert len(fake.goals['robot1']) <= n1 + 1
    assert planner.core.counters['goals_resent'] >= 2


def test_a_robot_subscribing_late_gets_its_goal_when_it_matches(stack, executor, make_node):
    # goal_pose is volatile: without the resend on a new match, a robot whose subscription
    # comes after the goal was sent waits for the goal retry (here far beyond the test).
    planner, fake = stack(goal_retry_s=1000.0)
    assert spin_until(executor, lambda: fake.goals['robot1'], 3.0)
    late = []
    robot = make_node('late_robot')
    robot.create_subscription(PoseStamped, 'robot1/goal_pose', late.append, qos.RELIABLE)
    assert spin_until(executor, lambda: late, 3.0), 'the late subscriber got no goal'
    assert (late[0].pose.position.x, late[0].pose.position.y) == (1.0, 1.0)
    assert planner.core.counters['goals_resent'] == 0


def test_an_agent_that_drops_out_loses_its_task_and_rejoins_event_driven(stack, executor,
                                                                          capfd):
    # decision_rate 0.2 Hz: the regular decision never comes in this test, so every decision
    # below is event-driven (availability changes are urgent).
    planner, fake = stack(positions=((0.5, 0.5), (3.2, 1.2)), tasks=TASKS[2:],
                          decision_rate=0.2, odom_timeout=0.25)
    assert spin_until(executor, lambda: fake.last_alloc == [-1, 0], 3.0), fake.allocs
    capfd.readouterr()
    fake.live.discard('robot2')
    assert spin_until(executor, lambda: fake.last_alloc == [0, -1], 3.0), fake.allocs
    # Said in the log too (once), not only in /diagnostics.
    log = capfd.readouterr().err
    assert log.count('robot2 dropped out: no pose for ') == 1, log
    assert '[WARN]' in log.split('robot2 dropped out')[0].splitlines()[-1]
    assert '(timeout 0.25 s); masked out, its task goes back to the others' in log
    assert planner.core.stats(planner.core.last.time)['unavailable'] == 'robot2'
    assert spin_until(executor, lambda: fake.goals['robot1'], 1.0), 'robot1 got no goal'
    assert (fake.goals['robot1'][-1].pose.position.x, fake.goals['robot1'][-1].pose.position.y
            ) == tuple(TASKS[2])
    fake.live.add('robot2')
    assert spin_until(executor, lambda: fake.last_alloc == [-1, 0], 3.0), fake.allocs
    log = capfd.readouterr().err
    assert log.count('robot2 rejoined: its pose resumed after ') == 1, log
    assert '[INFO]' in log.split('robot2 rejoined')[0].splitlines()[-1]
    assert planner.core.counters['timer_decisions'] == 0
    assert planner.core.counters['event_decisions'] >= 3


def test_a_completed_task_is_reallocated_at_the_next_regular_decision(stack, executor):
    planner, fake = stack(decision_rate=2.0)
    assert spin_until(executor, lambda: fake.last_alloc == [0, 1], 3.0)
    ticks = planner.core.counters['timer_decisions']
    fake.publish_status([2, 0, 0])
    assert spin_until(executor, lambda: fake.last_alloc == [2, 1], 2.0), fake.allocs
    assert planner.core.last.trigger == 'timer'
    assert planner.core.counters['timer_decisions'] > ticks
    # With event_decisions:=all the completion decides at once (a fresh stack: same topics).
    stack.stop(planner)
    stack.stop(fake)
    fast, fake2 = stack(decision_rate=0.2, event_decisions='all')
    assert spin_until(executor, lambda: fake2.last_alloc == [0, 1], 3.0)
    fake2.publish_status([2, 2, 0])
    fast.core.set_options(replace(fast.core.options, hold_s=0.0))  # the hold is 5 s here
    assert spin_until(executor, lambda: fake2.last_alloc == [2, -1], 2.0), fake2.allocs
    assert fast.core.counters['timer_decisions'] == 0


def test_events_all_decides_on_the_odometry_that_changes_the_state(stack, executor):
    planner, fake = stack(decision_rate=0.2, event_decisions='all')
    assert spin_until(executor, lambda: fake.last_alloc == [0, 1], 3.0)
    # The hold is one decision period (5 s here): shorten it instead of waiting it out.
    planner.core.set_options(replace(planner.core.options, hold_s=0.0))
    # robot1 now stands next to task 1, robot2 next to task 0: only odometry says so.
    fake.move('robot1', (3.1, 3.1), costs=False)
    fake.move('robot2', (0.9, 0.9), costs=False)
    assert spin_until(executor, lambda: fake.last_alloc == [1, 0], 2.0), fake.allocs
    assert planner.core.last.trigger == 'odom'


def test_watchdog_reports_greedy_until_a_task_is_done(stack, executor):
    planner, fake = stack(livelock_steps=5)
    watchdog = DecidedBy.GREEDY_WATCHDOG
    assert spin_until(executor, lambda: fake.last_diag.get('decided_by') == watchdog,
                      3.0), fake.last_diag
    diag = fake.last_diag
    assert diag['watchdog_active'] == 'True' and int(diag['watchdog_activations']) == 1
    assert diag['policy_now'] == DecidedBy.GREEDY_WATCHDOG and diag['_level'] == b'\x01'
    fake.publish_status([2, 0, 0])
    assert spin_until(executor, lambda: fake.last_diag.get('watchdog_active') == 'False', 3.0)


def test_diagnostics_and_markers(stack, executor, policy_path):
    planner, fake = stack(policy='learned', policy_file=str(policy_path))
    assert spin_until(executor, lambda: fake.diags and fake.markers
                      and fake.last_diag.get('decided_by'), 3.0)
    diag = fake.last_diag
    for key in ('state_index', 'value', 'decided_by', 'greedy_fallbacks', 'agents_available',
                'inputs_rejected', 'policy', 'decisions', 'allocation', 'model_correction',
                'speed_factor/robot1', 'prediction_error/robot2', 'predicted_remaining_s',
                'predicted_completion_s', 'decision_ms_p50', 'decision_ms_p99',
                'decision_wall_ms_p99'):
        assert key in diag, key
    assert float(diag['predicted_remaining_s']) > 0.0
    assert 0.0 < float(diag['decision_ms_p50']) <= float(diag['decision_ms_p99'])
    assert diag['decided_by'] in ('learned', 'greedy:unvisited')
    assert int(diag['state_index']) >= 0 and diag['agents_available'] == '2'
    assert diag['policy'] == str(policy_path)
    markers = fake.markers[-1].markers
    assert {m.ns for m in markers} >= {'tasks', 'agents', 'allocations', 'task_labels'}
    assert all(m.header.frame_id == 'map' for m in markers)
    tasks = [m for m in markers if m.ns == 'tasks']
    assert sorted(m.id for m in tasks) == [0, 1, 2]
    arrows = [m for m in markers if m.ns == 'allocations' and m.action == m.ADD]
    assert len(arrows) == sum(a >= 0 for a in fake.last_alloc)


def test_a_restarted_planner_recovers_from_the_latched_topics(stack, executor):
    planner, fake = stack()
    assert spin_until(executor, lambda: fake.last_alloc == [0, 1], 3.0)
    stack.stop(planner)
    fake.allocs.clear()
    again = Planner(context=planner.context, parameter_overrides=overrides())
    stack.add(again)
    assert spin_until(executor, lambda: fake.last_alloc == [0, 1], 3.0), fake.allocs
    assert again.core.n_tasks == 3


# -- bad input -------------------------------------------------------------------------------

def bad_costs(layout=None, data=None):
    msg = messages.cost_matrix_msg(np.ones((2, 3)))
    if layout is not None:
        msg.layout.dim = layout
    if data is not None:
        msg.data = data
    return msg


def test_bad_input_on_every_subscription_is_rejected_keeping_the_last_good_state(
        stack, executor):
    # A long odom_timeout: on a loaded machine the fake's odometry may pause, which would
    # change the allocation this test expects to stay.
    planner, fake = stack(odom_timeout=5.0)
    assert spin_until(executor, lambda: fake.last_alloc == [0, 1], 3.0)
    nan = float('nan')
    bad_status = messages.status_msg(np.zeros(3, dtype=np.uint8))
    bad_status.layout.dim[0].label = 'agents'
    sends = [
        (lambda: fake.send_odom('robot1', odom(nan, 1.0)), 'robot1/odom:non_finite_pose'),
        (lambda: fake.send_odom('robot1', odom(math.inf, 1.0)), 'robot1/odom:non_finite_pose'),
        (lambda: fake.send_odom('robot2', odom(3.0, 3.0, frame='odom')),
         'robot2/odom:wrong_frame_id'),
        (lambda: fake.send_odom('robot2', odom(3.0, 3.0, frame='')),
         'robot2/odom:empty_frame_id'),
        (lambda: fake.raw('tasks/costs', bad_costs(layout=[MultiArrayDimension(label='x')])),
         'tasks/costs:wrong_layout'),
        (lambda: fake.raw('tasks/costs', bad_costs(data=[1.0] * 5)), 'tasks/costs:wrong_size'),
        (lambda: fake.raw('tasks/costs', bad_costs(data=[1.0, -1.0, 1.0, 1.0, 1.0, 1.0])),
         'tasks/costs:negative_cost'),
        (lambda: fake.raw('tasks/costs', bad_costs(data=[1.0, nan, 1.0, 1.0, 1.0, 1.0])),
         'tasks/costs:nan_cost'),
        (lambda: fake.raw('tasks/costs', messages.cost_matrix_msg(np.ones((3, 3)))),
         'tasks/costs:wrong_size'),
        (lambda: fake.raw('tasks/status', messages.status_msg(np.array([0, 7, 0], np.uint8))),
         'tasks/status:status_out_of_range'),
        (lambda: fake.raw('tasks/status', bad_status), 'tasks/status:wrong_layout'),
        (lambda: fake.raw('tasks/poses', messages.pose_array_msg(np.array([[nan, 0.0]]), 'map',
                                                                 stamp())),
         'tasks/poses:non_finite_pose'),
        (lambda: fake.raw('tasks/poses', messages.pose_array_msg(TASKS, 'odom', stamp())),
         'tasks/poses:wrong_frame_id'),
        (lambda: fake.raw('tasks/poses', messages.pose_array_msg(TASKS, '', stamp())),
         'tasks/poses:empty_frame_id'),
    ]
    for send, key in sends:  # one at a time: latched topics keep only the last message
        before = planner.rejected.get(key, 0)
        send()
        assert spin_until(executor, lambda: planner.rejected.get(key, 0) > before, 2.0), key
    expected = {
        'robot1/odom:non_finite_pose': 2, 'robot2/odom:wrong_frame_id': 1,
        'robot2/odom:empty_frame_id': 1, 'tasks/costs:wrong_layout': 1,
        'tasks/costs:wrong_size': 2, 'tasks/costs:negative_cost': 1, 'tasks/costs:nan_cost': 1,
        'tasks/status:status_out_of_range': 1, 'tasks/status:wrong_layout': 1,
        'tasks/poses:non_finite_pose': 1, 'tasks/poses:wrong_frame_id': 1,
        'tasks/poses:empty_frame_id': 1,
    }
    assert planner.rejected == expected
    n, decided = len(fake.allocs), planner.core.counters['timer_decisions']
    spin_for(executor, 0.3)
    # It keeps deciding on the last good state, which leaves the allocation as it was.
    assert planner.core.counters['timer_decisions'] > decided
    assert fake.allocs[n:] == [] and planner.core.alloc.tolist() == [0, 1]
    np.testing.assert_array_equal(planner.core.snapshot.xy, TASKS)
    assert (planner.core.snapshot.status == 0).all()
    assert spin_until(executor, lambda: fake.last_diag.get('inputs_rejected') == '14', 2.0)
    assert fake.last_diag['rejected/tasks/costs:wrong_size'] == '2'


def test_a_flood_is_rejected_and_counted(stack, executor):
    planner, fake = stack(max_input_rate=20.0)
    assert spin_until(executor, lambda: fake.last_alloc == [0, 1], 3.0)
    # Bursts of 10 until enough are counted: the sensor QoS keeps only the last 5 of a burst
    # the planner has not taken yet, so how many arrive depends on the machine's load.
    deadline = time.monotonic() + 10.0
    while planner.rejected.get('robot1/odom:flood', 0) <= 20 and time.monotonic() < deadline:
        for _ in range(10):
            fake.send_odom('robot1', odom(0.5, 0.5))
        spin_for(executor, 0.02)
    assert planner.rejected.get('robot1/odom:flood', 0) > 20, planner.rejected
    spin_for(executor, 0.2)
    assert fake.last_alloc == [0, 1]


# -- parameters ------------------------------------------------------------------------------

def refused(node, name, value):
    before = node.get_parameter(name).value
    param = (Parameter(name, Parameter.Type.STRING_ARRAY, value) if value == []
             else Parameter(name, value=value))
    result = node.set_parameters([param])[0]
    assert not result.successful, f'{name} := {value!r} was accepted'
    assert node.get_parameter(name).value == before
    return result.reason


def test_invalid_parameter_updates_are_refused_with_a_reason(stack):
    planner, _ = stack(publish=False)
    for value in (0.0, -1.0, math.nan, math.inf):
        for name in ('decision_rate', 'odom_timeout', 'goal_retry_s', 'max_input_rate'):
            assert name in refused(planner, name, value)
    assert 'event_decisions' in refused(planner, 'event_decisions', 'often')
    assert 'livelock_steps' in refused(planner, 'livelock_steps', -1)
    # Start-up-only parameters are declared read-only: rclpy refuses any new value.
    for name, value in [('agents', []), ('agents', ['robot1', 'robot2', 'robot3']),
                        ('encoding', 'nope'), ('fallback', 'greedy'), ('policy', 'greedy'),
                        ('policy_file', '/tmp/other.npz'), ('world_size', 2.0),
                        ('frame_id', 'odom'), ('odom_frame_id', 'odom')]:
        assert 'read-only' in refused(planner, name, value)
    for field in dataclasses.fields(PlannerParams):
        described = planner.describe_parameter(field.name)
        assert described.read_only == (field.name in STARTUP_ONLY), field.name
    ok = planner.set_parameters([Parameter('decision_rate', value=5.0),
                                 Parameter('livelock_steps', value=7)])
    assert all(r.successful for r in ok)
    assert planner.config.decision_rate == 5.0
    assert planner.core.options.livelock_steps == 7
    assert planner.core.options.hold_s == pytest.approx(0.2)
    # The observer's switch and gains change at run time; a gain out of (0, 1) is refused.
    assert 'model_gain' in refused(planner, 'model_gain', 1.0)
    assert 'model_clip' in refused(planner, 'model_clip', 1.0)
    ok = planner.set_parameters([Parameter('model_correction', value=False),
                                 Parameter('model_gain', value=0.1)])
    assert all(r.successful for r in ok)
    assert planner.core.options.model_correction is False
    assert planner.core.model.observer.params.gain == 0.1


def test_the_params_files_are_valid_and_match_the_defaults(ros_context):
    for name in ('planner.yaml', 'mission.yaml'):
        node = Planner(context=ros_context, cli_args=['--ros-args', '--params-file',
                                                      str(CONFIG / name)])
        try:
            assert read_config(node, PlannerParams) == PlannerParams()
        finally:
            node.destroy_node()
    node = Planner(context=ros_context, cli_args=[
        '--ros-args', '--params-file', str(CONFIG / 'planner.yaml'), '-p', 'decision_rate:=7.0'])
    try:
        assert node.config.decision_rate == 7.0  # -p after the file wins
    finally:
        node.destroy_node()


def test_decision_times_are_reported_as_percentiles():
    assert decision_time_values([]) == {}
    times = [(0.002 * k, 0.001 * k) for k in range(1, 101)]
    assert decision_time_values(times) == {
        'decision_ms_p50': '51.000', 'decision_ms_p99': '99.000',
        'decision_wall_ms_p99': '198.000'}
