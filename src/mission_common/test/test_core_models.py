# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The pure core the learner builds on: mission model, costs (Eq. 1-2), progress, motion."""

import math
import warnings

import numpy as np
import pytest

from mission_common.costs import cost_matrix, CostWeights, coupling_costs, distances, MAX_COST
from mission_common.mission import (
    AgentSpec,
    check_tasks_in_world,
    Coupling,
    load_mission,
    Mission,
    mission_from_dict,
    mission_problems,
    mission_to_dict,
    MissionError,
    pose_outside_world,
    random_mission,
    save_mission,
    task_problems,
    TaskSpec,
)
from mission_common.motion import move_agents, step_toward, wander
from mission_common.progress import DONE, IN_PROGRESS, OPEN, task_status, update_progress


def _rich_mission():
    agents = (AgentSpec('robot1', 0.1, 0.2, 0.3, ('camera',)), AgentSpec('robot2', 0.8, 0.9))
    tasks = (
        TaskSpec('a', 0.5, 0.5, radius=0.05, dwell=2.0, window_open=1.0, window_close=10.0,
                 priority=2.0, coupling=Coupling(forbidden=('robot2',))),
        TaskSpec('b', 0.2, 0.7, coupling=Coupling(penalties=(('robot1', 0.4),),
                                                  preferred=('robot2',), preference_cost=0.3)),
        TaskSpec('c', 0.9, 0.1, coupling=Coupling(required_capability='camera')),
    )
    return Mission(agents, tasks, world_size=2.0)


def test_yaml_round_trip(tmp_path):
    mission = _rich_mission()
    path = tmp_path / 'mission.yaml'
    save_mission(mission, path)
    assert load_mission(path) == mission
    assert mission_from_dict(mission_to_dict(mission)) == mission


def test_bad_mission_files_name_the_problem(tmp_path):
    path = tmp_path / 'bad.yaml'
    path.write_text('agents: [{name: r, x: 0, y: 0, speed: -1}]\n')
    with pytest.raises(MissionError, match='speed must be > 0'):
        load_mission(path)
    path.write_text('agents: [{name: r, colour: red}]\n')
    with pytest.raises(MissionError, match='unknown agent keys'):
        load_mission(path)
    with pytest.raises(MissionError, match='cannot read'):
        load_mission(tmp_path / 'missing.yaml')


def test_random_mission_is_seeded_and_inside_the_world():
    a = random_mission(np.random.default_rng(7), 2, 4, world_size=3.0)
    b = random_mission(np.random.default_rng(7), 2, 4, world_size=3.0)
    c = random_mission(np.random.default_rng(8), 2, 4, world_size=3.0)
    assert a == b and a != c
    xy = np.concatenate([a.agent_xy(), a.task_arrays().xy])
    assert xy.shape == (6, 2) and (xy >= 0).all() and (xy <= 3.0).all()
    assert all(ag.speed == 0.185 for ag in a.agents)


def test_distance_only_cost_is_distance_and_zero_when_done():
    mission = random_mission(np.random.default_rng(1), 2, 3)
    tasks = mission.task_arrays()
    done = np.array([False, True, False])
    cost = cost_matrix(mission.agent_xy(), tasks, done)
    expected = np.linalg.norm(mission.agent_xy()[:, None] - tasks.xy[None], axis=-1)
    np.testing.assert_allclose(cost[:, [0, 2]], expected[:, [0, 2]], rtol=1e-15)
    assert (cost[:, 1] == 0.0).all()


