"""Each goal's yaw is its task pose's orientation, or faces the way there when it has none.

A mission file task with ``yaw``, one without, and one added on ``tasks/add`` with an
orientation (as RViz's goal tool sends it); an outside robot records every goal_pose.
"""

import math

from geometry_msgs.msg import PoseStamped

from mission_common import messages, qos
from mission_planner.node.planner_node import Planner
from outside_robots import OutsideRobot
from ros_helpers import overrides, spin_until
from task_server.task_server_node import TaskServer
from task_server_support import write_mission

DONE = 2
WITH_YAW, WITHOUT, ADDED = (1.0, 1.0, 1.2), (3.0, 3.0, None), (3.2, 0.8, -2.0)


def angle_between(a, b) -> float:
    return abs(math.remainder(a - b, 2.0 * math.pi))


def test_goal_yaw_is_the_task_heading_or_the_direction_of_travel(spawn, executor, make_node,
                                                                tmp_path):
    path = write_mission(tmp_path / 'm.yaml', [{'name': 'robot1', 'x': 0.2, 'y': 0.2}],
                         [{'x': WITH_YAW[0], 'y': WITH_YAW[1], 'yaw': WITH_YAW[2]},
                          {'x': WITHOUT[0], 'y': WITHOUT[1]}])
    server = spawn(TaskServer, parameter_overrides=overrides(agents=['robot1'],
                                                             mission_file=path))
    robot = spawn(OutsideRobot, name='robot1', xy=(0.2, 0.2), speed=2.0)
    planner = spawn(Planner, parameter_overrides=overrides(agents=['robot1'], policy='greedy'))
    sender = make_node('task_adder')
    add = sender.create_publisher(PoseStamped, 'tasks/add', qos.RELIABLE)
    goal = messages.pose_stamped_msg(ADDED[0], ADDED[1], 'map', sender.get_clock().now().to_msg(),
                                     yaw=ADDED[2])
    assert spin_until(executor, lambda: add.get_subscription_count() > 0, 5.0)
    add.publish(goal)   # reliable, to a matched subscription: once
    assert spin_until(executor, lambda: len(server.task_status) == 3, 5.0)
    assert spin_until(executor, lambda: (server.task_status == DONE).all(), 30.0), \
        server.task_status

    # tasks/names reaches the planner (its marker labels), the added task's too.
    assert spin_until(executor, lambda: planner.task_names == ('task0', 'task1', 'task2'), 5.0), \
        (planner.task_names, planner.rejected)
    seen = {}
    for (x, y, yaw), start in zip(robot.goals, robot.goal_from):
        seen.setdefault((round(x, 3), round(y, 3)), []).append((yaw, start))
    for task in (WITH_YAW, ADDED):
        yaws = [yaw for yaw, _ in seen[task[:2]]]
        assert all(angle_between(yaw, task[2]) < 1e-6 for yaw in yaws), (task, yaws)
    for yaw, start in seen[WITHOUT[:2]]:
        travel = math.atan2(WITHOUT[1] - start[1], WITHOUT[0] - start[0])
        assert angle_between(yaw, travel) < 0.05, (yaw, travel, start)
