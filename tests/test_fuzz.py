"""Property-based fuzzing of every subscribed topic of every node (bad input).

Each test sets up one node, puts it in a known good state, then lets hypothesis publish batches of
random malformed messages to each of its subscribed topics. Every message is sent on its own and
the test waits until the node has counted it, so each one must be rejected with exactly the reason
its strategy was built for (one counter per ``topic:reason``). After every batch the node must
still hold its last good state, in memory and on the wire. A flood phase (the rate limit lowered
for the duration) follows, then ``/diagnostics`` must report exactly the tally, and finally a
normal mission must still complete with the fuzzed node in it, with nothing of the good traffic
rejected.
"""

from collections import Counter
import math
import time

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Pose, PoseArray, PoseStamped
from hypothesis import given, HealthCheck, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rclpy.parameter import Parameter
from std_msgs.msg import (
    Float32MultiArray,
    Int32MultiArray,
    MultiArrayDimension,
    UInt8MultiArray,
)

from agent_sim.agent_node import Agent
from mission_common import messages, qos
from mission_common.mission import mission_from_dict, save_mission
from mission_planner.learning.policy_file import DEFAULT_ENCODING, shipped_policy_path
from mission_planner.node.planner_node import Planner
from ros_helpers import overrides, spin_until, wait_for_message
from task_server.store import MissionStore
from task_server.task_server_node import TaskServer

FRAME = 'map'
INT32 = (-2 ** 31, 2 ** 31 - 1)
UINT32_MAX = 2 ** 32 - 1
#: Rate limits while fuzzing: high enough that a message sent on its own is never a flood.
NO_FLOOD = 1e6
#: Rate limit (Hz, also the burst) for the flood phase.
FLOOD_RATE = 20.0
FLOOD_MESSAGES = 80
#: The planner's policy: the shipped 2 x 3 one (greedy until one is shipped).
PLANNER_POLICY = 'learned' if shipped_policy_path(2, 3, DEFAULT_ENCODING) else 'greedy'
ZERO = Time()

FUZZ = settings(max_examples=40, deadline=None, database=None, print_blob=True,
                suppress_health_check=[HealthCheck.too_slow])




# -- strategies ------------------------------------------------------------------------------

NON_FINITE = st.sampled_from([math.nan, math.inf, -math.inf])
FINITE = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)
ANY_FLOAT = st.one_of(FINITE, NON_FINITE, st.floats())
TEXT = st.text(st.characters(codec='utf-8', exclude_characters='\x00'), max_size=12)
GOOD_FRAME = st.sampled_from([FRAME, '/' + FRAME])
WRONG_FRAME = TEXT.filter(lambda f: f != '' and f.lstrip('/') != FRAME)
#: position x, y, z and orientation x, y, z, w
POSE7 = st.tuples(*[ANY_FLOAT] * 7)
NON_FINITE_POSE7 = POSE7.filter(lambda v: not all(math.isfinite(x) for x in v))


@st.composite
def bad_pose(draw):
    """``(reason, frame_id, pose7)`` of a pose the nodes must reject."""
    reason = draw(st.sampled_from(['non_finite_pose', 'empty_frame_id', 'wrong_frame_id']))
    if reason == 'non_finite_pose':
        return reason, draw(GOOD_FRAME), draw(NON_FINITE_POSE7)
    frame = '' if reason == 'empty_frame_id' else draw(WRONG_FRAME)
    return reason, frame, draw(POSE7)


def _fill_pose(pose, values):
    p, q = pose.position, pose.orientation
    p.x, p.y, p.z, q.x, q.y, q.z, q.w = values


def pose_stamped(frame, values):
    msg = PoseStamped()
    msg.header.frame_id = frame
    _fill_pose(msg.pose, values)
    return msg