def test_temporal_terms():
    tasks = Mission((AgentSpec('r', 0.0, 0.0),), (
        TaskSpec('t', 0.3, 0.4, radius=0.1, dwell=4.0, window_open=5.0, window_close=8.0),
    )).task_arrays()
    agent = np.array([[0.0, 0.0]])
    done = np.zeros(1, bool)
    w = CostWeights(spatial=1.0, wait=0.1, lateness=0.2, dwell=0.05)
    # t = 2: 0.4 beyond the radius, 3 s to wait, not late, 4 s of dwell left.
    assert cost_matrix(agent, tasks, done, t=2.0, weights=w)[0, 0] == pytest.approx(
        0.4 + 0.3 + 0.2)
    # t = 10, half the dwell done: 2 s late, 2 s of dwell left.
    assert cost_matrix(agent, tasks, done, t=10.0, dwell_done=np.array([2.0]),
                       weights=w)[0, 0] == pytest.approx(0.4 + 0.4 + 0.1)
    with pytest.raises(ValueError):
        CostWeights(wait=-1.0)


def test_coupling_terms_and_priority():
    mission = _rich_mission()
    j = coupling_costs(mission)
    assert j[1, 0] == math.inf and j[0, 0] == 0.0          # forbidden agent
    assert j[0, 1] == pytest.approx(0.4 + 0.3)             # penalty + not preferred
    assert j[1, 1] == 0.0                                  # preferred
    assert j[1, 2] == math.inf and j[0, 2] == 0.0          # capability required
    tasks = mission.task_arrays()
    cost = cost_matrix(mission.agent_xy(), tasks, np.zeros(3, bool), coupling=j)
    d = np.linalg.norm(mission.agent_xy()[0] - tasks.xy[0]) - 0.05
    assert cost[0, 0] == pytest.approx(d / 2.0)            # priority 2 halves the cost
    assert cost[1, 0] == math.inf
    done = np.array([True, False, False])
    assert cost_matrix(mission.agent_xy(), tasks, done, coupling=j)[1, 0] == 0.0


def _reference_distances(a, t):
    diff = a[..., :, None, :] - t[..., None, :, :]
    return np.sqrt(np.einsum('...k,...k->...', diff, diff))


def test_fast_kernels_match_the_straightforward_formulas():
    rng = np.random.default_rng(0)
    a, t = rng.random((50, 3, 2)), rng.random((50, 4, 2))
    np.testing.assert_array_equal(distances(a, t), _reference_distances(a, t))
    g = rng.random((50, 3, 2))
    step = rng.random((50, 3)) * 0.3
    diff = g - a
    dist = np.sqrt((diff * diff).sum(-1, keepdims=True))
    ref = a + diff * np.where(dist > step[..., None], step[..., None] / dist, 1.0)
    np.testing.assert_array_equal(step_toward(a, g, step), ref)


def test_progress_dwell_window_and_resume():
    tasks = Mission((AgentSpec('r'),), (TaskSpec('t', 0.5, 0.5, radius=0.1, dwell=2.0,
                                                 window_open=1.0),)).task_arrays()
    at = np.array([[0.55, 0.5]])
    away = np.array([[0.0, 0.0]])
    done, dwell = np.zeros(1, bool), np.zeros(1)
    # Before the window opens nothing accumulates.
    done, dwell, by = update_progress(at, np.array([0]), tasks.xy, tasks, done, dwell, 0.5, 1.0)
    assert dwell[0] == 0.0 and by[0] == -1
    done, dwell, by = update_progress(at, np.array([0]), tasks.xy, tasks, done, dwell, 1.5, 1.0)
    assert dwell[0] == 1.0 and not done[0]
    # Leaving keeps the dwell; unallocated agents do not dwell.
    done, dwell, by = update_progress(away, np.array([0]), tasks.xy, tasks, done, dwell, 2.5,
                                      1.0)
    done, dwell, by = update_progress(at, np.array([-1]), tasks.xy, tasks, done, dwell, 3.5, 1.0)
    assert dwell[0] == 1.0 and not done[0]
    assert task_status(done, np.array([-1]), dwell, 1)[0] == IN_PROGRESS
    done, dwell, by = update_progress(at, np.array([0]), tasks.xy, tasks, done, dwell, 4.5, 1.0)
    assert done[0] and by[0] == 0
    assert task_status(done, np.array([-1]), dwell, 1)[0] == DONE
    assert task_status(np.zeros(1, bool), np.array([-1]), np.zeros(1), 1)[0] == OPEN


