# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The simulated agent node against its topic contract (docs/design.md), in process."""

import math
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rclpy.parameter import Parameter
from std_msgs.msg import Int32MultiArray, MultiArrayDimension
import yaml

from agent_sim import agent_node
from agent_sim.agent_node import Agent, AgentConfig, main, MAX_TICKS_MOVED
from mission_common import messages, qos
from mission_common.node_params import read_config
from mission_common.testing import (
    overrides,
    send_until_counted,
    shadowed_node_attributes,
    spin_for,
    spin_until,
    wait_for_message,
)

# The package's own config folder (colcon runs the tests from the package's source folder).
CONFIG = Path(__file__).resolve().parents[1] / 'config'


class Recorder:
    """Every odometry message on ``topic``, as (x, y, speed, yaw, msg)."""

    def __init__(self, node, topic):
        self.msgs = []
        self.sub = node.create_subscription(Odometry, topic, self.msgs.append, qos.SENSOR)

    def xy(self, since=0):
        return np.array([[m.pose.pose.position.x, m.pose.pose.position.y]
                         for m in self.msgs[since:]]).reshape(-1, 2)

    def last_xy(self):
        return self.xy()[-1] if self.msgs else None


def publish_when_matched(executor, pub, msg, timeout_sec=5.0):
    assert spin_until(executor, lambda: pub.get_subscription_count() > 0, timeout_sec)
    pub.publish(msg)


def assert_steps(steps, per_tick):
    """Check moving steps: ``speed / odom_rate`` for a tick on time, never over the cap."""
    steps = np.abs(steps[np.abs(steps) > 1e-12])
    assert steps.size and steps.max() <= MAX_TICKS_MOVED * per_tick + 1e-9, steps
    # Late ticks move further (by the time that passed); most ticks are about on time.
    assert np.median(steps) == pytest.approx(per_tick, rel=0.5), steps


def goal_msg(node, x, y, frame='map'):
    return messages.pose_stamped_msg(x, y, frame, node.get_clock().now().to_msg())


def test_publishes_odom_in_the_configured_frames(spawn, executor, make_node):
    spawn(Agent, namespace='robot1', parameter_overrides=overrides(
        start_x=1.0, start_y=2.0, frame_id='world', child_frame_id='base_footprint',
        odom_rate=100.0))
    probe = make_node('probe')
    msg = wait_for_message(executor, probe, Odometry, '/robot1/odom', qos.SENSOR)
    assert msg is not None
    assert (msg.header.frame_id, msg.child_frame_id) == ('world', 'base_footprint')
    assert (msg.pose.pose.position.x, msg.pose.pose.position.y) == (1.0, 2.0)
    q = msg.pose.pose.orientation
    assert q.x ** 2 + q.y ** 2 + q.z ** 2 + q.w ** 2 == pytest.approx(1.0)
    assert msg.header.stamp.sec > 0
    assert msg.twist.twist.linear.x == 0.0  # idle until it has a goal or an allocation


def test_follows_goal_pose_straight_to_the_goal_and_holds(spawn, executor, make_node):
    agent = spawn(Agent, namespace='robot1', parameter_overrides=overrides(
        speed=5.0, odom_rate=100.0))
    probe = make_node('probe')
    rec = Recorder(probe, '/robot1/odom')
    pub = probe.create_publisher(PoseStamped, '/robot1/goal_pose', qos.RELIABLE)
    # No allocations at all: a Nav2-style goal is followed.
    publish_when_matched(executor, pub, goal_msg(probe, 2.0, 1.5))
    start = len(rec.msgs)
    assert spin_until(executor, lambda: rec.msgs and np.allclose(rec.last_xy(), (2.0, 1.5),
                                                                 atol=1e-12, rtol=0))
    path = rec.xy(start)
    moving = [m for m in rec.msgs[start:] if m.twist.twist.linear.x > 0]
    assert len(moving) >= 5
    for m in moving[:-1]:  # the last step is shorter: it lands on the goal
        assert m.twist.twist.linear.x == pytest.approx(5.0)
        yaw = 2.0 * math.atan2(m.pose.pose.orientation.z, m.pose.pose.orientation.w)
        assert yaw == pytest.approx(math.atan2(1.5, 2.0))
    # Straight: every point on the segment from the start to the goal.
    cross = path[:, 0] * 1.5 - path[:, 1] * 2.0
    np.testing.assert_allclose(cross, 0.0, atol=1e-9)
    assert_steps(np.hypot(*np.diff(path, axis=0).T), 5.0 / 100.0)
    n = len(rec.msgs)
    assert spin_until(executor, lambda: len(rec.msgs) >= n + 10)
    np.testing.assert_allclose(rec.xy(n), np.tile((2.0, 1.5), (len(rec.msgs) - n, 1)))
    assert agent.mode == 'goal'


