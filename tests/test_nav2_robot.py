"""A robot that is not this project's agent joins by topic alone, the way a Nav2 robot does.

It reads only ``<name>/goal_pose`` and publishes only ``<name>/amcl_pose``
(geometry_msgs/PoseWithCovarianceStamped, reliable + transient local, and only when it moved,
as Nav2's AMCL does); no ``odom``, no ``allocations``. The task server and the planner take its
pose from ``amcl_pose`` (``pose_sources``) and the mission completes with it doing tasks.
"""

import math

from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
import numpy as np
from rclpy.node import Node

from agent_sim.agent_node import Agent
from mission_common import qos
from mission_common.node_params import read_config
from mission_planner.node.mission_main import agent_overrides
from mission_planner.node.planner_node import Planner
from ros_helpers import overrides, spin_until
from task_server.task_server_node import build_mission, TaskServer, TaskServerConfig

DONE = 2
SOURCES = ['odom', 'amcl_pose']


class Nav2LikeRobot(Node):
    """Drives straight to its goal_pose at ``speed`` and publishes amcl_pose when it moved."""

    def __init__(self, name, xy, speed=1.48, rate=20.0, **kwargs):
        super().__init__('nav2_like_robot', namespace=name, **kwargs)
        self.xy = np.array(xy, dtype=float)
        self.goal = None
        self.poses_sent = 0
        self._step = speed / rate
        self._pub = self.create_publisher(PoseWithCovarianceStamped, 'amcl_pose', qos.LATCHED)
        self.create_subscription(PoseStamped, 'goal_pose', self._on_goal, qos.RELIABLE)
        self.create_timer(1.0 / rate, self._tick)
        self._publish()  # AMCL's first estimate (latched: a late subscriber still gets it)

    def _on_goal(self, msg):
        self.goal = np.array([msg.pose.position.x, msg.pose.position.y])

    def _tick(self):
        if self.goal is None:
            return
        d = self.goal - self.xy
        dist = math.hypot(d[0], d[1])
        if dist == 0.0:
            return  # standing still: AMCL publishes nothing
        self.xy = self.goal.copy() if dist <= self._step else self.xy + d * self._step / dist
        self._publish()

    def _publish(self):
        msg = PoseWithCovarianceStamped()
        msg.header.frame_id = 'map'
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.pose.pose.position.x, msg.pose.pose.position.y = float(self.xy[0]), float(self.xy[1])
        msg.pose.pose.orientation.w = 1.0
        self._pub.publish(msg)
        self.poses_sent += 1


def test_a_robot_publishing_only_amcl_pose_completes_tasks(spawn, executor):
    shared = dict(agents=['robot1', 'robot2'], pose_sources=SOURCES)
    server = spawn(TaskServer, parameter_overrides=overrides(seed=4, random_tasks=4, **shared))
    mission = build_mission(read_config(server, TaskServerConfig))
    spawn(Agent, namespace='/robot1', cli_args=['--ros-args', '-r', 'allocations:=/allocations'],
          parameter_overrides=agent_overrides(mission, 0, 4))
    robot2 = spawn(Nav2LikeRobot, name='robot2', xy=mission.agent_xy()[1])
    planner = spawn(Planner, parameter_overrides=overrides(fallback='greedy', **shared))
    assert spin_until(executor, lambda: (server.task_status == DONE).all(), 30.0), \
        server.task_status
    done_by = [server.board.record(j).completed_by for j in range(len(mission.tasks))]
    assert 'robot2' in done_by, done_by
    assert robot2.poses_sent > 1
    assert spin_until(executor, lambda: planner.core.mission_complete, 5.0)
    assert not planner.rejected and not server.rejected