@st.composite
def bad_odometry(draw):
    """``(reason, Odometry)``; the fields nobody validates are random too."""
    reason, frame, values = draw(bad_pose())
    msg = Odometry()
    msg.header.frame_id = frame
    msg.child_frame_id = draw(TEXT)
    _fill_pose(msg.pose.pose, values)
    t = msg.twist.twist
    t.linear.x, t.linear.y, t.angular.z = draw(st.tuples(ANY_FLOAT, ANY_FLOAT, ANY_FLOAT))
    msg.pose.covariance[0] = draw(ANY_FLOAT)
    return reason, msg


@st.composite
def bad_pose_stamped(draw):
    reason, frame, values = draw(bad_pose())
    return reason, pose_stamped(frame, values)


def _dim(label, size, stride=None):
    return MultiArrayDimension(label=label, size=size, stride=size if stride is None else stride)


@st.composite
def _valid_entries(draw, k, n_tasks):
    hi = INT32[1] if n_tasks is None else n_tasks - 1
    entries = draw(st.lists(st.integers(-1, hi), min_size=k, max_size=k))
    seen = set()
    for i, a in enumerate(entries):  # no task twice
        if a in seen:
            entries[i] = -1
        if a >= 0:
            seen.add(a)
    return entries


@st.composite
def bad_allocation(draw, n_agents, n_tasks):
    """``(reason, Int32MultiArray)`` the node must reject; ``n_tasks=None`` for an agent."""
    reasons = ['wrong_layout', 'unknown_agent', 'unknown_task']
    if n_agents >= 2 and (n_tasks is None or n_tasks >= 1):
        reasons.append('dual_allocation')
    reason = draw(st.sampled_from(reasons))
    msg = Int32MultiArray()
    if reason == 'unknown_agent':
        k = draw(st.integers(0, n_agents + 3).filter(lambda k: k != n_agents))
        data = draw(_valid_entries(k, n_tasks))
    else:
        data = draw(_valid_entries(n_agents, n_tasks))
    if reason == 'unknown_task':
        beyond = st.integers(INT32[0], -2)
        if n_tasks is not None:
            beyond = st.one_of(beyond, st.integers(n_tasks, INT32[1]))
        data[draw(st.integers(0, n_agents - 1))] = draw(beyond)
    elif reason == 'dual_allocation':
        i, k = draw(st.lists(st.integers(0, n_agents - 1), min_size=2, max_size=2, unique=True))
        data[i] = data[k] = draw(st.integers(0, INT32[1] if n_tasks is None else n_tasks - 1))
    msg.data = data
    if reason != 'wrong_layout':
        msg.layout.dim = draw(st.sampled_from([[], [_dim('agents', len(data))]]))
        return reason, msg
    how = draw(st.sampled_from(['label', 'size', 'dims', 'offset']))
    if how == 'label':
        msg.layout.dim = [_dim(draw(TEXT.filter(lambda s: s != 'agents')), len(data))]
    elif how == 'size':
        msg.layout.dim = [_dim('agents', draw(st.integers(0, UINT32_MAX).filter(
            lambda s: s != len(data))))]
    elif how == 'dims':
        extra = draw(st.lists(st.builds(_dim, TEXT, st.integers(0, UINT32_MAX)), min_size=1,
                              max_size=3))
        msg.layout.dim = [_dim('agents', len(data))] + extra
    else:
        msg.layout.dim = draw(st.sampled_from([[], [_dim('agents', len(data))]]))
        msg.layout.data_offset = draw(st.integers(1, UINT32_MAX))
    return reason, msg


# -- the fuzzing loop ------------------------------------------------------------------------

