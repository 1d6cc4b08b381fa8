# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Message conversions (mission_common.messages), the input guard and the parameter helpers."""

from dataclasses import dataclass
import math
import struct

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import KeyValue
from geometry_msgs.msg import Pose
from hypothesis import given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rcl_interfaces.msg import ParameterType
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import MultiArrayDimension, String

from mission_common import messages
from mission_common.input_guard import diagnostic_status, InputGuard, RateLimiter
from mission_common.messages import RejectedInput
from mission_common.node_params import (
    check_agent_names,
    declare_config,
    guard_updates,
    param,
    read_config,
    usage_lines,
)
from mission_common.operator_state import OperatorState, state_message

STAMP = Time(sec=12, nanosec=5)


def reason(convert, *args, **kwargs):
    with pytest.raises(RejectedInput) as info:
        convert(*args, **kwargs)
    return info.value.reason


# -- poses -----------------------------------------------------------------------------------

def test_pose_array_round_trip_and_frames():
    xy = np.array([[0.5, 1.0], [3.0, 2.5]])
    msg = messages.pose_array_msg(xy, 'map', STAMP)
    assert msg.header.frame_id == 'map' and msg.header.stamp == STAMP
    # Without headings every pose has NO_HEADING (a half turn about x; yaw 0 in RViz).
    assert all((p.orientation.x, p.orientation.w) == (1.0, 0.0) for p in msg.poses)
    np.testing.assert_array_equal(messages.xy_from_pose_array(msg, 'map', 2), xy)
    np.testing.assert_array_equal(messages.xy_from_pose_array(msg, '/map'), xy)
    assert messages.xy_from_pose_array(messages.pose_array_msg(np.zeros((0, 2)), 'map', STAMP),
                                       'map').shape == (0, 2)
    assert reason(messages.xy_from_pose_array, msg, 'world') == 'wrong_frame_id'
    assert reason(messages.xy_from_pose_array, msg, 'map', 3) == 'wrong_size'
    msg.header.frame_id = ''
    assert reason(messages.xy_from_pose_array, msg, 'map') == 'empty_frame_id'
    msg.header.frame_id = 'map'
    msg.poses.append(Pose())
    msg.poses[-1].position.y = math.nan
    assert reason(messages.xy_from_pose_array, msg, 'map') == 'non_finite_pose'


def test_pose_stamped_and_odometry():
    msg = messages.pose_stamped_msg(1.5, -2.0, 'map', STAMP)
    assert messages.xy_from_pose_stamped(msg, 'map') == (1.5, -2.0)
    assert reason(messages.xy_from_pose_stamped, msg, 'odom') == 'wrong_frame_id'
    for bad in (math.nan, math.inf, -math.inf):
        msg.pose.position.x = bad
        assert reason(messages.xy_from_pose_stamped, msg, 'map') == 'non_finite_pose'

    odom = messages.odometry_msg(1.0, 2.0, math.pi / 2, 1.48, 'map', 'base_link', STAMP,
                                 yaw_rate=0.5, position_variance=0.01)
    assert (odom.header.frame_id, odom.child_frame_id, odom.header.stamp) == (
        'map', 'base_link', STAMP)
    q = odom.pose.pose.orientation
    assert 2 * math.atan2(q.z, q.w) == pytest.approx(math.pi / 2)
    assert (odom.twist.twist.linear.x, odom.twist.twist.angular.z) == (1.48, 0.5)
    assert (odom.pose.covariance[0], odom.pose.covariance[7]) == (0.01, 0.01)
    assert messages.xy_from_odometry(odom, 'map') == (1.0, 2.0)
    odom.header.frame_id = ''
    assert reason(messages.xy_from_odometry, odom, 'map') == 'empty_frame_id'
    odom.header.frame_id = 'map'
    odom.pose.pose.position.y = math.inf
    assert reason(messages.xy_from_odometry, odom, 'map') == 'non_finite_pose'


# -- odometry as raw CDR bytes (what the raw odometry subscriptions take) --------------------

