# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""MissionSim / BatchSim: one dynamics, paper decision-step semantics, exact optimum."""

import math

import numpy as np
import pytest

from mission_common.mission import AgentSpec, Mission, random_mission, TaskSpec
from mission_planner.experiments.evaluation import (
    episode_mission,
    run_batch,
    run_sequential,
    wander_rng,
)
from mission_planner.learning.simulator import BatchSim, count_dual, decision_step, MissionSim
from mission_planner.peers.optimal import optimal_plan, optimal_steps
from mission_planner.policy.greedy import GreedyPolicy
from planner_helpers import RoutePolicy


@pytest.mark.parametrize('n, m', [(2, 1), (2, 3), (3, 4)])
def test_batch_of_one_matches_mission_sim_step_for_step(n, m):
    for seed in range(5):
        batch = BatchSim(n, m, 1, np.random.default_rng(seed))
        rng = np.random.default_rng(seed)
        mission = random_mission(rng, n, m)
        sim = MissionSim()
        sim.reset(mission, rng)
        np.testing.assert_array_equal(batch.xy[0], sim.xy[0])
        np.testing.assert_array_equal(batch.task_xy[0], sim.task_xy[0])
        actions = np.random.default_rng(100 + seed).integers(-1, m, (30, n))
        for action in actions:
            if sim.finished:
                break
            np.testing.assert_array_equal(batch.costs()[0], sim.costs())
            res = batch.step(action[None])
            sim.step(action)
            np.testing.assert_array_equal(batch.xy[0], sim.xy[0])
            np.testing.assert_array_equal(batch.done[0], sim.done[0])
            np.testing.assert_array_equal(batch.alloc[0], sim.alloc[0])
            assert res.terminal[0] == sim.finished


@pytest.mark.parametrize('n, m, world', [(2, 1, 1.0), (2, 4, 1.0), (3, 3, 2.0)])
def test_batch_paper_path_equals_decision_step_bit_for_bit(n, m, world):
    # BatchSim steps the paper setting column-wise; the general path is decision_step and
    # cost_matrix. Same states, same random stream, same bits, with resets, duals and done
    # targets along the way.
    fast = BatchSim(n, m, 500, np.random.default_rng(4), world_size=world)
    slow = BatchSim(n, m, 500, np.random.default_rng(4), world_size=world)
    assert fast._paper
    slow._paper = False
    actions = np.random.default_rng(5)
    for _ in range(40):
        np.testing.assert_array_equal(fast.costs(), slow.costs())
        which = np.flatnonzero(fast.done.any(-1))[:50]
        np.testing.assert_array_equal(fast.costs(which), slow.costs(which))
        action = actions.integers(-1, m, (500, n))
        a, b = fast.step(action), slow.step(action)
        for name in ('xy', 'done', 'dwell_done', 'alloc', 't', 'steps'):
            np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name))
        for name in ('terminal', 'completed', 'dual'):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
        ended = a.terminal | (fast.steps >= 12)
        fast.reset(ended)
        slow.reset(ended)


def _mission(agents, tasks, **task_kw):
    return Mission(tuple(AgentSpec(f'r{i}', x, y, speed=0.2) for i, (x, y) in enumerate(agents)),
                   tuple(TaskSpec(f't{j}', x, y, **task_kw) for j, (x, y) in enumerate(tasks)))


def test_allocated_agent_moves_one_step_and_lands_exactly():
    sim = MissionSim()
    sim.reset(_mission([(0.0, 0.0)], [(0.5, 0.0)]), np.random.default_rng(0))
    sim.step([0])
    np.testing.assert_allclose(sim.xy[0, 0], [0.2, 0.0])
    sim.step([0])
    np.testing.assert_allclose(sim.xy[0, 0], [0.4, 0.0])
    assert not sim.finished
    by = sim.step([0])                   # 0.1 left < step: lands on the task, completes it
    np.testing.assert_array_equal(sim.xy[0, 0], [0.5, 0.0])
    assert sim.finished and by[0] == 0 and sim.alloc[0, 0] == -1 and sim.steps == 3
    assert np.all(sim.costs() == 0.0)    # cost exactly 0 once done


def test_unallocated_agents_wander_one_step_inside_the_world():
    sim = MissionSim()
    sim.reset(_mission([(0.5, 0.5), (0.0, 0.0)], [(0.9, 0.9)]), np.random.default_rng(1))
    for _ in range(50):
        before = sim.xy[0].copy()
        sim.step([-1, -1])
        assert np.all((sim.xy >= 0.0) & (sim.xy <= 1.0))
        moved = np.linalg.norm(sim.xy[0] - before, axis=-1)
        assert np.all(moved <= 0.2 + 1e-12)
    # Away from the walls the step is the full step length.
    sim.reset(_mission([(0.5, 0.5)], [(0.9, 0.9)]), np.random.default_rng(2))
    sim.step([-1])
    assert math.isclose(np.linalg.norm(sim.xy[0, 0] - [0.5, 0.5]), 0.2)