class Fuzzer:
    """Publishes malformed messages one by one and checks each is counted with its reason.

    :param node: the node under test (has a ``rejected`` dict ``topic:reason -> count``).
    :param pubs: publisher per topic key (the key the node uses in its counters).
    """

    def __init__(self, executor, node, pubs):
        self.executor = executor
        self.node = node
        self.pubs = pubs
        self.tally = Counter()

    def wait_matched(self):
        assert spin_until(self.executor, lambda: all(
            p.get_subscription_count() > 0 for p in self.pubs.values()), 10.0)

    def send(self, key, msg, reasons):
        """Publish ``msg`` on ``key``; exactly one of ``reasons`` must be counted for it."""
        total = sum(self.tally.values()) + 1
        self.pubs[key].publish(msg)
        assert spin_until(self.executor, lambda: sum(self.node.rejected.values()) >= total,
                          3.0), f'{key}: not rejected: {msg}'
        got = Counter(self.node.rejected) - self.tally
        assert len(got) == 1 and sum(got.values()) == 1, (key, got)
        (counted,) = got
        assert counted in [f'{key}:{r}' for r in reasons], (counted, reasons, msg)
        self.tally[counted] += 1
        assert self.node.rejected == self.tally
        return counted.rsplit(':', 1)[1]

    def run(self, cases, assert_good_state):
        """Send hypothesis batches of ``(key, (reason, msg))``; return the fuzzed topic keys.

        ``assert_good_state()`` checks the node's last good state after every batch.
        """
        @FUZZ
        @given(st.lists(cases, min_size=1, max_size=10))
        def fuzz(batch):
            for key, (reason, msg) in batch:
                self.send(key, msg, [reason])
            assert_good_state()

        fuzz()
        return {k.rsplit(':', 1)[0] for k in self.tally}

    def flood(self, key, make, set_rate):
        """Lower the node's rate limit, send a burst, check that the excess was flood."""
        set_rate(FLOOD_RATE)
        try:
            seen = Counter()
            start = time.monotonic()
            for _ in range(FLOOD_MESSAGES):
                reason, msg = make()
                seen[self.send(key, msg, [reason, 'flood'])] += 1
            elapsed = time.monotonic() - start
        finally:
            set_rate(NO_FLOOD)
        # The burst passes (the bucket starts full), the rest is flood, minus the refill.
        refill = FLOOD_RATE * elapsed + 1
        assert FLOOD_MESSAGES - FLOOD_RATE - refill <= seen['flood'], (seen, elapsed)
        assert seen['flood'] <= FLOOD_MESSAGES - FLOOD_RATE, seen
        assert seen['flood'] >= FLOOD_MESSAGES / 4, (seen, elapsed)  # a flood, really


def assert_throttled_logs(capfd, tally, since, throttle_sec=5.0):
    """Each ``topic:reason`` was logged, at most once per ``throttle_sec`` (the node's stderr)."""
    err = capfd.readouterr().err
    periods = (time.monotonic() - since) / throttle_sec
    for key, count in tally.items():
        topic, reason = key.rsplit(':', 1)
        lines = err.count(f'rejected {topic}: {reason}')
        assert 1 <= lines <= min(count, math.floor(periods) + 1), (key, count, lines)


def diagnostics_values(executor, probe, name_prefix, want, timeout_sec=5.0):
    """Return the node's ``/diagnostics`` values once its ``rejected/*`` counts are ``want``."""
    def values(msg):
        return {kv.key: kv.value for s in msg.status if s.name.startswith(name_prefix)
                for kv in s.values}

    def matches(msg):
        v = values(msg)
        got = {k[len('rejected/'):]: int(x) for k, x in v.items() if k.startswith('rejected/')}
        return bool(v) and got == dict(want)

    msg = wait_for_message(executor, probe, DiagnosticArray, '/diagnostics', qos.RELIABLE,
                           matches, timeout_sec)
    assert msg is not None, f'no /diagnostics of {name_prefix} counting {dict(want)}'
    return values(msg)


# -- task server -----------------------------------------------------------------------------

AGENTS = ['robot1', 'robot2']
TASKS = [{'x': 1.0, 'y': 1.0}, {'x': 3.0, 'y': 3.0}, {'x': 2.0, 'y': 0.5}]


