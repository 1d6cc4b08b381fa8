"""The planner node against its topic contract (docs/design.md), in process.

A fake stack node stands in for the task server and the agents: it publishes the latched task
topics and odometry for every live agent at 50 Hz from positions the test sets, and records
what the planner publishes (allocations, goal poses, markers, diagnostics). Rates are high
(decision_rate 20 Hz) so every test takes a fraction of a second of ROS time.
"""

import math
import os
from pathlib import Path
import subprocess
import sys

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray, PoseStamped
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Float32MultiArray, Int32MultiArray, MultiArrayDimension, UInt8MultiArray
from visualization_msgs.msg import MarkerArray

from mission_common import messages, qos
from mission_common.node_params import read_config
from mission_planner.planner_core import GREEDY_NO_POLICY, GREEDY_WATCHDOG
from mission_planner.planner_node import main, Planner, PlannerParams, PlannerStartupError
from mission_planner.policy_file import (
    DEFAULT_ENCODING,
    load_policy,
    save_policy,
    shipped_policy_path,
)
from ros_helpers import spin_for, spin_until

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / 'src' / 'mission_planner' / 'config'
AGENTS = ('robot1', 'robot2')
TASKS = np.array([[1.0, 1.0], [3.0, 3.0], [3.0, 1.0]])
FAST = {'decision_rate': 20.0, 'odom_timeout': 0.3, 'goal_retry_s': 0.3, 'policy': 'greedy'}


def overrides(**values):
    return [Parameter(k, value=v) for k, v in {**FAST, **values}.items()]


def distance_costs(agent_xy, task_xy):
    d = np.asarray(agent_xy)[:, None, :] - np.asarray(task_xy)[None, :, :]
    return np.sqrt((d * d).sum(-1))


def _stamp():
    return Time()


def odom(x, y, frame='map'):
    return messages.odometry_msg(x, y, 0.0, 0.0, frame, 'base_link', _stamp())


class FakeStack(Node):
    """Task topics (latched), odometry of the live agents at 50 Hz, and recorders."""

    def __init__(self, agents=AGENTS, **kwargs):
        super().__init__('fake_stack', **kwargs)
        self.agents = list(agents)
        self.xy = {a: None for a in self.agents}
        self.live = set(self.agents)
        self.task_xy = TASKS
        self._pub_poses = self.create_publisher(PoseArray, 'tasks/poses', qos.LATCHED)
        self._pub_costs = self.create_publisher(Float32MultiArray, 'tasks/costs', qos.LATCHED)
        self._pub_status = self.create_publisher(UInt8MultiArray, 'tasks/status', qos.LATCHED)
        self._pub_odom = {a: self.create_publisher(Odometry, f'{a}/odom', qos.SENSOR)
                          for a in self.agents}
        self.allocs, self.goals, self.diags, self.markers = [], {a: [] for a in agents}, [], []
        self._subs = [
            self.create_subscription(Int32MultiArray, 'allocations',
                                     lambda m: self.allocs.append(list(m.data)), qos.LATCHED),
            self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag,
                                     qos.RELIABLE),
            self.create_subscription(MarkerArray, 'mission/markers', self.markers.append,
                                     qos.RELIABLE),
        ] + [self.create_subscription(PoseStamped, f'{a}/goal_pose',
                                      lambda m, a=a: self.goals[a].append(m), qos.RELIABLE)
             for a in self.agents]
        self._odom_timer = self.create_timer(0.02, self._tick)

    def _on_diag(self, msg):
        for status in msg.status:
            if status.name.startswith('planner'):
                self.diags.append({kv.key: kv.value for kv in status.values} | {
                    '_level': status.level, '_message': status.message})

    def _tick(self):
        for a in self.live:
            if self.xy[a] is not None:
                self._pub_odom[a].publish(odom(*self.xy[a]))

    def send_odom(self, agent, msg):
        self._pub_odom[agent].publish(msg)

    def publish_tasks(self, task_xy=TASKS, status=None, costs=None):
        self.task_xy = np.asarray(task_xy, dtype=float)
        m = len(self.task_xy)
        self._pub_poses.publish(messages.pose_array_msg(self.task_xy, 'map', _stamp()))
        self.publish_status([0] * m if status is None else status)
        self.publish_costs(costs)

    def publish_costs(self, costs=None):
        if costs is None:
            costs = distance_costs([self.xy[a] for a in self.agents], self.task_xy)
        self._pub_costs.publish(messages.cost_matrix_msg(np.asarray(costs, dtype=float)))

    def publish_status(self, status):
        self._pub_status.publish(messages.status_msg(np.asarray(status, dtype=np.uint8)))

    def raw(self, topic, msg):
        pub = {'tasks/poses': self._pub_poses, 'tasks/costs': self._pub_costs,
               'tasks/status': self._pub_status}[topic]
        pub.publish(msg)

    def move(self, agent, xy, costs=True):
        self.xy[agent] = tuple(float(v) for v in xy)
        if costs and all(self.xy[a] is not None for a in self.agents):
            self.publish_costs()

    @property
    def last_alloc(self):
        return self.allocs[-1] if self.allocs else None

    @property
    def last_diag(self):
        return self.diags[-1] if self.diags else {}