def big_endian_odometry(frame: bytes, child: bytes, pose) -> bytes:
    """Serialise an Odometry by hand in big-endian XCDR1 (rclpy writes little-endian)."""
    def string(text):
        return struct.pack('>I', len(text) + 1) + text + b'\0'

    body = struct.pack('>iI', 7, 8) + string(frame)
    body += b'\0' * (-len(body) % 4) + string(child)
    body += b'\0' * (-len(body) % 8) + struct.pack('>7d', *pose)
    return b'\x00\x00\x00\x00' + body + bytes(8 * (36 + 6 + 36))


@pytest.mark.parametrize('frame', ['map', '', 'm', 'ab', 'abc', 'abcd', '/map', 'odom'])
@pytest.mark.parametrize('child', ['', 'base_link', 'abcdefg'])
@pytest.mark.parametrize('stamp', [Time(), STAMP, Time(sec=-(2 ** 31), nanosec=2 ** 32 - 1)])
def test_serialised_odometry_reads_as_the_message_does(frame, child, stamp):
    msg = messages.odometry_msg(1.25, -3.5, 0.7, 1.48, frame, child, stamp, yaw_rate=0.5,
                                position_variance=0.01)
    data = serialize_message(msg)
    # The fast path reads it (no deserialisation): frame and pose as the message has them.
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    assert messages.odometry_pose_from_cdr(data) == (frame, (p.x, p.y, p.z, q.x, q.y, q.z,
                                                             q.w))
    for expected in ('map', 'odom'):
        try:
            want = messages.xy_from_odometry(msg, expected)
        except RejectedInput as exc:
            assert reason(messages.xy_from_odometry, data, expected) == exc.reason
        else:
            assert messages.xy_from_odometry(data, expected) == want == (1.25, -3.5)


def test_serialised_odometry_with_a_bad_pose_is_rejected_like_the_message():
    for x, y in ((math.nan, 1.0), (1.0, math.inf), (-math.inf, 0.0)):
        data = serialize_message(messages.odometry_msg(x, y, 0.0, 0.0, 'map', 'b', STAMP))
        assert reason(messages.xy_from_odometry, data, 'map') == 'non_finite_pose'


def test_big_endian_odometry_reads_as_deserialised():
    for frame, child in ((b'map', b'base_link'), (b'odom', b''), (b'ab', b'abcdef')):
        data = big_endian_odometry(frame, child, (0.5, 2.5, 0.0, 0.0, 0.0, 0.6, 0.8))
        full = deserialize_message(data, Odometry)
        assert (full.header.frame_id, full.header.stamp) == (frame.decode(), Time(sec=7,
                                                                                  nanosec=8))
        assert messages.odometry_pose_from_cdr(data)[0] == frame.decode()
        expected = frame.decode()
        assert messages.xy_from_odometry(data, expected) == (
            full.pose.pose.position.x, full.pose.pose.position.y) == (0.5, 2.5)


def test_bytes_that_are_no_odometry_are_rejected_and_counted_not_raised():
    good = serialize_message(messages.odometry_msg(1.0, 2.0, 0.0, 0.0, 'map', 'b', STAMP))
    rng = np.random.default_rng(0)
    bad = [b'', b'\x00', b'\x00\x01\x00\x00', good[:40], good[:-8], good[:-300],
           good[:12] + b'\xff\xff\xff\x7f' + good[16:], b'\x7f\x7f\x00\x00' + good[4:],
           bytes(rng.integers(0, 256, 500, dtype=np.uint8))]
    for data in bad:
        # Too short for the fast path (or not XCDR1/2) and not deserialisable either.
        assert messages.odometry_pose_from_cdr(data) is None
        assert reason(messages.xy_from_odometry, data, 'map') == 'malformed_message', data
    guard = InputGuard(FakeLogger())
    assert [guard.check('r1/odom', messages.xy_from_odometry, d, 'map') for d in bad] == [
        None] * len(bad)
    assert guard.rejected == {'r1/odom:malformed_message': len(bad)}
    assert guard.check('r1/odom', messages.xy_from_odometry, good, 'map') == (1.0, 2.0)


# -- arrays ----------------------------------------------------------------------------------