@pytest.fixture
def mission_file(tmp_path):
    path = tmp_path / 'mission.yaml'
    save_mission(mission_from_dict({'world_size': 4.0, 'agents': [
        {'name': 'robot1', 'x': 0.0, 'y': 0.0}, {'name': 'robot2', 'x': 4.0, 'y': 4.0}],
        'tasks': TASKS}), path)
    return str(path)


class Latest:
    """The last message received on a topic."""

    def __init__(self, node, msg_type, topic, q=qos.LATCHED):
        self.msg = None
        self.count = 0
        self.sub = node.create_subscription(msg_type, topic, self._on, q)

    def _on(self, msg):
        self.msg = msg
        self.count += 1


def test_task_server_rejects_fuzzed_input_and_keeps_its_state(spawn, executor, make_node,
                                                              mission_file, tmp_path,
                                                              capfd):
    db = str(tmp_path / 'mission.db')
    server = spawn(TaskServer, parameter_overrides=overrides(
        mission_file=mission_file, database=db, max_message_rate=NO_FLOOD,
        max_add_rate=NO_FLOOD))
    probe = make_node('fuzzer')
    pubs = {f'{a}/odom': probe.create_publisher(Odometry, f'/{a}/odom', qos.SENSOR)
            for a in AGENTS}
    pubs['allocations'] = probe.create_publisher(Int32MultiArray, '/allocations', qos.LATCHED)
    pubs['tasks/add'] = probe.create_publisher(PoseStamped, '/tasks/add', qos.RELIABLE)
    fuzzer = Fuzzer(executor, server, pubs)
    fuzzer.wait_matched()
    status = Latest(probe, UInt8MultiArray, '/tasks/status')
    poses = Latest(probe, PoseArray, '/tasks/poses')

    # A good state: robot1 at (0.5, 0), robot2 at (4, 4), robot2 on its way to task 1.
    good_xy = {'robot1': (0.5, 0.0), 'robot2': (4.0, 4.0)}
    for a, (x, y) in good_xy.items():
        pubs[f'{a}/odom'].publish(messages.odometry_msg(x, y, 0.0, 0.0, FRAME, 'base_link',
                                                        probe.get_clock().now().to_msg()))
    pubs['allocations'].publish(messages.allocation_msg([-1, 1]))
    task_xy = np.array([[t['x'], t['y']] for t in TASKS])
    want_costs = np.hypot(*(np.array(list(good_xy.values()))[:, None, :] - task_xy).T).T - 0.05
    assert spin_until(executor, lambda: np.allclose(server.costs(), want_costs)
                      and list(server.task_status) == [0, 1, 0]
                      and status.msg is not None and list(bytes(status.msg.data)) == [0, 1, 0]
                      and poses.msg is not None)
    assert server.rejected == {}

    def assert_good_state():
        np.testing.assert_allclose(server.costs(), want_costs)
        assert list(server.task_status) == [0, 1, 0]
        assert list(bytes(status.msg.data)) == [0, 1, 0]
        assert len(poses.msg.poses) == 3

    cases = st.one_of(
        st.tuples(st.sampled_from([f'{a}/odom' for a in AGENTS]), bad_odometry()),
        st.tuples(st.just('allocations'), bad_allocation(len(AGENTS), len(TASKS))),
        st.tuples(st.just('tasks/add'), bad_pose_stamped()))

    capfd.readouterr()
    since = time.monotonic()
    keys = fuzzer.run(cases, assert_good_state)
    assert keys == set(pubs), keys  # every topic was fuzzed

    def set_rate(name):
        return lambda rate: server.set_parameters([Parameter(name, value=rate)])

    nan_odom = messages.odometry_msg(math.nan, 0.0, 0.0, 0.0, FRAME, 'base_link', ZERO)
    fuzzer.flood('robot1/odom', lambda: ('non_finite_pose', nan_odom),
                 set_rate('max_message_rate'))
    fuzzer.flood('allocations', lambda: ('unknown_agent', messages.allocation_msg([0])),
                 set_rate('max_message_rate'))
    fuzzer.flood('tasks/add', lambda: ('empty_frame_id', pose_stamped('', (1.0,) * 7)),
                 set_rate('max_add_rate'))
    assert_good_state()
    # Odometry of an agent not in `agents` cannot arrive: nothing listens to it.
    stray = probe.create_publisher(Odometry, '/robot9/odom', qos.SENSOR)
    assert stray.get_subscription_count() == 0

    assert_throttled_logs(capfd, fuzzer.tally, since)
    values = diagnostics_values(executor, probe, 'task_server', fuzzer.tally)
    assert int(values['inputs_rejected']) == sum(fuzzer.tally.values())
    assert (values['tasks'], values['in_progress'], values['allocation']) == ('3', '1', '-1 1')
    for pub in pubs.values():
        probe.destroy_publisher(pub)
    run_normal_mission(spawn, executor, probe, mission_file, tmp_path, server=server,
                       db=db)