def no_dual(alloc):
    taken = [j for j in alloc if j >= 0]
    return len(taken) == len(set(taken))


@pytest.fixture
def stack(ros_context, executor):
    """``stack(planner_overrides..., positions=...)`` -> (planner, fake); checks no dual ever."""
    made = []

    def factory(positions=((0.5, 0.5), (3.5, 3.5)), tasks=TASKS, publish=True, start=True,
                **params):
        fake = FakeStack(context=ros_context)
        executor.add_node(fake)
        made.append(fake)
        for a, xy in zip(AGENTS, positions):
            fake.move(a, xy, costs=False)
        if publish:
            fake.publish_tasks(tasks)
        planner = None
        if start:
            planner = Planner(context=ros_context, parameter_overrides=overrides(**params))
            executor.add_node(planner)
            made.append(planner)
        return planner, fake

    def stop(node):
        made.remove(node)
        executor.remove_node(node)
        node.destroy_node()

    factory.stop = stop
    factory.add = lambda node: (executor.add_node(node), made.append(node))
    try:
        yield factory
    finally:
        fakes = [n for n in made if isinstance(n, FakeStack)]
        for node in reversed(made):
            executor.remove_node(node)
            node.destroy_node()
        for fake in fakes:
            assert all(no_dual(a) for a in fake.allocs), fake.allocs


@pytest.fixture(scope='module')
def policy_path(tmp_path_factory):
    """Return the shipped 2 x 3 policy, or a small one trained here when none is shipped."""
    path = shipped_policy_path(2, 3, DEFAULT_ENCODING)
    if path is not None:
        return path
    from mission_planner.qlearning import QLearningConfig, train
    cfg = QLearningConfig(n_agents=2, n_tasks=3, encoding=DEFAULT_ENCODING,
                          total_steps=300_000, mask_idle=True)
    out = tmp_path_factory.mktemp('policy') / f'{DEFAULT_ENCODING}_2x3.npz'
    return save_policy(out, train(cfg).policy(), training=cfg.to_dict())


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
    spin_for(executor, 0.3)
    assert all(a[1] != 1 for a in fake.allocs[-3:])
    assert all(0 not in a for a in fake.allocs[-3:])
    # A late joiner gets the last allocation (latched).
    late = []
    sub = fake.create_subscription(Int32MultiArray, 'allocations',
                                   lambda m: late.append(list(m.data)), qos.LATCHED)
    assert spin_until(executor, lambda: late, 3.0)
    assert late[0] == [1, 2]
    fake.destroy_subscription(sub)


