# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The optional OR-Tools peer (skipped where the ortools extra is not installed)."""

import time

import numpy as np
import pytest

from mission_planner.peers import ortools_routing
from mission_planner.peers.auction import AuctionPolicy
from mission_planner.peers.registry import make_peer, PEER_NAMES
from mission_planner.peers.routes import auction_plan, plan_key, route_problem, route_times
from mission_planner.policy.protocol import DecisionInputs
from peer_cases import (
    check_allocation,
    decide_across_changing_inputs,
    paper_episode,
    random_decision,
    run_with_scene,
)


def test_the_registry_offers_ortools_only_where_it_is_installed():
    assert ('ortools' in PEER_NAMES) == ortools_routing.AVAILABLE
    if not ortools_routing.AVAILABLE:
        with pytest.raises(ValueError, match='needs the optional ortools package'):
            make_peer('ortools')


needs_ortools = pytest.mark.skipif(not ortools_routing.AVAILABLE, reason='ortools not installed')


@needs_ortools
def test_solved_routes_are_a_valid_plan():
    rng = np.random.default_rng(0)
    for _ in range(5):
        _, costs, done, available, scene = random_decision(rng, 4, 10)
        problem = route_problem(costs, done, available, scene)
        routes = ortools_routing.solve_routes(problem, None, 0.2)
        planned = [j for r in routes for j in r]
        assert len(planned) == len(set(planned))
        assert set(planned) == set(j for r in auction_plan(problem)[0] for j in r)
        for i, route in enumerate(routes):
            assert all(problem.start[i][j] != np.inf for j in route)
        assert np.isfinite(route_times(problem, routes)).all()


@needs_ortools
def test_ortools_decides_validly_across_changing_inputs():
    policy = ortools_routing.OrtoolsPolicy(time_limit=0.05)
    decide_across_changing_inputs(policy, 15, 0.1)
    assert policy.solves > 1


@needs_ortools
def test_ortools_is_never_worse_than_its_warm_start():
    for e in range(3):
        mission, rng = paper_episode(3, e, 3, 10)
        policy = ortools_routing.OrtoolsPolicy(time_limit=0.3)
        auction = AuctionPolicy(local_search=True)
        first = []
        run_with_scene(auction, mission, rng, on_step=lambda p: first.append(p.plan_key))
        mission, rng = paper_episode(3, e, 3, 10)
        solved = []
        run_with_scene(policy, mission, rng, on_step=lambda p: solved.append(p.plan_key))
        assert solved[0] <= first[0] and policy.solves == 1


@needs_ortools
def test_asynchronous_solves_never_delay_a_decision():
    rng = np.random.default_rng(2)
    alloc, costs, done, _, scene = random_decision(rng, 5, 16, p_done=0.0, p_forbidden=0.0,
                                                   p_unavailable=0.0)
    policy = ortools_routing.OrtoolsPolicy(time_limit=1.0, asynchronous=True)
    try:
        inputs = DecisionInputs(alloc, costs, done, None, scene)
        before = time.perf_counter()
        check_allocation(policy.decide(inputs), costs, done)
        assert time.perf_counter() - before < 0.5
        future = policy._pending[0]
        future.result(timeout=60)
        key = policy.plan_key
        check_allocation(policy.decide(inputs), costs, done)
        assert policy._pending is None and policy.plan_key <= key
    finally:
        policy.close()
    assert plan_key([0.0]) == (0.0, 0, 0.0)