def test_agent_on_a_done_task_wanders_and_is_deallocated():
    sim = MissionSim()
    sim.reset(_mission([(0.0, 0.0), (0.9, 0.9)], [(0.1, 0.0), (0.5, 0.5)]),
              np.random.default_rng(0))
    sim.step([0, -1])
    assert sim.done[0, 0]
    sim.step([0, 1])
    assert sim.alloc[0, 0] == -1


def test_dwell_interrupted_resumes():
    sim = MissionSim()
    sim.reset(_mission([(0.0, 0.0)], [(0.1, 0.0), (0.1, 0.3)], dwell=3.0),
              np.random.default_rng(0))
    sim.step([0])                        # arrive + 1 s of dwell
    sim.step([0])                        # 2 s
    assert not sim.done[0, 0] and sim.dwell_done[0, 0] == 2.0
    sim.step([1])                        # leave: dwell kept
    assert sim.dwell_done[0, 0] == 2.0
    sim.step([0])                        # back on task 0 (0.2 away after one step): 3 s
    assert sim.done[0, 0]


def test_time_window_delays_completion():
    sim = MissionSim()
    sim.reset(_mission([(0.0, 0.0)], [(0.1, 0.0)], window_open=3.0), np.random.default_rng(0))
    steps = 0
    while not sim.finished:
        sim.step([0])
        steps += 1
    assert steps == 3                    # waits at the task until t >= 3
    assert optimal_steps(_mission([(0.0, 0.0)], [(0.1, 0.0)], window_open=3.0)) == 3


def test_count_dual():
    assert count_dual(np.array([0, 0, -1])) == 1
    assert count_dual(np.array([-1, -1])) == 0
    np.testing.assert_array_equal(count_dual(np.array([[1, 1, 1], [0, 1, 2]])), [3, 0])


def test_decision_step_with_explicit_headings_is_deterministic():
    xy = np.array([[[0.5, 0.5]]])
    task_xy = np.array([[[0.0, 0.0]]])
    tasks = _mission([(0.5, 0.5)], [(0.0, 0.0)]).task_arrays()
    out = decision_step(xy, task_xy, tasks, np.zeros((1, 1), bool), np.zeros((1, 1)),
                        np.zeros(1), np.array([[-1]]), 0.1, 1.0, 1.0, None,
                        heading=np.array([[0.0]]))
    np.testing.assert_allclose(out[0], [[[0.6, 0.5]]])


@pytest.mark.parametrize('m', [1, 2, 3])
def test_batched_evaluation_replays_the_sequential_one(m):
    seq = run_sequential(GreedyPolicy(), 2, m, 60, seed=4)
    bat = run_batch(GreedyPolicy(), 2, m, 60, seed=4)
    np.testing.assert_array_equal(seq.steps, bat.steps)


def test_optimal_plan_is_reached_in_the_simulator_and_bounds_greedy():
    sim = MissionSim()
    for e in range(40):
        for m in (1, 2, 3):
            mission = episode_mission(1, e, 2, m)
            plan = optimal_plan(mission)
            res = sim.run_episode(RoutePolicy(plan.routes), mission, wander_rng(1, e))
            assert res.steps == plan.steps
            greedy = sim.run_episode(GreedyPolicy(), mission, wander_rng(1, e))
            assert greedy.steps >= plan.steps


def test_optimal_one_task_is_nearest_agent_ceil():
    for e in range(30):
        mission = episode_mission(2, e, 2, 1)
        d = np.linalg.norm(mission.agent_xy() - mission.task_arrays().xy[0], axis=-1)
        assert optimal_steps(mission) == int(np.ceil(d.min() / 0.185 - 1e-12))


def test_optimal_one_agent_two_tasks_is_best_order():
    mission = _mission([(0.0, 0.0)], [(0.5, 0.0), (0.1, 0.0)])
    # 0 -> 0.1 -> 0.5: 1 + 2 steps; the other order 3 + 2.
    assert optimal_plan(mission).steps == 3
    assert optimal_plan(mission).routes == ((1, 0),)


def test_optimal_refuses_big_problems():
    with pytest.raises(ValueError):
        optimal_steps(random_mission(np.random.default_rng(0), 4, 2))