def test_goal_pose_is_sent_on_change_and_resent_without_progress(stack, executor):
    planner, fake = stack(goal_retry_s=0.2)
    assert spin_until(executor, lambda: fake.goals['robot1'] and fake.goals['robot2'], 3.0)
    goal = fake.goals['robot1'][0]
    assert goal.header.frame_id == 'map'
    assert (goal.pose.position.x, goal.pose.position.y) == (1.0, 1.0)
    assert (fake.goals['robot2'][0].pose.position.x,
            fake.goals['robot2'][0].pose.position.y) == (3.0, 3.0)
    # Nobody moves: the goals are sent again every goal_retry_s.
    n1 = len(fake.goals['robot1'])
    spin_for(executor, 0.7)
    assert len(fake.goals['robot1']) >= n1 + 2
    # robot1 drives toward its goal: no resend while it progresses.
    n1 = len(fake.goals['robot1'])
    for k in range(1, 11):
        fake.move('robot1', (0.5 + 0.04 * k, 0.5 + 0.04 * k), costs=False)
        spin_for(executor, 0.05)
    assert len(fake.goals['robot1']) <= n1 + 1
    assert planner.core.counters['goals_resent'] >= 2


def test_an_agent_that_drops_out_loses_its_task_and_rejoins_event_driven(stack, executor):
    # decision_rate 0.2 Hz: the regular decision never comes in this test, so every decision
    # below is event-driven (availability changes are urgent).
    planner, fake = stack(positions=((0.5, 0.5), (3.2, 1.2)), tasks=TASKS[2:],
                          decision_rate=0.2, odom_timeout=0.25)
    assert spin_until(executor, lambda: fake.last_alloc == [-1, 0], 3.0), fake.allocs
    fake.live.discard('robot2')
    assert spin_until(executor, lambda: fake.last_alloc == [0, -1], 3.0), fake.allocs
    assert planner.core.stats(planner.core.last.time)['unavailable'] == 'robot2'
    assert spin_until(executor, lambda: fake.goals['robot1'], 1.0), 'robot1 got no goal'
    assert (fake.goals['robot1'][-1].pose.position.x, fake.goals['robot1'][-1].pose.position.y
            ) == tuple(TASKS[2])
    fake.live.add('robot2')
    assert spin_until(executor, lambda: fake.last_alloc == [-1, 0], 3.0), fake.allocs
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
    # With event_decisions:=all the completion decides at once.
    fast, fake2 = stack(decision_rate=0.2, event_decisions='all')
    assert spin_until(executor, lambda: fake2.last_alloc == [2, 1], 3.0)
    fake2.publish_status([2, 2, 0])
    fast.core.update_settings(hold_s=0.0)  # the hold is one period (5 s) here
    assert spin_until(executor, lambda: fake2.last_alloc == [2, -1], 2.0), fake2.allocs
    assert fast.core.counters['timer_decisions'] == 0


def test_events_all_decides_on_the_odometry_that_changes_the_state(stack, executor):
    planner, fake = stack(decision_rate=0.2, event_decisions='all')
    assert spin_until(executor, lambda: fake.last_alloc == [0, 1], 3.0)
    # The hold is one decision period (5 s here): shorten it instead of waiting it out.
    planner.core.update_settings(hold_s=0.0)
    # robot1 now stands next to task 1, robot2 next to task 0: only odometry says so.
    fake.move('robot1', (3.1, 3.1), costs=False)
    fake.move('robot2', (0.9, 0.9), costs=False)
    assert spin_until(executor, lambda: fake.last_alloc == [1, 0], 2.0), fake.allocs
    assert planner.core.last.trigger == 'odom'


def test_watchdog_reports_greedy_until_a_task_is_done(stack, executor):
    planner, fake = stack(livelock_steps=5)
    assert spin_until(executor, lambda: fake.last_diag.get('decided_by') == GREEDY_WATCHDOG,
                      3.0), fake.last_diag
    diag = fake.last_diag
    assert diag['watchdog_active'] == 'True' and int(diag['watchdog_activations']) == 1
    assert diag['policy_now'] == GREEDY_WATCHDOG and diag['_level'] == b'\x01'
    fake.publish_status([2, 0, 0])
    assert spin_until(executor, lambda: fake.last_diag.get('watchdog_active') == 'False', 3.0)


