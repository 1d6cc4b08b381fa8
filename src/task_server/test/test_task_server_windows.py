# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The task server's ``tasks/windows``: the mission start and the mission file's time windows."""

import math

from geometry_msgs.msg import PoseStamped
from std_msgs.msg import Float64MultiArray

from mission_common import messages
from mission_common.task_windows import windows_from_msg
from mission_common.testing import overrides, spin_until
from task_server.task_server_node import TaskServer
from task_server_support import latest, write_mission

AGENTS = [{'name': 'robot1', 'x': 0.5, 'y': 0.5}, {'name': 'robot2', 'x': 3.5, 'y': 3.5}]
TASKS = [{'x': 1.0, 'y': 1.0, 'window_open': 2.0, 'window_close': 9.5},
         {'x': 3.0, 'y': 3.0}]


def windows(executor, node, n_tasks):
    msg = latest(executor, node, Float64MultiArray, 'tasks/windows',
                 lambda m: len(m.data) == 1 + 2 * n_tasks)
    return windows_from_msg(msg, n_tasks)


def test_windows_are_latched_with_the_mission_start_and_follow_added_tasks(
        spawn, executor, make_node, tmp_path):
    path = write_mission(tmp_path / 'windows.yaml', AGENTS, TASKS)
    server = spawn(TaskServer, parameter_overrides=overrides(mission_file=path))
    spin_until(executor, lambda: server.mission_time > 0.2)
    late = make_node('late_joiner')
    start, window_open, window_close = windows(executor, late, 2)
    assert window_open.tolist() == [2.0, 0.0] and window_close.tolist() == [9.5, math.inf]
    # The start is the server's mission start on its clock: mission time = clock - start.
    clock = late.get_clock().now().nanoseconds * 1e-9
    assert abs((clock - start) - server.mission_time) < 0.5
    # An added task has the default window (open at the start, no deadline).
    pub = late.create_publisher(PoseStamped, 'tasks/add', 10)
    assert spin_until(executor, lambda: pub.get_subscription_count() > 0)
    pub.publish(messages.pose_stamped_msg(2.0, 2.0, 'map', late.get_clock().now().to_msg()))
    assert spin_until(executor, lambda: len(server.board) == 3), server.rejected
    start3, window_open, window_close = windows(executor, late, 3)
    assert start3 == start
    assert window_open.tolist() == [2.0, 0.0, 0.0]
    assert window_close.tolist() == [9.5, math.inf, math.inf]
