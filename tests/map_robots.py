# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Robots that are not this project's agents, on a map: ``goal_pose`` in, ``odom`` out.

A :class:`PathRobot` plans its own path on the map it reads from ``/map`` (as a Nav2 robot's
planner does from map_server's topic: its own inflation, its own grid search, here the
project's pure :mod:`mission_common.path_costs`), drives it at its own speed by the time that
passed and publishes map-frame odometry. It reads nothing else of the stack. The map's
publisher is a node of its own (:class:`MapPublisher`), as map_server is.
"""

import time

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid, Odometry
import numpy as np
from rclpy.node import Node

from mission_common import map_gen, qos
from mission_common.map_source import grid_from_msg, map_msg
from mission_common.maps import FREE, GridMap, OCCUPIED
from mission_common.mission import AgentSpec, Mission, save_mission, TaskSpec
from mission_common.path_costs import advance, PathCosts, PlanningGrid

AGENTS = ['robot1', 'robot2', 'robot3', 'robot4']
BOUNDS = [-8.0, -5.0, 8.0, 5.0]
SPEED = 3.0


def wall_map(wall_top: float = 3.0) -> GridMap:
    """16 m x 10 m from (-8, -5): a wall at x = 0 .. 0.2 from the bottom up to ``wall_top``."""
    cells = np.full((100, 160), FREE, dtype=np.int8)
    cells[:int(round((wall_top + 5.0) / 0.1)), 80:82] = OCCUPIED
    cells[0, :] = cells[-1, :] = OCCUPIED
    cells[:, 0] = cells[:, -1] = OCCUPIED
    return GridMap(cells, 0.1, -8.0, -5.0)


def wall_mission(seed: int, path, wall_top: float = 3.0) -> Mission:
    rng = np.random.default_rng(seed)
    grid = PlanningGrid(wall_map(wall_top), 0.3)
    xy = map_gen.sample_free(rng, grid, len(AGENTS) + 12)
    mission = Mission(tuple(AgentSpec(n, *map(float, p), SPEED) for n, p in zip(AGENTS, xy)),
                      tuple(TaskSpec(f'task{j}', *map(float, p), radius=0.1)
                            for j, p in enumerate(xy[len(AGENTS):])), 1.0, tuple(BOUNDS))
    save_mission(mission, path)
    return mission


class MapPublisher(Node):
    """Publishes one map on ``/map`` (latched), like Nav2's map_server."""

    def __init__(self, grid, **kwargs):
        super().__init__('map_server', **kwargs)
        self.pub = self.create_publisher(OccupancyGrid, '/map', qos.LATCHED)
        self.publish(grid)

    def publish(self, grid) -> None:
        self.pub.publish(map_msg(grid, self.get_clock().now().to_msg()))


class PathRobot(Node):
    """A go-to-goal robot that drives its own grid path on the map from ``/map``."""

    def __init__(self, name, xy, speed=1.48, rate=50.0, robot_radius=0.2, **kwargs):
        super().__init__('path_robot', namespace=name, **kwargs)
        self.xy = np.array(xy, dtype=float)
        self.goal = None
        self.route = None
        self.paths = None
        self.blocked_visits = 0
        self._radius = robot_radius
        self._speed, self._max_dt = speed, 5.0 / rate
        self._ticked = time.monotonic()
        self._pub = self.create_publisher(Odometry, 'odom', qos.SENSOR)
        self.create_subscription(PoseStamped, 'goal_pose', self._on_goal, qos.RELIABLE)
        self.create_subscription(OccupancyGrid, '/map', self._on_map, qos.LATCHED)
        self.create_timer(1.0 / rate, self._tick)

    def _on_map(self, msg):
        grid = grid_from_msg(msg, 'map')
        self.map = grid
        self.paths = PathCosts(PlanningGrid(grid, self._radius))
        self.route = None

    def _on_goal(self, msg):
        goal = np.array([msg.pose.position.x, msg.pose.position.y])
        if self.goal is None or not np.array_equal(goal, self.goal):
            self.goal, self.route = goal, None

    def _tick(self):
        now = time.monotonic()
        step = self._speed * min(now - self._ticked, self._max_dt)
        self._ticked = now
        if self.goal is not None and self.paths is not None:
            if self.route is None:
                self.route = self.paths.route(self.xy, self.goal)
            if self.route is not None and len(self.route):
                self.xy, self.route = advance(self.route, self.xy, step)
                cell = self.map.cell_of(*self.xy)
                self.blocked_visits += int(cell is not None and self.map.blocked()[cell])
        msg = Odometry()
        msg.header.frame_id = 'map'
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.child_frame_id = 'base_link'
        msg.pose.pose.position.x, msg.pose.pose.position.y = float(self.xy[0]), float(self.xy[1])
        msg.pose.pose.orientation.w = 1.0
        self._pub.publish(msg)