# -- agent -----------------------------------------------------------------------------------

def test_agent_rejects_fuzzed_input_and_keeps_its_goal(spawn, executor, make_node,
                                                       mission_file, tmp_path,
                                                       capfd):
    agent = spawn(Agent, namespace='robot1', cli_args=[
        '--ros-args', '-r', 'allocations:=/allocations'], parameter_overrides=overrides(
        start_x=1.0, start_y=1.0, max_message_rate=NO_FLOOD))
    probe = make_node('fuzzer')
    pubs = {'goal_pose': probe.create_publisher(PoseStamped, '/robot1/goal_pose', qos.RELIABLE),
            'allocations': probe.create_publisher(Int32MultiArray, '/allocations',
                                                  qos.LATCHED)}
    fuzzer = Fuzzer(executor, agent, pubs)
    fuzzer.wait_matched()
    odom = Latest(probe, Odometry, '/robot1/odom', qos.SENSOR)
    # A good state: allocated task 0, holding at its goal.
    pubs['allocations'].publish(messages.allocation_msg([0, -1]))
    pubs['goal_pose'].publish(messages.pose_stamped_msg(1.0, 1.0, FRAME, ZERO))
    assert spin_until(executor, lambda: agent.goal is not None and agent._allocation == 0
                      and odom.msg is not None)

    def assert_good_state():
        assert agent.mode == 'goal' and agent._allocation == 0
        np.testing.assert_array_equal(agent.goal, (1.0, 1.0))
        np.testing.assert_array_equal(agent.position, (1.0, 1.0))
        p = odom.msg.pose.pose.position
        assert (p.x, p.y) == (1.0, 1.0)

    cases = st.one_of(st.tuples(st.just('goal_pose'), bad_pose_stamped()),
                      st.tuples(st.just('allocations'), bad_allocation(len(AGENTS), None)))

    capfd.readouterr()
    since = time.monotonic()
    assert fuzzer.run(cases, assert_good_state) == set(pubs)

    def set_rate(rate):
        agent.set_parameters([Parameter('max_message_rate', value=rate)])

    fuzzer.flood('goal_pose', lambda: ('wrong_frame_id', pose_stamped('odom', (1.0,) * 7)),
                 set_rate)
    fuzzer.flood('allocations', lambda: ('unknown_task', messages.allocation_msg([-5, 0])),
                 set_rate)
    assert_good_state()
    assert_throttled_logs(capfd, fuzzer.tally, since)
    values = diagnostics_values(executor, probe, 'agent robot1', fuzzer.tally)
    assert int(values['inputs_rejected']) == sum(fuzzer.tally.values())
    assert (values['mode'], values['allocation'], values['goal']) == ('goal', '0',
                                                                      '1.000 1.000')
    for pub in pubs.values():
        probe.destroy_publisher(pub)
    run_normal_mission(spawn, executor, probe, mission_file, tmp_path, agent=agent)



# -- planner ---------------------------------------------------------------------------------