def test_wanders_inside_the_world_when_allocated_none(spawn, executor, make_node):
    agent = spawn(Agent, namespace='robot2', cli_args=['--ros-args', '-r',
                                                       'allocations:=/allocations'],
                  parameter_overrides=overrides(speed=4.0, odom_rate=100.0, world_size=1.0,
                                                wander_period=0.2, start_x=0.5, start_y=0.5,
                                                seed=3))
    probe = make_node('probe')
    rec = Recorder(probe, '/robot2/odom')
    pub = probe.create_publisher(Int32MultiArray, '/allocations', qos.LATCHED)
    pub.publish(messages.allocation_msg([0, -1]))
    assert spin_until(executor, lambda: agent.mode == 'wander')
    start = len(rec.msgs)
    assert spin_until(executor, lambda: len(rec.msgs) >= start + 100)
    path = rec.xy(start)
    assert ((path >= 0.0) & (path <= 1.0)).all()
    assert np.hypot(*np.diff(path, axis=0).T).sum() > 0.5
    yaws = {round(2.0 * math.atan2(m.pose.pose.orientation.z, m.pose.pose.orientation.w), 6)
            for m in rec.msgs[start:]}
    assert len(yaws) >= 3  # the heading changes every wander_period
    # 0.8 m legs for 1 s in a 1 m world: it has met the walls, and stayed inside.
    assert (np.isclose(path, 0.0) | np.isclose(path, 1.0)).any()


def test_allocation_none_drops_the_goal(spawn, executor, make_node):
    agent = spawn(Agent, namespace='robot1', parameter_overrides=overrides(
        speed=1.0, odom_rate=100.0, start_x=0.5, start_y=0.5))
    probe = make_node('probe')
    goals = probe.create_publisher(PoseStamped, '/robot1/goal_pose', qos.RELIABLE)
    allocs = probe.create_publisher(Int32MultiArray, '/robot1/allocations', qos.LATCHED)
    allocs.publish(messages.allocation_msg([1, -1]))
    publish_when_matched(executor, goals, goal_msg(probe, 3.5, 3.5))
    assert spin_until(executor, lambda: agent.mode == 'goal')
    allocs.publish(messages.allocation_msg([-1, 1]))
    assert spin_until(executor, lambda: agent.mode == 'wander')
    assert agent.goal is None
    # A new goal (Nav2 style) is followed again.
    goals.publish(goal_msg(probe, 1.0, 1.0))
    assert spin_until(executor, lambda: agent.mode == 'goal')


def test_another_agents_allocation_does_not_affect_it(spawn, executor, make_node):
    agent = spawn(Agent, namespace='robot1', parameter_overrides=overrides(
        speed=5.0, odom_rate=100.0, agents=['robot1', 'robot2', 'robot3']))
    probe = make_node('probe')
    rec = Recorder(probe, '/robot1/odom')
    allocs = probe.create_publisher(Int32MultiArray, '/robot1/allocations', qos.LATCHED)
    # robot1 is allocated (task 2), the others are not: it holds still without a goal.
    allocs.publish(messages.allocation_msg([2, -1, -1]))
    assert spin_until(executor, lambda: agent.position is not None and agent.rejected == {}
                      and len(rec.msgs) > 5)
    spin_for(executor, 0.2)
    assert agent.mode == 'idle'
    np.testing.assert_array_equal(rec.xy()[-1], (0.0, 0.0))
    goals = probe.create_publisher(PoseStamped, '/robot1/goal_pose', qos.RELIABLE)
    publish_when_matched(executor, goals, goal_msg(probe, 1.0, 0.0))
    for alloc in ([2, 0, -1], [2, -1, 0], [2, 1, 0]):
        allocs.publish(messages.allocation_msg(alloc))
        spin_for(executor, 0.05)
        assert agent.mode == 'goal', alloc
    assert spin_until(executor, lambda: np.array_equal(rec.last_xy(), (1.0, 0.0)))
    # robot3 unallocated does not make robot1 wander either.
    allocs.publish(messages.allocation_msg([2, 1, -1]))
    spin_for(executor, 0.1)
    assert agent.mode == 'goal' and np.array_equal(agent.position, (1.0, 0.0))


