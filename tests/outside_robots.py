"""An outside robot for the cross-package tests: ``goal_pose`` in, ``odom`` out, nothing else.

What any ROS 2 base with a go-to-pose controller looks like to the stack; it has no parameters
of the stack and never reads ``allocations``.
"""

import math

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.node import Node

from mission_common import messages, qos


class OutsideRobot(Node):
    """Drives straight to its last goal_pose and publishes map-frame odometry at 50 Hz.

    ``stuck``: it does not move (blocked) but keeps publishing its pose. ``goals`` keeps every
    goal received as ``(x, y, yaw)``, ``goal_from`` where the robot was when each arrived.
    """

    def __init__(self, name, xy, speed=1.0, **kwargs):
        super().__init__('outside_robot', namespace=name, **kwargs)
        self.xy = np.array(xy, dtype=float)
        self.goal = None
        self.goals = []
        self.goal_from = []
        self.stuck = False
        self._step = speed / 50.0
        self._pub = self.create_publisher(Odometry, 'odom', qos.SENSOR)
        self.create_subscription(PoseStamped, 'goal_pose', self._on_goal, qos.RELIABLE)
        self.create_timer(1.0 / 50.0, self._tick)

    def _on_goal(self, msg):
        p, q = msg.pose.position, msg.pose.orientation
        self.goal = np.array([p.x, p.y])
        self.goals.append((p.x, p.y, 2.0 * math.atan2(q.z, q.w)))
        self.goal_from.append(tuple(self.xy))

    def _tick(self):
        if self.goal is not None and not self.stuck:
            d = self.goal - self.xy
            dist = math.hypot(d[0], d[1])
            self.xy = self.goal.copy() if dist <= self._step else self.xy + d * self._step / dist
        self._pub.publish(messages.odometry_msg(
            self.xy[0], self.xy[1], 0.0, 0.0, 'map', 'base_link',
            self.get_clock().now().to_msg()))