GOOD_COSTS = np.array([[1.3, 4.2, 1.5], [4.0, 1.4, 3.0]])


def pose_array(frame, pose7s):
    msg = PoseArray()
    msg.header.frame_id = frame
    for values in pose7s:
        pose = Pose()
        _fill_pose(pose, values)
        msg.poses.append(pose)
    return msg


FINITE7 = st.tuples(*[FINITE] * 7)


@st.composite
def bad_pose_array(draw, m):
    """``(reason, PoseArray)`` of ``m`` poses (the planner's task count)."""
    reason, frame, values = draw(bad_pose())
    poses = draw(st.lists(FINITE7, min_size=m, max_size=m))
    if reason == 'non_finite_pose' or draw(st.booleans()):
        poses[draw(st.integers(0, m - 1))] = values
    return reason, pose_array(frame, poses)


FLOAT32 = st.floats(width=32)
FINITE32 = st.floats(width=32, allow_nan=False, allow_infinity=False)


@st.composite
def bad_costs(draw, n, m):
    """``(reason, Float32MultiArray)`` for ``n`` agents (any task count is a size, not bad)."""
    reason = draw(st.sampled_from(['wrong_layout', 'wrong_size', 'nan_cost', 'negative_cost']))
    msg = Float32MultiArray()
    good = [_dim('agents', n, n * m), _dim('tasks', m)]
    if reason == 'wrong_layout':
        how = draw(st.sampled_from(['count', 'labels']))
        if how == 'count':
            dims = draw(st.lists(st.builds(_dim, TEXT, st.integers(0, 8)), max_size=4).filter(
                lambda d: len(d) != 2))
        else:
            labels = draw(st.tuples(TEXT, TEXT).filter(lambda t: t != ('agents', 'tasks')))
            dims = [_dim(labels[0], n, n * m), _dim(labels[1], m)]
        msg.layout.dim = dims
        msg.data = draw(st.lists(FLOAT32, max_size=12))
        return reason, msg
    if reason == 'wrong_size':
        how = draw(st.sampled_from(['rows', 'data', 'offset']))
        rows = draw(st.integers(0, UINT32_MAX).filter(lambda r: r != n)) if how == 'rows' else n
        cols = draw(st.integers(0, 6))
        k = rows * cols
        length = draw(st.integers(0, 16).filter(lambda x: x != k)) if how == 'data' else k
        if length > 64:
            length = 0 if k else 1
        msg.layout.dim = [_dim('agents', rows, k), _dim('tasks', cols)]
        msg.data = draw(st.lists(FINITE32.map(abs), min_size=length, max_size=length))
        if how == 'offset':
            msg.layout.data_offset = draw(st.integers(1, UINT32_MAX))
        return reason, msg
    data = draw(st.lists(FINITE32.map(abs), min_size=n * m, max_size=n * m))
    bad = (st.just(math.nan) if reason == 'nan_cost'
           else st.one_of(st.just(-math.inf), st.floats(max_value=-2.0 ** -20, width=32)))
    for k in draw(st.lists(st.integers(0, n * m - 1), min_size=1, max_size=3)):
        data[k] = draw(bad)
    if reason == 'negative_cost' and draw(st.booleans()):
        data[draw(st.integers(0, n * m - 1))] = math.inf  # forbidden pairs are fine
        if not any(x < 0 for x in data):
            data[0] = -1.0
    msg.layout.dim = good
    msg.data = data
    return reason, msg