def test_parameter_overrides_take_effect(spawn, executor, make_node):
    agent = spawn(Agent, namespace='robot2', parameter_overrides=overrides(
        speed=3.0, odom_rate=80.0, start_x=0.25, start_y=0.75))
    assert agent.agent_name == 'robot2'
    probe = make_node('probe')
    rec = Recorder(probe, '/robot2/odom')
    assert spin_until(executor, lambda: len(rec.msgs) > 0)
    assert rec.xy()[0].tolist() == [0.25, 0.75]
    pub = probe.create_publisher(PoseStamped, '/robot2/goal_pose', qos.RELIABLE)
    publish_when_matched(executor, pub, goal_msg(probe, 3.25, 0.75))
    assert spin_until(executor, lambda: len(rec.msgs) > 3 and rec.msgs[-1].twist.twist.linear.x
                      > 0)
    assert_steps(np.diff(rec.xy()[:, 0]), 3.0 / 80.0)
    assert rec.msgs[-1].twist.twist.linear.x == pytest.approx(3.0)


def test_parameter_updates_are_validated_and_take_effect(spawn, executor, make_node):
    agent = spawn(Agent, namespace='robot1', parameter_overrides=overrides(
        speed=1.0, odom_rate=100.0))
    for name, value, why in [('speed', 0.0, 'speed'), ('speed', -1.0, 'speed'),
                             ('odom_rate', 0.0, 'odom_rate'), ('odom_rate', -5.0, 'odom_rate'),
                             ('position_noise', -0.1, 'position_noise'),
                             ('wander_period', 0.0, 'wander_period'),
                             ('world_size', math.inf, 'world_size'),
                             ('frame_id', '', 'frame_id'),
                             ('seed', 4, 'read-only'), ('agents', ['x'], 'read-only')]:
        result = agent.set_parameters([Parameter(name, value=value)])[0]
        assert not result.successful, name
        assert why in result.reason, (name, result.reason)
    assert agent.get_parameter('speed').value == 1.0

    probe = make_node('probe')
    rec = Recorder(probe, '/robot1/odom')
    pub = probe.create_publisher(PoseStamped, '/robot1/goal_pose', qos.RELIABLE)
    publish_when_matched(executor, pub, goal_msg(probe, 4.0, 0.0))
    assert agent.set_parameters([Parameter('speed', value=2.0)])[0].successful
    assert agent.set_parameters([Parameter('odom_rate', value=40.0)])[0].successful
    assert agent._odom_timer.timer_period_ns == 25_000_000
    n = len(rec.msgs)
    assert spin_until(executor, lambda: len(rec.msgs) > n + 4)
    assert rec.msgs[-1].twist.twist.linear.x == pytest.approx(2.0)
    assert_steps(np.diff(rec.xy(n)[:, 0]), 2.0 / 40.0)
    assert agent.set_parameters([Parameter('frame_id', value='world')])[0].successful
    assert spin_until(executor, lambda: rec.msgs[-1].header.frame_id == 'world')