def test_progress_batched_and_first_agent_completes():
    tasks = Mission((AgentSpec('a'), AgentSpec('b')), (TaskSpec('t', 0.5, 0.5),)).task_arrays()
    xy = np.array([[[0.5, 0.5], [0.5, 0.5]], [[0.5, 0.5], [0.1, 0.1]]])
    done, _, by = update_progress(xy, np.array([[0, 0], [-1, 0]]), np.repeat(tasks.xy[None], 2, 0),
                                  tasks, np.zeros((2, 1), bool), np.zeros((2, 1)), 1.0, 1.0)
    np.testing.assert_array_equal(done[:, 0], [True, False])
    np.testing.assert_array_equal(by[:, 0], [0, -1])


def test_motion():
    xy = np.array([[0.0, 0.0], [1.0, 1.0]])
    goal = np.array([[0.3, 0.4], [1.0, 1.0]])
    np.testing.assert_allclose(step_toward(xy, goal, 0.1), [[0.06, 0.08], [1.0, 1.0]])
    np.testing.assert_array_equal(step_toward(xy, goal, 1.0), goal)     # lands exactly
    moved = wander(np.array([[0.99, 0.5]]), 0.1, None, 1.0, heading=np.array([0.0]))
    np.testing.assert_allclose(moved, [[1.0, 0.5]])                      # clipped to the world
    # A heading is drawn for every agent whatever the allocation: same stream afterwards.
    r1, r2 = np.random.default_rng(0), np.random.default_rng(0)
    move_agents(xy, goal, np.array([True, True]), 0.1, r1, 1.0)
    move_agents(xy, goal, np.array([False, False]), 0.1, r2, 1.0)
    assert r1.random() == r2.random()


def test_absurd_finite_inputs_saturate_without_overflow():
    # (1e300, 1e300) squared overflows a float64; so do a weight of 1e300 times seconds and a
    # priority of 1e-300. Before: RuntimeWarning and inf (= forbidden for everyone).
    agents = (AgentSpec('a', 0.0, 0.0), AgentSpec('b', 1e300, -1e300))
    tasks = (TaskSpec('far', 1e300, 1e300, radius=0.05),
             TaskSpec('late', 1.0, 1.0, window_close=1.0, priority=1e-300),
             TaskSpec('paid', 0.5, 0.5, coupling=Coupling(penalties=(('a', 1e308),),
                                                          preferred=('b',),
                                                          preference_cost=1e308)),
             TaskSpec('banned', 0.5, 0.5, coupling=Coupling(forbidden=('a',))))
    mission = Mission(agents, tasks, world_size=4.0)
    weights = CostWeights(lateness=1e300, wait=1e300, dwell=1e300)
    with warnings.catch_warnings(), np.errstate(all='raise'):
        warnings.simplefilter('error')
        cost = cost_matrix(mission.agent_xy(), mission.task_arrays(), np.zeros(4, bool), t=1e10,
                           coupling=coupling_costs(mission), weights=weights)
        as_sent = cost.astype(np.float32)  # tasks/costs is float32
    assert np.isinf(cost).tolist() == [[False, False, False, True], [False] * 4]
    assert np.isfinite(as_sent[:, :3]).all()
    assert (cost[np.isfinite(cost)] <= 2 * MAX_COST).all() and cost[1, 0] == MAX_COST
    # A batch (the trainer's shape) saturates the same way.
    batch_xy = np.zeros((50, 2, 2))
    batch_xy[7, 1] = (1e300, -1e300)
    with warnings.catch_warnings(), np.errstate(all='raise'):
        warnings.simplefilter('error')
        batch = cost_matrix(batch_xy, mission.task_arrays(), np.zeros((50, 4), bool))
    assert np.isfinite(batch).all() and batch[7, 1, 1] == MAX_COST
    assert batch[0, 0, 2] == pytest.approx(math.sqrt(0.5)) and batch[0, 0, 1] == MAX_COST
    # Ordinary costs are untouched, to the bit.
    plain = random_mission(np.random.default_rng(3), 2, 3)
    np.testing.assert_array_equal(
        cost_matrix(plain.agent_xy(), plain.task_arrays(), np.zeros(3, bool)),
        np.linalg.norm(plain.agent_xy()[:, None] - plain.task_arrays().xy[None], axis=-1))