def test_cost_matrix_round_trip_and_rejections():
    costs = np.array([[0.0, 1.5, math.inf], [2.0, 0.0, 0.25]])
    msg = messages.cost_matrix_msg(costs)
    assert [(d.label, d.size, d.stride) for d in msg.layout.dim] == [('agents', 2, 6),
                                                                     ('tasks', 3, 3)]
    np.testing.assert_array_equal(messages.cost_matrix_from_msg(msg, 2, 3), costs)
    assert reason(messages.cost_matrix_from_msg, msg, 3, 3) == 'wrong_size'
    assert reason(messages.cost_matrix_from_msg, msg, 2, 2) == 'wrong_size'

    def variant(**changes):
        m = messages.cost_matrix_msg(costs)
        for key, value in changes.items():
            if key == 'labels':
                for d, label in zip(m.layout.dim, value):
                    d.label = label
            elif key == 'dims':
                m.layout.dim = m.layout.dim[:value]
            else:
                setattr(m, key, value)
        return m

    assert reason(messages.cost_matrix_from_msg, variant(labels=['tasks', 'agents'])) == \
        'wrong_layout'
    assert reason(messages.cost_matrix_from_msg, variant(dims=1)) == 'wrong_layout'
    assert reason(messages.cost_matrix_from_msg, variant(data=[1.0] * 5)) == 'wrong_size'
    assert reason(messages.cost_matrix_from_msg, variant(data=[math.nan] * 6)) == 'nan_cost'
    assert reason(messages.cost_matrix_from_msg, variant(data=[-1.0] * 6)) == 'negative_cost'


def test_status_round_trip_and_rejections():
    msg = messages.status_msg(np.array([0, 1, 2]))
    assert msg.layout.dim[0].label == 'tasks'
    assert messages.status_from_msg(msg, 3).tolist() == [0, 1, 2]
    assert reason(messages.status_from_msg, msg, 4) == 'wrong_size'
    msg.data = bytes([0, 3, 1])  # 3 = cancelled (the operator's tasks/cancel)
    assert messages.status_from_msg(msg).tolist() == [0, 3, 1]
    msg.data = bytes([0, 4, 1])
    assert reason(messages.status_from_msg, msg) == 'status_out_of_range'


def test_operator_state_from_msg_accepts_the_task_servers_json_only():
    state = OperatorState(2)
    state.pins[1] = 2
    state.forbidden.add((0, 1))
    msg = String(data=state_message(state, ['r1', 'r2']))
    parsed = messages.operator_state_from_msg(msg, 2)
    assert (parsed.pins, parsed.forbidden) == ({1: 2}, {(0, 1)})
    assert reason(messages.operator_state_from_msg, msg, 3) == 'wrong_agents'
    assert reason(messages.operator_state_from_msg, String(data='{"agents": [')) == \
        'malformed_state'
    assert reason(messages.operator_state_from_msg, String(data='{"agents": ["a"]}')) == \
        'malformed_state'

def test_allocation_round_trip_and_rejections():
    msg = messages.allocation_msg([2, -1, 0])
    assert (msg.layout.dim[0].label, msg.layout.dim[0].size) == ('agents', 3)
    assert messages.allocation_from_msg(msg, 3, 3).tolist() == [2, -1, 0]
    assert reason(messages.allocation_from_msg, msg, 2, 3) == 'unknown_agent'
    assert reason(messages.allocation_from_msg, msg, 3, 2) == 'unknown_task'
    assert reason(messages.allocation_from_msg, messages.allocation_msg([-2, 0, 1]), 3, 3) == \
        'unknown_task'
    assert reason(messages.allocation_from_msg, messages.allocation_msg([1, -1, 1]), 3, 3) == \
        'dual_allocation'
    # An agent does not know the task count: only the lower bound is checked.
    assert messages.allocation_from_msg(messages.allocation_msg([7, -1, 99]), 3).tolist() == [
        7, -1, 99]
    # A hand-written message without a layout is accepted; a wrong layout is not.
    bare = messages.allocation_msg([0, 1, -1])
    bare.layout.dim = []
    assert messages.allocation_from_msg(bare, 3, 2).tolist() == [0, 1, -1]
    for dims in ([MultiArrayDimension(label='tasks', size=3, stride=3)],
                 [MultiArrayDimension(label='agents', size=2, stride=2)],
                 [MultiArrayDimension(label='agents', size=3, stride=3)] * 2):
        wrong = messages.allocation_msg([0, 1, -1])
        wrong.layout.dim = dims
        assert reason(messages.allocation_from_msg, wrong, 3, 2) == 'wrong_layout'