def test_diagnostics_and_markers(stack, executor, policy_path):
    planner, fake = stack(policy='learned', policy_file=str(policy_path))
    assert spin_until(executor, lambda: fake.diags and fake.markers
                      and fake.last_diag.get('decided_by'), 3.0)
    diag = fake.last_diag
    for key in ('state_index', 'value', 'decided_by', 'greedy_fallbacks', 'agents_available',
                'inputs_rejected', 'policy', 'decisions', 'allocation'):
        assert key in diag, key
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
    planner, fake = stack()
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
                                                                 _stamp())),
         'tasks/poses:non_finite_pose'),
        (lambda: fake.raw('tasks/poses', messages.pose_array_msg(TASKS, 'odom', _stamp())),
         'tasks/poses:wrong_frame_id'),
        (lambda: fake.raw('tasks/poses', messages.pose_array_msg(TASKS, '', _stamp())),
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
    n = len(fake.allocs)
    spin_for(executor, 0.3)
    assert len(fake.allocs) > n and all(a == [0, 1] for a in fake.allocs[n:])
    np.testing.assert_array_equal(planner.core.snapshot.xy, TASKS)
    assert (planner.core.snapshot.status == 0).all()
    assert spin_until(executor, lambda: fake.last_diag.get('inputs_rejected') == '14', 2.0)
    assert fake.last_diag['rejected/tasks/costs:wrong_size'] == '2'


def test_a_flood_is_rejected_and_counted(stack, executor):
    planner, fake = stack(max_input_rate=20.0)
    assert spin_until(executor, lambda: fake.last_alloc == [0, 1], 3.0)
    for _ in range(20):
        for _ in range(10):
            fake.send_odom('robot1', odom(0.5, 0.5))
        spin_for(executor, 0.01)
    assert spin_until(executor, lambda: planner.rejected.get('robot1/odom:flood', 0) > 100,
                      3.0), planner.rejected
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
    assert 'agents must not be empty' in refused(planner, 'agents', [])
    assert 'unique' in refused(planner, 'agents', ['robot1', 'robot1'])
    assert 'unknown encoding' in refused(planner, 'encoding', 'nope')
    assert 'fallback' in refused(planner, 'fallback', 'sometimes')
    assert 'event_decisions' in refused(planner, 'event_decisions', 'often')
    assert 'livelock_steps' in refused(planner, 'livelock_steps', -1)
    assert 'startup' in refused(planner, 'agents', ['robot1', 'robot2', 'robot3'])
    assert 'startup' in refused(planner, 'policy_file', '/tmp/other.npz')
    ok = planner.set_parameters([Parameter('decision_rate', value=5.0),
                                 Parameter('livelock_steps', value=7)])
    assert all(r.successful for r in ok)
    assert planner.config.decision_rate == 5.0
    assert planner.core.settings.livelock_steps == 7
    assert planner.core.settings.hold_s == pytest.approx(0.2)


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


# -- policies and startup errors -------------------------------------------------------------

def test_policy_file_problems_are_one_line_startup_errors(ros_context, tmp_path, policy_path):
    missing = tmp_path / 'missing.npz'
    corrupt = tmp_path / 'corrupt.npz'
    corrupt.write_bytes(b'not a zip file at all')
    truncated = tmp_path / 'truncated.npz'
    truncated.write_bytes(Path(policy_path).read_bytes()[:200])
    cases = [(missing, 'no such policy file'), (corrupt, 'corrupt'), (truncated, 'corrupt'),
             (policy_path, 'expected 3 agents')]
    for path, problem in cases:
        agents = ['a', 'b', 'c'] if path == policy_path else list(AGENTS)
        with pytest.raises(PlannerStartupError) as err:
            Planner(context=ros_context, parameter_overrides=overrides(
                policy='learned', policy_file=str(path), agents=agents))
        message = str(err.value)
        assert str(path) in message and problem in message and '\n' not in message
    with pytest.raises(PlannerStartupError, match='encoding'):
        Planner(context=ros_context, parameter_overrides=overrides(
            policy='learned', policy_file=str(policy_path),
            encoding='paper' if DEFAULT_ENCODING != 'paper' else 'order'))


def test_fallback_greedy_runs_greedy_and_says_so(stack, executor, tmp_path):
    planner, fake = stack(policy='learned', policy_file=str(tmp_path / 'missing.npz'),
                          fallback='greedy')
    assert spin_until(executor, lambda: fake.last_alloc == [0, 1], 3.0)
    assert spin_until(executor, lambda: fake.last_diag.get('decided_by'), 2.0)
    assert fake.last_diag['decided_by'] == GREEDY_NO_POLICY
    assert 'missing.npz' in fake.last_diag['policy']
    assert fake.last_diag['_level'] == b'\x01'


def test_a_task_count_no_policy_covers_stops_the_planner(stack, executor, policy_path):
    tasks = np.array([[0.5 + 0.4 * k, 2.0] for k in range(7)])
    planner, fake = stack(tasks=tasks, policy='learned')
    assert spin_until(executor, lambda: planner.finished.done(), 3.0)
    assert planner.finished.result() == 2 and planner.failed
    assert '2 agents x 7 tasks' in planner.failure and '\n' not in planner.failure
    assert fake.allocs == []
    stack.stop(planner)
    stack.stop(fake)
    # A policy file for another task count: the message names the file.
    other, fake2 = stack(tasks=TASKS[:2], policy='learned', policy_file=str(policy_path))
    assert spin_until(executor, lambda: other.finished.done(), 3.0)
    assert str(policy_path) in other.failure and '2 tasks' in other.failure
    stack.stop(other)
    stack.stop(fake2)
    # With fallback:=greedy the same count is decided greedy.
    greedy, fake3 = stack(tasks=tasks, policy='learned', fallback='greedy')
    assert spin_until(executor, lambda: greedy.core.last is not None, 3.0)
    assert greedy.core.last.decided_by == GREEDY_NO_POLICY and not greedy.failed


def test_the_learned_policy_decides_the_shipped_count(stack, executor, policy_path):
    planner, fake = stack(policy='learned', policy_file=str(policy_path))
    assert spin_until(executor, lambda: planner.core.last is not None, 3.0)
    assert planner.core.last.decided_by in ('learned', 'greedy:unvisited')
    assert planner.core.last.state_index >= 0
    policy = load_policy(policy_path)
    assert policy.n_tasks == 3


# -- the executable --------------------------------------------------------------------------

def run_planner(*args, timeout=60):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(ROOT / 'src' / p) for p in ('task_server', 'agent_sim', 'mission_planner')]
        + [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p]))
    return subprocess.run([sys.executable, '-m', 'mission_planner.planner_node', *args],
                          capture_output=True, text=True, timeout=timeout, env=env)


def test_main_help_needs_no_ros(capsys):
    assert main(['planner', '--help']) == 0
    out = capsys.readouterr().out
    assert 'decision_rate' in out and 'allocations' in out and '--executor' in out


def test_startup_errors_are_one_line_without_traceback(tmp_path):
    missing = tmp_path / 'nope.npz'
    for args, needle in [(['-p', f'policy_file:={missing}'], str(missing)),
                         (['-p', 'decision_rate:=0.0'], 'decision_rate'),
                         (['-p', 'encoding:=nope'], 'unknown encoding')]:
        result = run_planner('--ros-args', *args)
        assert result.returncode == 2, result
        lines = [line for line in result.stderr.splitlines() if line.strip()]
        assert len(lines) == 1 and needle in lines[0], result.stderr
        assert 'Traceback' not in result.stderr + result.stdout
