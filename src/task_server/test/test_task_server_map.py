# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The task server on a map: map_file published latched, path costs, reachability, map updates."""

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid
import numpy as np
from std_msgs.msg import Float32MultiArray

from mission_common import messages, qos
from mission_common.costs import distances
from mission_common.map_source import map_msg
from mission_common.maps import FREE, GridMap, OCCUPIED, save_map
from mission_common.testing import overrides, send_until_counted, spin_until
from task_server.task_server_node import TaskServer
from task_server_support import costs_of, FakeFleet, latest, write_mission

AGENTS = ['robot1', 'robot2']
AGENT_XY = [(-3.0, -4.0), (-2.0, 2.0)]


def _map(door=True):
    """10 m x 10 m from (-5, -5): a wall at x = 0 (a door above y = 3), a closed room."""
    cells = np.full((100, 100), FREE, dtype=np.int8)
    cells[:, 50:52] = OCCUPIED
    if door:
        cells[80:, 50:52] = FREE
    cells[10:31, 70:91] = OCCUPIED       # the room x 2..4, y -4..-2, walls 0.1 m
    cells[11:30, 71:90] = FREE
    return GridMap(cells, 0.1, -5.0, -5.0)


def _mission(tmp_path):
    return write_mission(tmp_path / 'mission.yaml',
                         [{'name': n, 'x': x, 'y': y} for n, (x, y) in zip(AGENTS, AGENT_XY)],
                         [{'x': 1.0, 'y': -4.0}, {'x': -2.0, 'y': 2.0}], world_size=1.0)


def test_map_file_is_published_and_costs_are_paths(spawn, executor, make_node, tmp_path):
    path = save_map(_map(), tmp_path / 'wall.yaml')
    spawn(FakeFleet, agents=AGENTS, xy=AGENT_XY)
    server = spawn(TaskServer, parameter_overrides=overrides(
        agents=AGENTS, mission_file=_mission(tmp_path), map_file=str(path)))
    probe = make_node('probe')
    grid = latest(executor, probe, OccupancyGrid, 'map')
    assert (grid.info.width, grid.info.height) == (100, 100)
    assert (grid.info.origin.position.x, grid.info.origin.position.y) == (-5.0, -5.0)
    # A task at (-3.2, 3.1): negative coordinates, inside the map's world.
    assert server.board.mission.bounds.as_list() == [-5.0, -5.0, 5.0, 5.0]
    straight = distances(np.array(AGENT_XY), np.array([[1.0, -4.0], [-2.0, 2.0]])) - 0.05
    msg = latest(executor, probe, Float32MultiArray, 'tasks/costs',
                 lambda m: costs_of(m)[0, 0] > 2.0 * straight[0, 0])
    costs = costs_of(msg)
    # robot1 reaches task 0 over the wall's top: far longer than the 4 m straight line.
    assert 14.0 < costs[0, 0] < 16.5
    np.testing.assert_allclose(costs[1, 1], 0.0, atol=1e-6)

    def add(x, y):
        return lambda: probe_pub.publish(messages.pose_stamped_msg(
            x, y, 'map', probe.get_clock().now().to_msg()))

    probe_pub = probe.create_publisher(PoseStamped, 'tasks/add', qos.RELIABLE)
    send_until_counted(executor, server, 'tasks/add:in_obstacle', add(0.05, -1.0))
    send_until_counted(executor, server, 'tasks/add:unreachable', add(3.0, -3.0))
    assert len(server.board) == 2
    adding = add(-3.2, 3.1)
    assert spin_until(executor, lambda: len(server.board) >= 3 or adding())


def test_map_from_a_separate_publisher_and_a_closed_door(spawn, executor, make_node,
                                                         tmp_path):
    fleet = spawn(FakeFleet, agents=AGENTS, xy=AGENT_XY)
    server = spawn(TaskServer, parameter_overrides=overrides(
        agents=AGENTS, mission_file=_mission(tmp_path), world_bounds=[-5.0, -5.0, 5.0, 5.0]))
    publisher = make_node('map_server')
    executor.add_node(publisher)
    map_pub = publisher.create_publisher(OccupancyGrid, 'map', qos.LATCHED)
    map_pub.publish(map_msg(_map(door=True), publisher.get_clock().now().to_msg()))
    assert spin_until(executor, lambda: server.costs()[0, 0] > 14.0)
    assert not server.board.unreachable.any()
    # The door closes: task 0 is behind the wall for robot1 and robot2 alike.
    map_pub.publish(map_msg(_map(door=False), publisher.get_clock().now().to_msg()))
    assert spin_until(executor, lambda: server.board.unreachable.tolist() == [True, False])
    assert np.isinf(server.costs()[:, 0]).all()
    probe = make_node('probe')

    def warned(msg):
        return any(s.name.startswith('task_server') and s.level == DiagnosticStatus.WARN
                   and any(kv.key == 'unreachable_tasks' and kv.value == '0' for kv in s.values)
                   for s in msg.status)

    latest(executor, probe, DiagnosticArray, '/diagnostics', warned, 4.0, qos.RELIABLE)
    # Task 1 is done where robot2 stands: the mission completes without the unreachable one.
    fleet.allocate([-1, 1])
    assert spin_until(executor, lambda: server.board.complete)
    assert not server.board.done[0]
    # A malformed map is rejected, the last good one kept.
    bad = map_msg(_map(door=True), publisher.get_clock().now().to_msg())
    bad.info.width = 99
    send_until_counted(executor, server, 'map:bad_map', lambda: map_pub.publish(bad))
    assert np.isinf(server.costs()[0, 0])


def test_board_reports_a_mission_task_in_an_obstacle_and_an_unreachable_one():
    from mission_common.mission import AgentSpec, Mission, TaskSpec
    from mission_common.path_costs import PathCosts, PlanningGrid
    from task_server.task_board import TaskBoard

    mission = Mission((AgentSpec('robot1', -3.0, -4.0),),
                      (TaskSpec('wall', 0.05, -1.0), TaskSpec('room', 3.0, -3.0),
                       TaskSpec('free', -2.0, 2.0)), 1.0, (-5.0, -5.0, 5.0, 5.0))
    board = TaskBoard(mission)
    assert board.problems() == ()
    board.set_paths(PathCosts(PlanningGrid(_map(), 0.2)), _map().bounds)
    problems = board.problems()
    assert [(p.index, p.reason) for p in problems] == [(0, 'in_obstacle')]
    assert 'map cell (row 40, col 50)' in problems[0].detail
    # Both the task in the wall and the one in the closed room are left out of completion.
    assert board.update_reachability(mission.agent_xy()) == (0, 1)
    assert board.unreachable.tolist() == [True, True, False]
