# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The exact DP: brute force on tiny cases, the simulator reaches it, where it fits."""

import itertools

import numpy as np

from mission_planner.peers.optimal import (
    fits,
    MAX_TASKS,
    MAX_TASKS_TWO_AGENTS,
    optimal_plan,
    optimal_routes,
    optimal_steps_dp,
    OptimalPolicy,
    paths_from,
    subset_costs,
)
from mission_planner.peers.routes import route_problem, route_time
from mission_planner.policy.protocol import DecisionInputs
from peer_cases import (
    check_allocation,
    paper_episode,
    random_decision,
    run_with_scene,
    with_forbidden,
)


def test_dp_equals_the_exhaustive_optimum_on_tiny_missions():
    rng = np.random.default_rng(0)
    checked = 0
    for n in (1, 2, 3):
        for m in (1, 2, 3, 4, 5):
            for e in range(6 if m < 5 else 3):
                mission = paper_episode(31, e, n, m)[0]
                if e % 2:
                    mission = with_forbidden(mission, rng)
                assert optimal_steps_dp(mission) == optimal_plan(mission).steps
                checked += 1
    assert checked > 60


def test_held_karp_is_the_best_order_of_every_subset():
    rng = np.random.default_rng(1)
    _, costs, done, _, scene = random_decision(rng, 1, 5, p_done=0.0, p_forbidden=0.0,
                                               p_unavailable=0.0)
    costs[0, 3] = np.inf
    problem = route_problem(costs, done, None, scene)
    best = subset_costs(paths_from(problem.between_array[0]), problem.start_array[0])
    for mask in range(1, 32):
        members = [j for j in range(5) if mask >> j & 1]
        fewest = min(route_time(problem, 0, list(p)) for p in itertools.permutations(members))
        assert best[mask] == (np.inf if 3 in members else fewest)


def test_optimal_routes_are_a_plan_of_that_makespan():
    rng = np.random.default_rng(2)
    for _ in range(40):
        n, m = int(rng.integers(1, 5)), int(rng.integers(1, 8))
        _, costs, done, available, scene = random_decision(rng, n, m)
        problem = route_problem(costs, done, available, scene)
        span, routes = optimal_routes(problem)
        times = [route_time(problem, i, r) for i, r in enumerate(routes)]
        assert max(times, default=0.0) == span
        planned = sorted(j for r in routes for j in r)
        assert len(planned) == len(set(planned))
        for i, route in enumerate(routes):
            assert all(problem.start[i][j] < np.inf for j in route)


def test_the_optimal_policy_reaches_the_optimum_in_the_simulator():
    for n, m in ((2, 4), (3, 6), (2, 9)):
        for e in range(4):
            mission, rng = paper_episode(5, e, n, m)
            policy = OptimalPolicy()
            assert run_with_scene(policy, mission, rng) == optimal_steps_dp(mission)
            assert policy.exact


def test_where_the_dp_fits():
    assert MAX_TASKS_TWO_AGENTS == 16 and MAX_TASKS == 12
    assert fits(1, 16) and fits(2, 16) and not fits(2, 17)
    assert fits(10, 12) and not fits(3, 13)
    # Beyond the limits the policy decides as auction_ls, validly.
    rng = np.random.default_rng(3)
    policy = OptimalPolicy()
    alloc, costs, done, available, scene = random_decision(rng, 3, 20, p_done=0.0,
                                                           p_unavailable=0.0)
    out = policy.decide(DecisionInputs(alloc, costs, done, available, scene))
    check_allocation(out, costs, done)
    assert not policy.exact and policy.fallbacks == 1
