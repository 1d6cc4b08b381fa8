"""A robot that is not this project's agent: ``goal_pose`` in, ``odom`` out, nothing else.

It is what any ROS 2 base with a simple go-to-pose controller looks like to the stack: it
drives straight to the last ``<name>/goal_pose`` at its own ``speed`` (which the planner does
not know) and publishes ``<name>/odom`` (nav_msgs/Odometry in the map frame, sensor QoS) at
``rate``. It never wanders, never reads ``allocations`` and has no parameters of the stack.
Like a real base it moves by the time that passed, not by timer ticks: a late tick (a busy
process) does not slow it down.
"""

import math
import time

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.node import Node

from mission_common import qos


class OutsideRobot(Node):
    """Straight-line go-to-goal robot publishing map-frame odometry."""

    def __init__(self, name, xy, speed=1.48, rate=50.0, frame_id='map', **kwargs):
        super().__init__('outside_robot', namespace=name, **kwargs)
        self.xy = np.array(xy, dtype=float)
        self.goal = None
        self.goals_received = 0
        self._frame_id = frame_id
        self._speed, self._max_dt = speed, 5.0 / rate
        self._ticked = time.monotonic()
        self._pub = self.create_publisher(Odometry, 'odom', qos.SENSOR)
        self.create_subscription(PoseStamped, 'goal_pose', self._on_goal, qos.RELIABLE)
        self.create_timer(1.0 / rate, self._tick)

    def _on_goal(self, msg):
        self.goal = np.array([msg.pose.position.x, msg.pose.position.y])
        self.goals_received += 1

    def _tick(self):
        now = time.monotonic()
        step = self._speed * min(now - self._ticked, self._max_dt)
        self._ticked = now
        if self.goal is not None:
            d = self.goal - self.xy
            dist = math.hypot(d[0], d[1])
            if dist <= step:
                self.xy = self.goal.copy()
            else:
                self.xy = self.xy + d * (step / dist)
        msg = Odometry()
        msg.header.frame_id = self._frame_id
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.child_frame_id = 'base_link'
        msg.pose.pose.position.x, msg.pose.pose.position.y = float(self.xy[0]), float(self.xy[1])
        msg.pose.pose.orientation.w = 1.0
        self._pub.publish(msg)
