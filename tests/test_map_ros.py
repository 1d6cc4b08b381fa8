# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Through ROS on a map: map from a separate publisher, outside robots driving their own paths.

Four robots that are not this project's agents (``map_robots.PathRobot``: goal_pose in, odom
out, their own path on the map) and twelve tasks on a map with a wall; the map comes from a
node of its own on ``map``. Every mission completes with no dual allocation, the tasks'
negative coordinates included; the one-process ``mission`` on the shipped cave (negative
origin) completes and draws the rock.
"""

import numpy as np
from PIL import Image
from std_msgs.msg import Int32MultiArray

from map_robots import AGENTS, BOUNDS, MapPublisher, PathRobot, SPEED, wall_map, wall_mission
from mission_common import qos
from mission_planner.node.mission_main import run_mission, write_png
from mission_planner.node.planner_node import Planner
from ros_helpers import overrides, spin_until
from task_server.task_server_node import TaskServer


def run_on_map(spawn, executor, make_node, tmp_path, seed: int, path_costs: bool = True,
               timeout: float = 60.0) -> dict:
    """Run one 4 x 12 mission through ROS; return what it did."""
    mission = wall_mission(seed, tmp_path / f'wall_{seed}.yaml')
    spawn(MapPublisher, grid=wall_map())
    robots = [spawn(PathRobot, name=a.name, xy=(a.x, a.y), speed=SPEED)
              for a in mission.agents]
    shared = dict(agents=AGENTS, world_bounds=BOUNDS, path_costs=path_costs)
    server = spawn(TaskServer, parameter_overrides=overrides(
        mission_file=str(tmp_path / f'wall_{seed}.yaml'), task_radius=0.1, **shared))
    dual = []

    def on_alloc(msg):
        taken = [j for j in msg.data if j >= 0]
        dual.append(len(taken) - len(set(taken)))

    probe = make_node('allocations_probe')
    executor.add_node(probe)
    probe.create_subscription(Int32MultiArray, '/allocations', on_alloc, qos.LATCHED)
    planner = spawn(Planner, parameter_overrides=overrides(
        agent_speed=SPEED, task_radius=0.1, **shared))
    assert spin_until(executor, lambda: server.map_grid is not None
                      and planner.core.paths.on_map, 10.0)
    start = planner.get_clock().now().nanoseconds
    complete = spin_until(executor, lambda: server.board.complete, timeout)
    seconds = (planner.get_clock().now().nanoseconds - start) * 1e-9
    return {'complete': complete, 'seconds': seconds, 'dual': sum(dual),
            'blocked_visits': sum(r.blocked_visits for r in robots),
            'rejected': dict(server.rejected), 'planner_rejected': dict(planner.rejected)}


def test_four_outside_robots_complete_twelve_tasks_on_a_map_with_a_wall(spawn, executor,
                                                                         make_node, tmp_path):
    result = run_on_map(spawn, executor, make_node, tmp_path, seed=21)
    assert result['complete'], result
    assert result['dual'] == 0 and result['blocked_visits'] == 0
    assert not result['rejected'] and not result['planner_rejected']


def test_mission_on_the_cave_map_with_a_negative_origin_completes_and_draws_it(tmp_path):
    result = run_mission(['--ros-args', '-p', 'map_file:=cave.yaml', '-p', 'random_tasks:=3',
                          '-p', 'seed:=1'], timeout=90.0, echo=None)
    assert result.complete, result.error
    assert result.grid is not None and result.grid.origin_x < 0 and result.grid.origin_y < 0
    assert (result.task_xy < 0).any()
    blocked = result.grid.blocked()
    for xy in result.trajectories.values():
        for x, y in xy:
            assert not blocked[result.grid.cell_of(x, y)], (x, y)
    png = write_png(result, tmp_path / 'cave.png')
    with Image.open(png) as img:
        pixels = np.asarray(img.convert('L'))
    assert (pixels < 40).mean() > 0.05        # the cave's rock is drawn


def test_a_new_map_on_the_topic_changes_the_planners_costs_within_a_decision_period(
        spawn, executor, make_node, tmp_path):
    mission = wall_mission(30, tmp_path / 'wall_30.yaml')
    publisher = spawn(MapPublisher, grid=wall_map())
    for a in mission.agents:
        spawn(PathRobot, name=a.name, xy=(a.x, a.y), speed=0.1)
    shared = dict(agents=AGENTS, world_bounds=BOUNDS)
    server = spawn(TaskServer, parameter_overrides=overrides(
        mission_file=str(tmp_path / 'wall_30.yaml'), task_radius=0.1, **shared))
    planner = spawn(Planner, parameter_overrides=overrides(agent_speed=0.1, task_radius=0.1,
                                                           **shared))
    assert spin_until(executor, lambda: planner.core.paths.on_map
                      and planner.core.snapshot is not None, 10.0)
    assert np.isfinite(planner.core.live_costs()).all()
    sides = np.sign(mission.agent_xy()[:, 0])
    assert len(set(sides)) == 2           # robots on both sides of the wall
    publisher.publish(wall_map(wall_top=5.0))     # the wall now closes the room in two
    grid = planner.core.paths.grid
    assert spin_until(executor, lambda: planner.core.paths.grid is not grid, 2.0)
    # Every pair across the wall costs inf at once, in the planner and on tasks/costs.
    assert spin_until(executor, lambda: np.isinf(planner.core.live_costs()).any()
                      and np.isinf(server.costs()).any(), 0.5)
    task_sides = np.sign(mission.task_arrays().xy[:, 0])
    across = sides[:, None] != task_sides[None, :]
    np.testing.assert_array_equal(np.isinf(server.costs()), across)