@st.composite
def bad_status(draw, m):
    reason = draw(st.sampled_from(['status_out_of_range', 'wrong_layout']))
    values = draw(st.lists(st.integers(0, 2), min_size=m, max_size=m))
    msg = UInt8MultiArray()
    if reason == 'status_out_of_range':
        for k in draw(st.lists(st.integers(0, m - 1), min_size=1, max_size=m)):
            values[k] = draw(st.integers(4, 255))  # 3 is cancelled
        msg.layout.dim = draw(st.sampled_from([[], [_dim('tasks', m)]]))
    else:
        how = draw(st.sampled_from(['label', 'size', 'dims', 'offset']))
        if how == 'label':
            msg.layout.dim = [_dim(draw(TEXT.filter(lambda s: s != 'tasks')), m)]
        elif how == 'size':
            msg.layout.dim = [_dim('tasks', draw(st.integers(0, UINT32_MAX).filter(
                lambda s: s != m)))]
        elif how == 'dims':
            msg.layout.dim = [_dim('tasks', m), _dim(draw(TEXT), draw(st.integers(0, 9)))]
        else:
            msg.layout.data_offset = draw(st.integers(1, UINT32_MAX))
    msg.data = bytes(values)
    return reason, msg


def test_planner_rejects_fuzzed_input_and_keeps_its_state(spawn, executor, make_node,
                                                          mission_file, tmp_path,
                                                          capfd):
    # No watchdog and no odometry timeout while fuzzing: the good state must not move.
    planner = spawn(Planner, parameter_overrides=overrides(
        policy=PLANNER_POLICY, odom_timeout=3600.0, livelock_steps=0,
        max_input_rate=NO_FLOOD))
    probe = make_node('fuzzer')
    pubs = {f'{a}/odom': probe.create_publisher(Odometry, f'/{a}/odom', qos.SENSOR)
            for a in AGENTS}
    pubs['tasks/poses'] = probe.create_publisher(PoseArray, '/tasks/poses', qos.LATCHED)
    pubs['tasks/costs'] = probe.create_publisher(Float32MultiArray, '/tasks/costs',
                                                 qos.LATCHED)
    pubs['tasks/status'] = probe.create_publisher(UInt8MultiArray, '/tasks/status',
                                                  qos.LATCHED)
    fuzzer = Fuzzer(executor, planner, pubs)
    fuzzer.wait_matched()
    allocations = Latest(probe, Int32MultiArray, '/allocations')

    task_xy = np.array([[t['x'], t['y']] for t in TASKS])
    good_xy = np.array([[0.0, 0.0], [4.0, 4.0]])
    pubs['tasks/poses'].publish(messages.pose_array_msg(task_xy, FRAME, ZERO))
    pubs['tasks/costs'].publish(messages.cost_matrix_msg(GOOD_COSTS))
    pubs['tasks/status'].publish(messages.status_msg(np.zeros(3, dtype=np.uint8)))
    core = planner.core

    for a, (x, y) in zip(AGENTS, good_xy):
        pubs[f'{a}/odom'].publish(messages.odometry_msg(x, y, 0.0, 0.0, FRAME, 'base_link',
                                                        ZERO))
    assert spin_until(executor, lambda: (core.odom_count > 0).all(), 10.0)
    # Greedy sends each agent to its closest task; whatever the policy decides for these fixed
    # inputs (both agents busy) must then stay.
    assert spin_until(executor, lambda: core.snapshot is not None and core.last is not None
                      and (core.alloc >= 0).all() and allocations.msg is not None
                      and list(allocations.msg.data) == core.alloc.tolist())
    want_alloc = core.alloc.tolist()
    if PLANNER_POLICY == 'greedy':
        assert want_alloc == [0, 1]
    assert planner.rejected == {}
    odom_count = core.odom_count.copy()

    def assert_good_state():
        snap = core.snapshot
        np.testing.assert_array_equal(snap.xy, task_xy)
        np.testing.assert_allclose(snap.costs, GOOD_COSTS, rtol=1e-6)
        assert snap.status.tolist() == [0, 0, 0]
        np.testing.assert_array_equal(core.odom_xy, good_xy)
        np.testing.assert_array_equal(core.odom_count, odom_count)
        assert core.alloc.tolist() == want_alloc
        assert list(allocations.msg.data) == want_alloc

    cases = st.one_of(
        st.tuples(st.sampled_from([f'{a}/odom' for a in AGENTS]), bad_odometry()),
        st.tuples(st.just('tasks/poses'), bad_pose_array(len(TASKS))),
        st.tuples(st.just('tasks/costs'), bad_costs(len(AGENTS), len(TASKS))),
        st.tuples(st.just('tasks/status'), bad_status(len(TASKS))))

    capfd.readouterr()
    since = time.monotonic()
    assert fuzzer.run(cases, assert_good_state) == set(pubs)

    def set_rate(rate):
        planner.set_parameters([Parameter('max_input_rate', value=rate)])

    bad = messages.status_msg(np.array([0, 7, 0]))
    fuzzer.flood('tasks/status', lambda: ('status_out_of_range', bad), set_rate)
    nan_odom = messages.odometry_msg(0.0, math.inf, 0.0, 0.0, FRAME, 'base_link', ZERO)
    fuzzer.flood('robot2/odom', lambda: ('non_finite_pose', nan_odom), set_rate)
    assert_good_state()
    stray = probe.create_publisher(Odometry, '/robot9/odom', qos.SENSOR)
    assert stray.get_subscription_count() == 0

    assert_throttled_logs(capfd, fuzzer.tally, since)
    values = diagnostics_values(executor, probe, 'planner', fuzzer.tally)
    assert int(values['inputs_rejected']) == sum(fuzzer.tally.values())
    assert values['allocation'] == ' '.join(map(str, want_alloc))
    for pub in pubs.values():
        probe.destroy_publisher(pub)
    # Back to the normal parameters for a normal mission.
    assert all(r.successful for r in planner.set_parameters(overrides(
        odom_timeout=1.0, livelock_steps=20)))
    run_normal_mission(spawn, executor, probe, mission_file, tmp_path, planner=planner)