@settings(max_examples=200, deadline=None)
@given(st.lists(st.integers(-3, 5), min_size=0, max_size=5), st.integers(1, 4),
       st.integers(0, 5))
def test_allocation_accepted_iff_valid(data, n_agents, n_tasks):
    valid = (len(data) == n_agents and all(-1 <= a < n_tasks for a in data)
             and len({a for a in data if a >= 0}) == len([a for a in data if a >= 0]))
    msg = messages.allocation_msg(data)
    try:
        got = messages.allocation_from_msg(msg, n_agents, n_tasks)
    except RejectedInput:
        assert not valid
    else:
        assert valid and got.tolist() == data


# -- input guard -----------------------------------------------------------------------------

class FakeLogger:
    def __init__(self):
        self.lines = []

    def warning(self, text):
        self.lines.append(text)


class FakeClock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


def test_input_guard_counts_per_reason_and_throttles_logs():
    logger, clock = FakeLogger(), FakeClock()
    guard = InputGuard(logger, throttle_sec=5.0, clock=clock)
    good = messages.pose_stamped_msg(1.0, 2.0, 'map', STAMP)
    assert guard.check('goal_pose', messages.xy_from_pose_stamped, good, 'map') == (1.0, 2.0)
    bad = messages.pose_stamped_msg(math.nan, 2.0, 'map', STAMP)
    for _ in range(3):
        assert guard.check('goal_pose', messages.xy_from_pose_stamped, bad, 'map') is None
    assert guard.check('goal_pose', messages.xy_from_pose_stamped, good, 'odom') is None
    assert guard.rejected == {'goal_pose:non_finite_pose': 3, 'goal_pose:wrong_frame_id': 1}
    assert guard.total == 4
    assert len(logger.lines) == 2  # one per reason within the throttle period
    assert 'goal_pose' in logger.lines[0] and 'non_finite_pose' in logger.lines[0]
    clock.now += 5.0
    guard.check('goal_pose', messages.xy_from_pose_stamped, bad, 'map')
    assert len(logger.lines) == 3 and '4 so far' in logger.lines[-1]
    values = {kv.key: kv.value for kv in guard.key_values()}
    assert values == {'inputs_rejected': '5', 'rejected/goal_pose:non_finite_pose': '4',
                      'rejected/goal_pose:wrong_frame_id': '1'}
    # Anything but a RejectedInput is a bug, not bad input: it propagates.
    with pytest.raises(ZeroDivisionError):
        guard.check('x', lambda: 1 / 0)


def test_rate_limiter_allows_bursts_then_the_rate():
    clock = FakeClock()
    limiter = RateLimiter(rate_hz=10.0, burst=3, clock=clock)
    assert [limiter.allow('a') for _ in range(5)] == [True, True, True, False, False]
    assert limiter.allow('b')  # per key
    clock.now += 0.15  # 1.5 tokens
    assert limiter.allow('a') and not limiter.allow('a')
    clock.now += 10.0
    assert sum(limiter.allow('a') for _ in range(10)) == 3  # refill is capped at the burst


def test_diagnostic_status_from_mapping_or_key_values():
    status = diagnostic_status('node', 'hw', {'tasks': 3, 'done': 1}, message='fine')
    assert (status.name, status.hardware_id, status.message) == ('node', 'hw', 'fine')
    assert [(kv.key, kv.value) for kv in status.values] == [('tasks', '3'), ('done', '1')]
    status = diagnostic_status('node', 'hw', [KeyValue(key='a', value='b')])
    assert status.values[0].key == 'a'


# -- node parameters -------------------------------------------------------------------------

