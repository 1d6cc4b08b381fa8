# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Planning on a map: route legs, the planner core's live path costs, the map simulator."""

from pathlib import Path

import numpy as np

from mission_common import map_gen
from mission_common.costs import distances
from mission_common.maps import load_map
from mission_common.mission import AgentSpec, Mission, TaskSpec
from mission_common.path_costs import PathCosts, PlanningGrid
from mission_common.testing import wall_map
from mission_common.world import WorldBounds
from mission_planner.core.planner_core import Configuration, PlannerCore
from mission_planner.learning.map_simulator import (
    map_episode_mission,
    MapWorld,
    paired_path_costs,
    run_map_episode,
)
from mission_planner.peers.registry import make_peer
from mission_planner.policy.protocol import DecidedBy, DecisionInputs, Scene

MAPS = Path(__file__).resolve().parents[1] / 'maps'
#: tools/write_maps.py's seed of the shipped cave.
CAVE_SEED = 2026




def test_route_planner_takes_the_agent_on_the_task_side_of_the_wall():
    # robot1 is 1.5 m from the task in a straight line but behind the wall; robot2 is 3 m away
    # on the task's side. Straight legs give the task to robot1, path legs to robot2.
    agents = np.array([[-1.0, -4.0], [3.5, -1.5]])
    task = np.array([[1.0, -4.0]])
    paths = PathCosts(PlanningGrid(wall_map(), robot_radius=0.2))
    lengths = paths.lengths(agents, task)
    for use_paths, winner in ((False, 0), (True, 1)):
        planner = make_peer('auction_ls')
        costs = (lengths if use_paths else distances(agents, task)) / 10.0
        scene = Scene(agents, task, 0.74, np.zeros(1), start_length=lengths if use_paths
                      else None, between_length=paths.legs(task) if use_paths else None)
        alloc = planner.decide(DecisionInputs(np.array([-1, -1]), costs, np.zeros(1, bool),
                                              None, scene))
        assert alloc[winner] == 0 and alloc[1 - winner] == -1


def test_core_live_costs_follow_the_path_and_mask_unreachable_pairs():
    grid = wall_map()
    core = PlannerCore(('robot1', 'robot2'), Configuration(world_size=4.0))
    paths = PathCosts(PlanningGrid(grid, robot_radius=0.2))
    core.set_paths(paths, WorldBounds(*grid.bounds))
    assert core.cost_scale == 10.0 and core.config.world_size == 4.0   # the map's scale
    # The observer's regions tile the map: its lower-left corner is region (0, 0), not clamped.
    assert core.model.observer.region((-4.9, -4.9)) == (0, 0)
    assert core.model.observer.region((4.9, 4.9)) == (3, 3)
    tasks = np.array([[1.0, -4.0], [-3.0, 0.0]])
    ref = np.array([[-1.0, -4.0], [3.0, 0.0]])
    for i, xy in enumerate(ref):
        core.set_odom(i, xy, 0.0)
    core.set_tasks(tasks)
    core.set_costs(paths.lengths(ref, tasks))
    core.set_status([0, 0])
    # robot1 drives 2 m up its side of the wall: the live cost is the path length from where
    # it is now (2 m shorter to task 0, over the wall's top), not the straight line's change.
    core.set_odom(0, (-1.0, -2.0), 0.1)
    live = core.live_costs()
    np.testing.assert_allclose(live[0], paths.lengths([[-1.0, -2.0]], tasks)[0], rtol=1e-9)
    assert core.unreachable_tasks() == []
    core.set_policy(2, None, DecidedBy.GREEDY)
    decision = core.decide(0.5)
    assert sorted(decision.alloc.tolist()) == [0, 1]


def test_map_episode_never_allocates_the_closed_room_and_completes_the_rest():
    world = MapWorld(map_gen.office(0.1))
    mission = map_episode_mission(world, 7, 0, 3, 5)
    closed = TaskSpec('closed', 21.0, 13.0, radius=0.05)     # the office's doorless room
    mission = mission.with_tasks(mission.tasks + (closed,))
    for name in ('greedy', 'auction_ls', 'fleet'):
        result = run_map_episode(make_peer(name), mission, world, np.random.default_rng(1))
        assert not result.livelock, name
        assert result.dual_allocations == 0, name
        assert not (result.allocations == 5).any(), name
        assert (result.completed_at[:5] > 0).all() and result.completed_at[5] == -1
        # Every position the agents were at is in a free map cell.
        blocked = world.map.blocked()
        for xy in result.trajectory.reshape(-1, 2):
            assert not blocked[world.map.cell_of(*xy)], (name, xy)


