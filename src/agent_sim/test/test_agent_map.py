# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The simulated agent on a map: it drives around walls, never through an occupied cell."""

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid, Odometry
import numpy as np

from agent_sim.agent_node import Agent
from mission_common import messages, qos
from mission_common.map_source import map_msg
from mission_common.maps import save_map
from mission_common.testing import overrides, spin_until, wall_map


def _odometry(probe, topic):
    seen = []
    probe.create_subscription(Odometry, topic, lambda m: seen.append(
        (m.pose.pose.position.x, m.pose.pose.position.y)), qos.SENSOR)
    return seen


def test_agent_drives_around_the_wall_to_its_goal(spawn, executor, make_node, tmp_path):
    path = save_map(wall_map(), tmp_path / 'wall.yaml')
    agent = spawn(Agent, namespace='robot1', parameter_overrides=overrides(
        speed=20.0, odom_rate=100.0, start_x=-1.0, start_y=-4.0, map_file=str(path)))
    probe = make_node('probe')
    executor.add_node(probe)
    seen = _odometry(probe, '/robot1/odom')
    pub = probe.create_publisher(PoseStamped, '/robot1/goal_pose', qos.RELIABLE)
    assert spin_until(executor, lambda: pub.get_subscription_count() > 0)
    pub.publish(messages.pose_stamped_msg(1.5, -4.0, 'map', probe.get_clock().now().to_msg()))
    assert spin_until(executor, lambda: np.allclose(agent.position, (1.5, -4.0)), 10.0)
    xy = np.array(seen)
    # The detour: up past the wall's end (y > 3), never within the robot radius (0.2 m, less
    # the corner of a planning cell a segment may clip) of the wall.
    assert xy[:, 1].max() > 3.0
    near_wall = (xy[:, 0] > -0.15) & (xy[:, 0] < 0.35)
    assert (xy[near_wall, 1] > 3.0).all(), xy[near_wall]


def test_agent_holds_when_the_map_closes_its_path(spawn, executor, make_node):
    agent = spawn(Agent, namespace='robot1', cli_args=['--ros-args', '-r', 'map:=/map'],
                  parameter_overrides=overrides(speed=20.0, odom_rate=100.0, start_x=-1.0,
                                                start_y=-4.0))
    publisher = make_node('map_server')
    executor.add_node(publisher)
    map_pub = publisher.create_publisher(OccupancyGrid, 'map', qos.LATCHED)
    map_pub.publish(map_msg(wall_map(door=False), publisher.get_clock().now().to_msg()))
    pub = publisher.create_publisher(PoseStamped, '/robot1/goal_pose', qos.RELIABLE)
    assert spin_until(executor, lambda: pub.get_subscription_count() > 0
                      and agent.map_updates > 0)
    pub.publish(messages.pose_stamped_msg(1.5, -4.0, 'map',
                                          publisher.get_clock().now().to_msg()))
    assert spin_until(executor, lambda: agent.goal is not None)
    spin_until(executor, lambda: False, timeout_sec=0.5)
    np.testing.assert_array_equal(agent.position, (-1.0, -4.0))
    # The door opens: the agent sets off around the wall.
    map_pub.publish(map_msg(wall_map(door=True), publisher.get_clock().now().to_msg()))
    assert spin_until(executor, lambda: np.allclose(agent.position, (1.5, -4.0)), 10.0)