def test_pose_outside_world_counts_the_radius():
    assert pose_outside_world(0.0, 4.0, 4.0) == ''
    assert pose_outside_world(-0.05, 4.05, 4.0, margin=0.05) == ''
    assert 'outside the world [0, 4]^2' in pose_outside_world(4.1, 1.0, 4.0, margin=0.05)
    for x, y in [(1e30, 1e30), (-0.2, 1.0), (math.nan, 1.0), (1.0, math.inf)]:
        assert pose_outside_world(x, y, 4.0, margin=0.1), (x, y)
    inside = Mission((AgentSpec('r'),), (TaskSpec('edge', 4.04, 0.0, radius=0.05),), 4.0)
    check_tasks_in_world(inside)
    with pytest.raises(MissionError, match=r'task 1 \(far\) at \(5, 1\) is outside'):
        check_tasks_in_world(inside.with_tasks(inside.tasks + (TaskSpec('far', 5.0, 1.0),)))


def test_infeasible_tasks_are_named_with_their_reason():
    agents = (AgentSpec('robot1', capabilities=('camera',)), AgentSpec('robot2'))
    tasks = (
        TaskSpec('fine', 1.0, 1.0, coupling=Coupling(forbidden=('robot1',))),
        TaskSpec('nobody', 1.0, 1.0, coupling=Coupling(forbidden=('robot1', 'robot2'))),
        TaskSpec('lidar', 1.0, 1.0, coupling=Coupling(required_capability='lidar')),
        TaskSpec('camera_banned', 1.0, 1.0, coupling=Coupling(required_capability='camera',
                                                              forbidden=('robot1',))),
        TaskSpec('typo', 1.0, 1.0, coupling=Coupling(forbidden=('robot9',),
                                                     preferred=('robto2',),
                                                     penalties=(('robot3', 1.0),))),
        TaskSpec('away', 9.0, 1.0),
    )
    mission = Mission(agents, tasks, world_size=4.0)
    found = [(p.index, p.task, p.reason) for p in mission_problems(mission)]
    assert found == [(1, 'nobody', 'forbidden_for_all'), (2, 'lidar', 'no_capable_agent'),
                     (3, 'camera_banned', 'forbidden_for_all'),
                     (4, 'typo', 'unknown_agent'), (4, 'typo', 'unknown_agent'),
                     (4, 'typo', 'unknown_agent'), (5, 'away', 'outside_world')]
    # The rule is the cost model's: infeasible = inf for every agent.
    infeasible = {p.index for p in mission_problems(mission) if p.reason != 'unknown_agent'
                  and p.reason != 'outside_world'}
    assert infeasible == {j for j in range(len(tasks))
                          if np.isinf(coupling_costs(mission)[:, j]).all()}
    details = [str(p) for p in mission_problems(mission)]
    assert 'task 3 (camera_banned): forbidden_for_all (forbidden for robot1, the others lack ' \
           "'camera')" in details
    assert any('forbidden names robot9; the agents are robot1, robot2' in d for d in details)
    assert any("no agent has the capability 'lidar'" in d for d in details)
    assert task_problems(tasks[5], agents) == []          # no world given: not checked
    assert mission_problems(mission, check_world=False)[-1].reason == 'unknown_agent'