def test_paired_path_costs_are_paired_and_report_a_change():
    world = MapWorld(map_gen.warehouse(0.1))
    run = paired_path_costs(lambda: make_peer('auction_ls'), world, 2, 4, 4, 3)
    summary = run.summary()
    assert summary['episodes'] == 4
    assert summary['unreachable_or_dual_allocations'] == 0
    # Both arms drive the same missions with robots that go around the racks: a path arm can
    # only be as slow as the straight arm is by chance, never absurdly (a cap of 400 steps).
    assert 0 < summary['path_steps'] < 400 and 0 < summary['straight_steps'] < 400
    same = paired_path_costs(lambda: make_peer('auction_ls'), world, 2, 4, 4, 3)
    np.testing.assert_array_equal(same.path_steps, run.path_steps)


def test_shipped_maps_are_the_builders_and_the_cave_has_a_negative_origin():
    built_maps = {'warehouse': map_gen.warehouse(), 'office': map_gen.office(),
                  'cave': map_gen.cave(np.random.default_rng(CAVE_SEED))}
    for name, built in built_maps.items():
        shipped = load_map(MAPS / f'{name}.yaml')
        np.testing.assert_array_equal(shipped.data, built.data)
        assert shipped.resolution == built.resolution
        assert (shipped.origin_x, shipped.origin_y) == (built.origin_x, built.origin_y)
    cave = load_map(MAPS / 'cave.yaml')
    assert cave.origin_x < 0 and cave.origin_y < 0


def test_map_mission_on_the_cave_uses_negative_coordinates():
    world = MapWorld(load_map(MAPS / 'cave.yaml'))
    mission = map_episode_mission(world, 5, 0, 2, 6)
    xy = np.vstack([mission.agent_xy(), mission.task_arrays().xy])
    assert (xy < 0).any()
    assert all(mission.bounds.outside(x, y) == '' for x, y in xy)
    result = run_map_episode(make_peer('auction_ls'), mission, world, np.random.default_rng(2))
    assert not result.livelock


def test_open_world_mission_is_unchanged_by_the_scene_lengths():
    # Without lengths the scene is today's: a straight-line mission gives the same plan.
    mission = Mission((AgentSpec('a', 0.0, 0.0, 0.185),), (TaskSpec('t', 0.5, 0.0),))
    scene = Scene(mission.agent_xy(), mission.task_arrays().xy, 0.185)
    assert scene.start_length is None and scene.between_length is None
    planner = make_peer('auction_ls')
    inputs = DecisionInputs(np.array([-1]), np.array([[0.5]]), np.zeros(1, bool), None, scene)
    assert planner.decide(inputs).tolist() == [0]


def test_cli_scale_and_mismatch_on_a_map(capsys, tmp_path):
    from mission_planner.cli.commands import main

    assert main(['scale', '--map', str(MAPS / 'office.yaml'), '--agents', '2', '--tasks', '3',
                 '--episodes', '2', '--policies', 'greedy', 'auction_ls', '--quiet']) == 0
    out = capsys.readouterr().out
    assert '| auction_ls | 2 |' in out and '| greedy path_costs:=false | 2 |' in out
    assert main(['mismatch', '--map', 'family', '--agents', '2', '--tasks', '2',
                 '--episodes', '2', '--policy', 'greedy']) == 0
    assert 'greedy path_costs:=false' in capsys.readouterr().out
    assert main(['scale', '--map', str(tmp_path / 'none.yaml'), '--episodes', '1']) == 2
    assert 'cannot read map file' in capsys.readouterr().err


def test_guided_regions_tile_the_map_bounds():
    from mission_planner.guided.reward import task_features

    bounds = WorldBounds(-15.0, -10.0, 15.0, 10.0)
    xy = [[-14.0, -9.0], [14.0, 9.0], [0.5, 0.5]]
    assert [f[0] for f in task_features(xy, 4.0, 2, bounds=bounds)] == [
        'region:0,0', 'region:1,1', 'region:1,1']
    # Without bounds: the square [0, world_size]^2, as before (negative poses clamp to 0, 0).
    assert [f[0] for f in task_features(xy, 4.0, 2)] == ['region:0,0', 'region:1,1',
                                                          'region:0,0']