def test_params_file_takes_effect(spawn, tmp_path):
    path = tmp_path / 'agents.yaml'
    path.write_text(yaml.safe_dump({
        '/**/agent': {'ros__parameters': {'speed': 2.5, 'agents': ['a1', 'a2']}},
        '/a2/agent': {'ros__parameters': {'start_x': 1.5, 'seed': 9}},
    }))
    agent = spawn(Agent, namespace='a2', cli_args=['--ros-args', '--params-file', str(path)])
    config = read_config(agent, AgentConfig)
    assert (config.speed, config.agents, config.start_x, config.seed) == (2.5, ('a1', 'a2'),
                                                                          1.5, 9)
    np.testing.assert_array_equal(agent.position, (1.5, 0.0))


def test_shipped_params_file_is_the_defaults(spawn):
    agent = spawn(Agent, namespace='robot1', cli_args=['--ros-args', '--params-file',
                                                       str(CONFIG / 'agent.yaml')])
    assert read_config(agent, AgentConfig) == AgentConfig()
    data = yaml.safe_load((CONFIG / 'agent.yaml').read_text())
    assert set(data['/**/agent']['ros__parameters']) == set(AgentConfig.__dataclass_fields__)


def test_bad_inputs_are_counted_and_the_goal_is_kept(spawn, executor, make_node):
    agent = spawn(Agent, namespace='robot1', parameter_overrides=overrides(
        speed=0.5, odom_rate=100.0))
    probe = make_node('probe')
    goals = probe.create_publisher(PoseStamped, '/robot1/goal_pose', qos.RELIABLE)
    allocs = probe.create_publisher(Int32MultiArray, '/robot1/allocations', qos.LATCHED)
    publish_when_matched(executor, goals, goal_msg(probe, 3.0, 3.0))
    assert spin_until(executor, lambda: agent.goal is not None)

    def send(key, publish):
        send_until_counted(executor, agent, key, publish)

    send('goal_pose:non_finite_pose', lambda: goals.publish(goal_msg(probe, math.nan, 1.0)))
    send('goal_pose:non_finite_pose', lambda: goals.publish(goal_msg(probe, 1.0, -math.inf)))
    send('goal_pose:wrong_frame_id', lambda: goals.publish(goal_msg(probe, 1.0, 1.0, 'odom')))
    send('goal_pose:empty_frame_id', lambda: goals.publish(goal_msg(probe, 1.0, 1.0, '')))
    wrong_layout = messages.allocation_msg([-1, -1])
    wrong_layout.layout.dim.append(MultiArrayDimension(label='tasks', size=1, stride=1))
    for key, msg in [('allocations:unknown_agent', messages.allocation_msg([-1])),
                     ('allocations:unknown_agent', messages.allocation_msg([-1, -1, -1])),
                     ('allocations:unknown_task', messages.allocation_msg([-2, 0])),
                     ('allocations:dual_allocation', messages.allocation_msg([1, 1])),
                     ('allocations:wrong_layout', wrong_layout)]:
        send(key, lambda msg=msg: allocs.publish(msg))
    # None of them changed the goal or made the agent wander.
    np.testing.assert_array_equal(agent.goal, (3.0, 3.0))
    assert agent.mode == 'goal'

    def values(msg):
        return {kv.key: kv.value for s in msg.status if s.hardware_id == 'robot1'
                for kv in s.values}

    keys = ['rejected/goal_pose:non_finite_pose', 'rejected/goal_pose:wrong_frame_id',
            'rejected/goal_pose:empty_frame_id', 'rejected/allocations:unknown_agent',
            'rejected/allocations:unknown_task', 'rejected/allocations:dual_allocation',
            'rejected/allocations:wrong_layout']
    msg = wait_for_message(executor, probe, DiagnosticArray, '/diagnostics', qos.RELIABLE,
                           lambda m: all(k in values(m) for k in keys), timeout_sec=4.0)
    assert msg is not None
    got = values(msg)
    assert int(got['rejected/goal_pose:non_finite_pose']) >= 2
    assert int(got['rejected/allocations:unknown_agent']) >= 2
    assert got['mode'] == 'goal'


