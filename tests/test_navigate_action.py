"""Goals as Nav2's NavigateToPose action: an aborted goal returns the task to the fleet.

Needs ``nav2_msgs`` (a Jazzy install with Nav2, or ``make nav2-msgs``, which builds the
interface from the rosidl generator wheels; skipped without it). Two outside robots serve
``<name>/navigate_to_pose`` (an action server written here), drive to each goal and publish
map-frame odometry; robot1 aborts the first goal it is given. The planner (``goal_interfaces``:
``action`` for robot1, ``auto`` for robot2) takes the task off robot1 within one decision
period of the result, says why in ``mission/explanation``, robot2 does that task, and the
mission completes with every goal sent as the action.
"""

import json
import math
import time

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rclpy.action import ActionServer, CancelResponse
from rclpy.node import Node
from std_msgs.msg import Int32MultiArray, String

from mission_common import messages, qos
from mission_planner.node.planner_node import Planner
from ros_helpers import overrides, spin_until
from task_server.task_server_node import TaskServer
from task_server_support import write_mission

NavigateToPose = pytest.importorskip('nav2_msgs.action').NavigateToPose

DONE = 2
START = {'robot1': (0.4, 0.4), 'robot2': (3.6, 0.4)}
TASKS = [(1.0, 1.0), (3.0, 1.0), (2.0, 3.0), (0.8, 3.2)]
PERIOD = 0.5   # the planner's decision period (decision_rate 2 Hz)


class ActionRobot(Node):
    """Serves NavigateToPose: drives to the goal at ``speed``, succeeds there; odom at 50 Hz.

    ``abort_first``: the first goal is aborted at once (``aborted_at``: when, monotonic s).
    """

    def __init__(self, name, xy, speed=1.5, abort_first=False, **kwargs):
        super().__init__('action_robot', namespace=name, **kwargs)
        self.xy = np.array(xy, dtype=float)
        self.abort_first, self.aborted_at, self.aborted_goal = abort_first, None, None
        self.action_goals, self.topic_goals = [], 0
        self._current, self._finish = None, {}
        self._step = speed / 50.0
        self._server = ActionServer(self, NavigateToPose, 'navigate_to_pose', self._execute,
                                    handle_accepted_callback=self._on_accepted,
                                    cancel_callback=lambda handle: CancelResponse.ACCEPT)
        self._odom = self.create_publisher(Odometry, 'odom', qos.SENSOR)
        self.create_subscription(PoseStamped, 'goal_pose', self._on_topic_goal, qos.RELIABLE)
        self.create_timer(1.0 / 50.0, self._tick)

    def _on_topic_goal(self, msg):
        self.topic_goals += 1

    def _on_accepted(self, handle):
        p = handle.request.pose.pose.position
        self.action_goals.append((p.x, p.y))
        if self._current is not None:
            self._end(self._current, 'canceled' if self._current.is_cancel_requested
                      else 'abort')
        if self.abort_first and self.aborted_at is None:
            self.aborted_at, self.aborted_goal = time.monotonic(), (p.x, p.y)
            self._end(handle, 'abort')
            return
        self._current = handle

    def _end(self, handle, how):
        self._finish[id(handle)] = how
        if handle is self._current:
            self._current = None
        handle.execute()

    def _execute(self, handle):
        how = self._finish.pop(id(handle))
        if how == 'succeed':
            handle.succeed()
        elif how == 'abort':
            handle.abort()
        else:
            handle.canceled()
        return NavigateToPose.Result()

    def _tick(self):
        handle = self._current
        if handle is not None:
            if handle.is_cancel_requested:
                self._end(handle, 'canceled')
            else:
                p = handle.request.pose.pose.position
                d = np.array([p.x, p.y]) - self.xy
                dist = math.hypot(d[0], d[1])
                if dist <= self._step:
                    self.xy = np.array([p.x, p.y])
                    self._end(handle, 'succeed')
                else:
                    self.xy = self.xy + d * self._step / dist
                    feedback = NavigateToPose.Feedback()
                    feedback.distance_remaining = float(dist)
                    handle.publish_feedback(feedback)
        self._odom.publish(messages.odometry_msg(
            self.xy[0], self.xy[1], 0.0, 0.0, 'map', 'base_link',
            self.get_clock().now().to_msg()))


class Watcher(Node):
    """Records every allocation (with its time) and the latest explanation."""

    def __init__(self, **kwargs):
        super().__init__('watcher', **kwargs)
        self.allocations, self.explanations = [], []
        self.create_subscription(Int32MultiArray, 'allocations', lambda m: self.allocations.append(
            (time.monotonic(), list(m.data))), qos.LATCHED)
        self.create_subscription(String, 'mission/explanation',
                                 lambda m: self.explanations.append(json.loads(m.data)),
                                 qos.LATCHED)


def task_at(xy) -> int:
    return int(np.argmin([math.hypot(xy[0] - x, xy[1] - y) for x, y in TASKS]))


def test_an_aborted_goal_returns_the_task_within_one_decision_period(spawn, executor, tmp_path):
    path = write_mission(tmp_path / 'm.yaml',
                         [{'name': n, 'x': x, 'y': y} for n, (x, y) in START.items()],
                         [{'x': x, 'y': y} for x, y in TASKS])
    server = spawn(TaskServer, parameter_overrides=overrides(mission_file=path))
    robot1 = spawn(ActionRobot, name='robot1', xy=START['robot1'], abort_first=True)
    robot2 = spawn(ActionRobot, name='robot2', xy=START['robot2'])
    watcher = spawn(Watcher)
    planner = spawn(Planner, parameter_overrides=overrides(
        policy='greedy', goal_interfaces=['action', 'auto']))

    assert spin_until(executor, lambda: robot1.aborted_at is not None, 15.0), 'no goal aborted'
    aborted = task_at(robot1.aborted_goal)

    def off_robot1():
        return next((t for t, alloc in watcher.allocations
                     if t >= robot1.aborted_at and alloc[0] != aborted), None)

    assert spin_until(executor, lambda: off_robot1() is not None, 5.0)
    delay = off_robot1() - robot1.aborted_at
    print(f'task {aborted} off robot1 {delay * 1e3:.1f} ms after the abort')
    assert delay <= PERIOD, delay
    assert spin_until(executor, lambda: any(
        e.get('goal_failures') == [{'agent': 'robot1', 'task': aborted, 'outcome': 'aborted'}]
        for e in watcher.explanations), 5.0), watcher.explanations[-1:]
    assert spin_until(executor, lambda: (server.task_status == DONE).all(), 40.0), \
        server.task_status
    assert server.board.record(aborted).completed_by == 'robot2'
    assert robot1.topic_goals == 0 and len(robot1.action_goals) >= 2
    assert len(robot2.action_goals) >= 1
    assert planner.core.counters['goal_failures'] == 1 and not planner.rejected