@dataclass(frozen=True)
class DemoConfig:
    names: tuple[str, ...] = param(('a', 'b'), 'some names')
    empty: tuple[float, ...] = param((), 'an empty float list')
    rate: float = param(2.0, 'a rate in Hz')
    count: int = param(3, 'a count')
    label: str = param('x', 'a label', read_only=True)
    flag: bool = param(False, 'a flag')

    def validate(self):
        if self.rate <= 0:
            raise ValueError(f'rate must be > 0, got {self.rate}')
        check_agent_names(self.names)


def test_declare_read_and_guard_parameters(make_node):
    node = make_node('params_demo', parameter_overrides=[Parameter('rate', value=5),
                                                         Parameter('names', value=['c'])])
    with pytest.raises(Exception):
        # An int override of a double parameter is refused by rclpy, so declare first with
        # the right type: the override above is an int on purpose.
        declare_config(node, DemoConfig)
    node = make_node('params_demo2', parameter_overrides=[Parameter('rate', value=5.0),
                                                          Parameter('names', value=['c'])])
    declare_config(node, DemoConfig)
    described = node.describe_parameters(['empty', 'label', 'rate'])
    assert described[0].type == ParameterType.PARAMETER_DOUBLE_ARRAY
    assert described[1].read_only and described[2].description == 'a rate in Hz'
    config = read_config(node, DemoConfig)
    assert config == DemoConfig(names=('c',), rate=5.0)
    assert read_config(node, DemoConfig, {'count': 7}).count == 7

    seen = []
    guard_updates(node, DemoConfig, seen.append)
    result = node.set_parameters([Parameter('rate', value=-1.0)])[0]
    assert not result.successful and 'rate must be > 0' in result.reason
    result = node.set_parameters([Parameter('names', value=['a', 'a'])])[0]
    assert not result.successful and 'unique' in result.reason
    assert not node.set_parameters([Parameter('label', value='y')])[0].successful
    assert seen == []
    assert node.set_parameters([Parameter('rate', value=8.0)])[0].successful
    assert seen == [DemoConfig(names=('c',), rate=8.0)]
    # An empty-list default is a typed array: it can be set to a float list, not to strings.
    assert not node.set_parameters([Parameter('empty', value=['x'])])[0].successful
    assert node.set_parameters([Parameter('empty', value=[1.5])])[0].successful
    assert read_config(node, DemoConfig).empty == (1.5,)


def test_empty_list_default_takes_an_override(make_node):
    node = make_node('params_demo3', parameter_overrides=[Parameter('empty', value=[0.5, 2.0])])
    declare_config(node, DemoConfig)
    assert read_config(node, DemoConfig).empty == (0.5, 2.0)


def test_usage_lines_describe_every_parameter():
    lines = usage_lines(DemoConfig)
    assert len(lines) == 6
    assert lines[0] == "  names (str[], default ['a', 'b']): some names"
    assert lines[2] == '  rate (float, default 2.0): a rate in Hz'
    assert 'read-only' in lines[4]


def test_check_agent_names():
    check_agent_names(['robot1', '/robot2', 'fleet/robot3'])
    for bad in ([], [''], ['/'], ['a', 'a'], ['robot 1'], ['1robot']):
        with pytest.raises(ValueError):
            check_agent_names(bad)


def test_task_headings_round_trip_and_none_is_a_unit_quaternion():
    heading_of = messages.heading_of
    msg = messages.pose_array_msg(np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]), 'map', Time(),
                         yaw=[0.5, math.nan, -3.0])
    got = messages.headings_from_pose_array(msg)
    assert got[0] == pytest.approx(0.5) and math.isnan(got[1]) and got[2] == pytest.approx(-3.0)
    q = msg.poses[1].orientation
    assert (q.x, q.y, q.z, q.w) == messages.NO_HEADING   # RViz accepts it: a unit quaternion
    assert math.isnan(heading_of((0.0, 0.0, 0.0, 0.0)))
    assert heading_of((0.0, 0.0, 0.0, 1.0)) == 0.0
    stamped = messages.pose_stamped_msg(1.0, 2.0, 'map', Time(), yaw=2.0).pose.orientation
    assert heading_of((stamped.x, stamped.y, stamped.z, stamped.w)) == pytest.approx(2.0)
