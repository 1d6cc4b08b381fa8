"""A robot that stops moving for good while its pose keeps arriving is stuck, whatever it says.

Outside robots (tests/outside_robots.py: ``goal_pose`` in, ``odom`` out, nothing else of the
stack) with a task server and a planner: robot2 never moves toward its goals but keeps
publishing odometry. The planner declares it stuck after ``stuck_timeout_s``, names it in
``/diagnostics`` (WARN), gives its task to robot1, and once robot2 moves again it gets new
work; the mission completes with every task done.
"""

import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import numpy as np
from rclpy.node import Node

from mission_common import qos
from mission_planner.node.planner_node import Planner
from outside_robots import OutsideRobot
from ros_helpers import overrides, spin_until
from task_server.task_server_node import TaskServer
from task_server_support import write_mission

DONE = 2
START = {'robot1': (0.3, 0.3), 'robot2': (3.7, 3.7)}
TASKS = [(0.8, 0.6), (3.3, 3.2), (1.5, 0.5), (2.0, 3.6), (0.5, 2.2), (3.6, 1.0)]


class DiagnosticsProbe(Node):
    """Keeps the messages of the planner's WARN statuses."""

    def __init__(self, **kwargs):
        super().__init__('diagnostics_probe', **kwargs)
        self.warnings = []
        self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, qos.RELIABLE)

    def _on_diag(self, msg):
        self.warnings += [s.message for s in msg.status
                          if 'planner' in s.name and s.level == DiagnosticStatus.WARN]


def task_at(xy) -> int:
    return int(np.argmin([math.hypot(xy[0] - x, xy[1] - y) for x, y in TASKS]))


def test_a_stuck_robot_loses_its_task_is_named_and_gets_work_once_it_moves(spawn, executor,
                                                                         tmp_path):
    path = write_mission(tmp_path / 'm.yaml',
                         [{'name': n, 'x': x, 'y': y} for n, (x, y) in START.items()],
                         [{'x': x, 'y': y} for x, y in TASKS])
    server = spawn(TaskServer, parameter_overrides=overrides(mission_file=path))
    spawn(OutsideRobot, name='robot1', xy=START['robot1'], speed=0.8)
    robot2 = spawn(OutsideRobot, name='robot2', xy=START['robot2'], speed=1.5)
    robot2.stuck = True
    probe = spawn(DiagnosticsProbe)
    # Several resends fit in the timeout: a goal published before discovery matched is lost.
    planner = spawn(Planner, parameter_overrides=overrides(
        fallback='greedy', policy='greedy', stuck_timeout_s=2.0, goal_retry_s=0.5))

    assert spin_until(executor, lambda: robot2.goals, 10.0), 'robot2 never got a goal'
    stuck_task = task_at(robot2.goals[-1])
    assert spin_until(executor, lambda: planner.core.stuck[1], 10.0), 'robot2 never stuck'
    assert not planner.core.stuck[0]
    assert spin_until(executor, lambda: any('stuck: robot2' in w for w in probe.warnings),
                      5.0), probe.warnings
    # Its task goes to robot1 (robot2 stays masked out while it stands still).
    assert spin_until(executor, lambda: planner.core.alloc[0] == stuck_task
                      or server.task_status[stuck_task] == DONE, 15.0)
    assert planner.core.alloc[1] == -1

    # It moves again (pushed free, 0.3 m), then follows its goals.
    robot2.goal, robot2.stuck = robot2.xy + (-0.3, 0.0), False
    assert spin_until(executor, lambda: not planner.core.stuck[1], 5.0)
    assert spin_until(executor, lambda: planner.core.alloc[1] >= 0
                      or (server.task_status == DONE).all(), 10.0)
    got_work = planner.core.alloc[1] >= 0
    assert spin_until(executor, lambda: (server.task_status == DONE).all(), 40.0), \
        server.task_status
    done_by = [server.board.record(j).completed_by for j in range(len(TASKS))]
    assert done_by[stuck_task] == 'robot1', done_by
    assert got_work and 'robot2' in done_by, done_by
    assert not planner.rejected and not server.rejected
