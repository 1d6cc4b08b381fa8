# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Path lengths on an occupancy grid: detours, reachability, caching, routes, straight mode."""

import numpy as np
import pytest

from mission_common import map_gen
from mission_common.costs import cost_matrix, distances
from mission_common.maps import GridMap, OCCUPIED
from mission_common.mission import TaskArrays
from mission_common.path_costs import advance, PathCosts, PlanningGrid
from mission_common.testing import wall_map


def test_path_around_a_wall_is_the_detour_length():
    costs = PathCosts(PlanningGrid(wall_map(), robot_radius=0.0))
    a, b = np.array([[-1.0, -4.0]]), np.array([[1.5, -4.0]])
    # Over the wall's top (y = 3): up 7 m, across, down 7 m; the grid path is a little longer.
    detour = 2 * np.hypot(1.1, 7.0) + 0.2
    length = float(costs.lengths(a, b)[0, 0])
    assert detour <= length <= 1.1 * detour
    assert float(distances(a, b)[0, 0]) == pytest.approx(2.5)


def test_lengths_are_never_shorter_than_the_straight_line():
    grid = PlanningGrid(map_gen.office(0.1), robot_radius=0.2)
    rng = np.random.default_rng(11)
    agents, tasks = map_gen.sample_free(rng, grid, 6), map_gen.sample_free(rng, grid, 9)
    costs = PathCosts(grid)
    lengths = costs.lengths(agents, tasks)
    assert np.isfinite(lengths).all()
    assert (lengths >= distances(agents, tasks) - 1e-9).all()
    legs = costs.legs(tasks)
    np.testing.assert_array_equal(legs, legs.T)
    assert (np.diag(legs) == 0).all()


def test_closed_room_is_unreachable_and_masked_in_straight_mode():
    grid = PlanningGrid(wall_map(door=False), robot_radius=0.0)
    agents = np.array([[-3.0, 0.0], [3.0, 0.0]])
    tasks = np.array([[2.0, 1.0], [-2.0, 1.0]])
    path = PathCosts(grid).lengths(agents, tasks)
    straight = PathCosts(grid, path_costs=False).lengths(agents, tasks)
    reach = np.array([[False, True], [True, False]])
    np.testing.assert_array_equal(np.isfinite(path), reach)
    np.testing.assert_array_equal(np.isfinite(straight), reach)
    np.testing.assert_allclose(straight[reach], distances(agents, tasks)[reach])


def test_inflation_closes_a_narrow_gap():
    # A top wall leaves a 1.9 m gap above the wall: open for a 0.3 m robot, not for a 1.2 m one.
    walled = wall_map()
    walled.data[-1:, :] = OCCUPIED
    near, far = np.array([[-1.0, 0.0]]), np.array([[1.0, 0.0]])
    assert np.isfinite(PathCosts(PlanningGrid(walled, 0.3)).lengths(near, far)).all()
    assert np.isinf(PathCosts(PlanningGrid(walled, 1.2)).lengths(near, far)).all()


def test_open_world_is_the_straight_line_exactly():
    rng = np.random.default_rng(2)
    a, t = rng.uniform(0, 4, (3, 2)), rng.uniform(0, 4, (5, 2))
    np.testing.assert_array_equal(PathCosts.open_world().lengths(a, t), distances(a, t))


def test_fields_are_cached_per_task():
    costs = PathCosts(PlanningGrid(wall_map(), 0.0))
    tasks = np.array([[2.0, 1.0], [-2.0, 1.0]])
    costs.prepare(tasks)
    assert costs.cached_tasks == 2
    first = costs.lengths(np.array([[-3.0, -3.0]]), tasks)
    costs.lengths(np.array([[4.0, 4.0]]), tasks)
    assert costs.cached_tasks == 2
    costs.forget(keep_xy=tasks[:1])
    assert costs.cached_tasks == 1
    np.testing.assert_array_equal(costs.lengths(np.array([[-3.0, -3.0]]), tasks), first)


def test_route_never_enters_a_blocked_cell_and_ends_at_the_task():
    grid = PlanningGrid(wall_map(), robot_radius=0.2)
    costs = PathCosts(grid, path_costs=False)     # robots drive paths in straight mode too
    start, goal = np.array([-1.0, -4.0]), np.array([1.5, -4.0])
    route = costs.route(start, goal)
    np.testing.assert_array_equal(route[-1], goal)
    points = np.vstack([start, route])
    for a, b in zip(points[:-1], points[1:]):
        assert grid.line_free(a, b)
    driven = np.hypot(*np.diff(points, axis=0).T).sum()
    assert driven <= PathCosts(grid).lengths(start[None], goal[None])[0, 0] + 1e-9
    assert PathCosts(PlanningGrid(wall_map(False), 0.2)).route(start, goal) is None


def test_advance_moves_along_waypoints_and_lands_on_the_last():
    waypoints = np.array([[0.0, 1.0], [1.0, 1.0]])
    pos, left = advance(waypoints, [0.0, 0.0], 1.5)
    np.testing.assert_allclose(pos, [0.5, 1.0])
    assert len(left) == 1
    pos, left = advance(left, pos, 5.0)
    np.testing.assert_array_equal(pos, [1.0, 1.0])
    assert len(left) == 0


def test_task_in_an_occupied_cell_names_the_cell():
    grid = PlanningGrid(wall_map(), 0.0)
    assert 'map cell (row 50, col 50), occupied (100)' in grid.blocked_at(0.05, 0.05)
    assert grid.blocked_at(-1.0, 0.0) == ''
    assert 'outside the map' in grid.blocked_at(6.0, 0.0)


def test_planning_resolution_coarsens_a_fine_map():
    fine = GridMap(np.zeros((800, 600), dtype=np.int8), 0.05)
    assert PlanningGrid(fine).shape == (267, 200)           # automatic: at most 90 000 cells
    assert PlanningGrid(fine, planning_resolution=0.5).shape == (80, 60)
    assert PlanningGrid(fine, planning_resolution=0.01).shape == (800, 600)


def test_cost_matrix_takes_path_lengths_unreachable_is_inf():
    grid = PlanningGrid(wall_map(door=False), robot_radius=0.0)
    agents = np.array([[-3.0, 0.0], [3.0, 0.0]])
    mission_tasks = np.array([[2.0, 1.0], [-2.0, 1.0]])
    tasks = TaskArrays(mission_tasks, np.zeros(2), np.zeros(2), np.zeros(2),
                       np.full(2, np.inf), np.ones(2))
    lengths = PathCosts(grid).lengths(agents, mission_tasks)
    cost = cost_matrix(agents, tasks, np.array([False, True]), lengths=lengths)
    assert np.isinf(cost[0, 0]) and cost[1, 0] == pytest.approx(lengths[1, 0])
    assert (cost[:, 1] == 0).all()       # done: 0 whatever the reachability
    straight = cost_matrix(agents, tasks, np.zeros(2, bool))
    np.testing.assert_array_equal(straight, distances(agents, mission_tasks))


def test_nodes_of_one_process_share_the_planning_grid_of_an_equal_map():
    from mission_common.map_source import MapSettings

    settings = MapSettings(robot_radius=0.2)
    a = settings.planning(wall_map())
    b = settings.planning(wall_map())          # an equal map, another object
    assert a.grid is b.grid and a is not b      # one grid, a cost source each
    c = MapSettings(robot_radius=0.4).planning(wall_map())
    assert c.grid is not a.grid
    closed = settings.planning(wall_map(door=False))
    assert closed.grid is not a.grid