def test_flood_is_rejected(spawn, executor, make_node):
    agent = spawn(Agent, namespace='robot1', parameter_overrides=overrides(
        max_message_rate=5.0))
    probe = make_node('probe')
    goals = probe.create_publisher(PoseStamped, '/robot1/goal_pose', qos.RELIABLE)
    publish_when_matched(executor, goals, goal_msg(probe, 1.0, 1.0))

    def flood():
        for _ in range(10):
            goals.publish(goal_msg(probe, 1.0, 1.0))
        return agent.rejected.get('goal_pose:flood', 0) > 0

    assert spin_until(executor, flood, 3.0)
    np.testing.assert_array_equal(agent.goal, (1.0, 1.0))


def test_position_noise_is_on_the_published_pose_only(spawn, executor, make_node):
    agent = spawn(Agent, namespace='robot1', parameter_overrides=overrides(
        odom_rate=100.0, position_noise=0.05, start_x=2.0, start_y=2.0, seed=5))
    probe = make_node('probe')
    rec = Recorder(probe, '/robot1/odom')
    assert spin_until(executor, lambda: len(rec.msgs) >= 30)
    xy = rec.xy()
    assert len(np.unique(xy, axis=0)) > 20
    assert np.abs(xy - 2.0).max() < 0.5 and 0.02 < xy.std(axis=0).mean() < 0.1
    assert rec.msgs[-1].pose.covariance[0] == pytest.approx(0.05 ** 2)
    np.testing.assert_array_equal(agent.position, (2.0, 2.0))


def test_agent_name_must_be_in_agents(ros_context, spawn):
    with pytest.raises(ValueError, match='not in agents'):
        Agent(context=ros_context, namespace='robot9')
    with pytest.raises(ValueError, match='not in agents'):
        Agent(context=ros_context, parameter_overrides=overrides(agent_name='robot9'))
    agent = spawn(Agent, namespace='fleet', parameter_overrides=overrides(agent_name='robot2'))
    assert agent.agent_name == 'robot2'


def test_help_prints_usage_without_ros(capsys):
    import rclpy
    assert main(['agent', '-h']) == 0
    out = capsys.readouterr().out
    assert 'usage: agent' in out
    for name in AgentConfig.__dataclass_fields__:
        assert f'  {name} (' in out
    for topic in ('odom', 'goal_pose', 'allocations', '/diagnostics'):
        assert topic in out
    assert not rclpy.ok()


def test_node_attributes_do_not_shadow_node_properties(make_node):
    assert not shadowed_node_attributes(agent_node, make_node('plain'))


def test_detour_zones_slow_the_agent_inside_them(spawn, executor, make_node):
    # Inside x <= 1 the agent moves at half its (true) speed, outside at full speed.
    agent = spawn(Agent, namespace='robot1', parameter_overrides=overrides(
        speed=2.0, odom_rate=100.0, detour_zones=[0.0, 0.0, 1.0, 4.0, 0.5]))
    probe = make_node('probe')
    rec = Recorder(probe, '/robot1/odom')
    pub = probe.create_publisher(PoseStamped, '/robot1/goal_pose', qos.RELIABLE)
    publish_when_matched(executor, pub, goal_msg(probe, 2.0, 0.0))
    assert spin_until(executor, lambda: rec.msgs and rec.last_xy()[0] >= 2.0 - 1e-12)
    moving = [(m.pose.pose.position.x, m.twist.twist.linear.x) for m in rec.msgs
              if m.twist.twist.linear.x > 0]
    inside = [v for x, v in moving if x < 1.0 - 1e-9]
    # The last step lands on the goal; a step that began inside the zone ends past x = 1.
    outside = [v for x, v in moving[:-1] if x > 1.0 + MAX_TICKS_MOVED * 0.02 + 1e-9]
    assert inside and outside
    np.testing.assert_allclose(inside, 1.0)
    np.testing.assert_allclose(outside, 2.0)
    assert agent._cfg.zones() == ((0.0, 0.0, 1.0, 4.0, 0.5),)
    for bad in ([0.0, 0.0, 1.0], [1.0, 0.0, 0.0, 1.0, 0.5], [0.0, 0.0, 1.0, 1.0, 0.0]):
        result = agent.set_parameters([Parameter('detour_zones', value=bad)])[0]
        assert not result.successful and 'detour' in result.reason, bad