# -- a normal mission afterwards -------------------------------------------------------------

def run_normal_mission(spawn, executor, probe, mission_file, tmp_path, *, server=None,
                       agent=None, planner=None, db=None):
    """Run a mission to completion with the fuzzed node and fresh others; check the result.

    None of the good traffic may be rejected by the fuzzed node, no allocation may ever be
    dual, every task is done once, by an agent of the mission.
    """
    fuzzed = next(n for n in (server, agent, planner) if n is not None)
    rejected = dict(fuzzed.rejected)
    if server is None:
        db = str(tmp_path / 'normal.db')
        server = spawn(TaskServer, parameter_overrides=overrides(mission_file=mission_file,
                                                                 database=db))
    starts = {'robot1': (0.0, 0.0), 'robot2': (4.0, 4.0)}
    for i, name in enumerate(AGENTS):
        if agent is not None and agent.agent_name == name:
            continue
        spawn(Agent, namespace=name, cli_args=['--ros-args', '-r', 'allocations:=/allocations'],
              parameter_overrides=overrides(start_x=starts[name][0], start_y=starts[name][1],
                                            seed=i))
    if planner is None:
        planner = spawn(Planner, parameter_overrides=overrides(policy=PLANNER_POLICY))
    allocs = []
    sub = probe.create_subscription(Int32MultiArray, '/allocations',
                                    lambda m: allocs.append(list(m.data)), qos.LATCHED)
    try:
        assert spin_until(executor, lambda: (server.task_status == 2).all(), 30.0), (
            f'mission not complete: status {server.task_status}, allocations '
            f'{allocs[-1:] }')
    finally:
        probe.destroy_subscription(sub)
    assert fuzzed.rejected == rejected, 'good traffic was rejected'
    assert allocs, 'no allocations seen'
    for alloc in allocs:
        taken = [j for j in alloc if j >= 0]
        assert len(alloc) == len(AGENTS) and len(set(taken)) == len(taken), alloc
    with MissionStore(db) as store:
        records = store.tasks()
    assert len(records) == len(TASKS)
    assert all(r.done and r.completed_by in AGENTS and r.completed_at is not None
               for r in records), records
