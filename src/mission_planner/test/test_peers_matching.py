# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Hungarian matching and the peer registry: valid allocations, brute-force optimality."""

import itertools
import math

import numpy as np
import pytest

from mission_planner.peers.matching import hungarian_allocation, HungarianPolicy
from mission_planner.peers.registry import FAST_PEER_NAMES, make_peer, PEER_NAMES
from mission_planner.policy.greedy import GreedyPolicy
from mission_planner.policy.protocol import DecisionInputs, NO_TRACE, Policy
from peer_cases import check_allocation, random_decision


def brute_force_matching(costs, done, available):
    """``(pairs, total)`` of the best matching: most allowed pairs first, then least cost."""
    n, m = costs.shape
    agents = [i for i in range(n) if available[i]]
    tasks = [j for j in range(m) if not done[j]]
    best = (0, 0.0)
    for size in range(1, min(len(agents), len(tasks)) + 1):
        for chosen in itertools.combinations(agents, size):
            for order in itertools.permutations(tasks, size):
                total = sum(costs[i, j] for i, j in zip(chosen, order))
                if math.isfinite(total) and (size, -total) > (best[0], -best[1]):
                    best = (size, total)
    return best


def test_hungarian_is_the_brute_force_min_matching():
    rng = np.random.default_rng(3)
    for _ in range(300):
        n, m = int(rng.integers(1, 5)), int(rng.integers(1, 5))
        _, costs, done, available, _ = random_decision(rng, n, m, p_forbidden=0.3)
        out = hungarian_allocation(costs, done, available)
        check_allocation(out, costs, done, available)
        pairs = [(i, j) for i, j in enumerate(out.tolist()) if j >= 0]
        size, total = brute_force_matching(costs, done, available)
        assert len(pairs) == size
        assert sum(costs[i, j] for i, j in pairs) == pytest.approx(total)


def test_hungarian_leaves_agents_beyond_the_tasks_idle():
    costs = np.array([[0.5, 0.1], [0.2, 0.4], [0.3, 0.3]])
    np.testing.assert_array_equal(hungarian_allocation(costs, [False, False]), [1, 0, -1])
    np.testing.assert_array_equal(hungarian_allocation(costs, [True, True]), [-1, -1, -1])
    costs[:, 1] = math.inf
    np.testing.assert_array_equal(hungarian_allocation(costs, [False, False]), [-1, 0, -1])
    np.testing.assert_array_equal(
        hungarian_allocation(costs, [False, False], [True, False, True]), [-1, -1, 0])


def test_greedy_can_be_beaten_by_matching():
    # Greedy takes the closest pair (0.1) and leaves agent 1 the far task: 0.1 + 0.9.
    costs = np.array([[0.1, 0.2], [0.15, 0.9]])
    inputs = DecisionInputs(None, costs, np.zeros(2, bool))
    assert GreedyPolicy().decide(inputs).tolist() == [0, 1]
    assert HungarianPolicy().decide(inputs).tolist() == [1, 0]


# ortools (where installed) solves for a second a decision: its own test runs it briefly.
@pytest.mark.parametrize('name', [p for p in PEER_NAMES if p != 'ortools'])
def test_every_peer_is_a_policy_and_decides_validly(name):
    policy = make_peer(name)
    assert isinstance(policy, Policy) and policy.enc is None and policy.last == NO_TRACE
    assert policy.plans_routes == (name not in ('greedy', 'hungarian'))
    rng = np.random.default_rng(11)
    for _ in range(60):
        n, m = int(rng.integers(1, 7)), int(rng.integers(1, 10))
        alloc, costs, done, available, scene = random_decision(rng, n, m)
        # The same instance across unrelated decisions: a remembered plan must not leak.
        out = policy.decide(DecisionInputs(alloc, costs, done, available, scene))
        check_allocation(out, costs, done, available)
        out = policy.decide(DecisionInputs(alloc, costs, done, available))
        check_allocation(out, costs, done, available)
    assert policy.decisions == 120


def test_registry_names_and_errors():
    assert set(FAST_PEER_NAMES) < set(PEER_NAMES)
    assert PEER_NAMES[:2] == ('greedy', 'hungarian')
    assert make_peer('auction') is not make_peer('auction')
    assert make_peer('auction_ls').name == 'auction_ls'
    with pytest.raises(ValueError, match='unknown peer'):
        make_peer('simulated_annealing')


def test_only_route_planners_plan_from_the_scene():
    rng = np.random.default_rng(0)
    alloc, costs, done, available, scene = random_decision(rng, 3, 4)
    check_allocation(GreedyPolicy().decide(DecisionInputs(alloc, costs, done, available, scene)),
                     costs, done, available)
    auction = make_peer('auction')
    auction.decide(DecisionInputs(alloc, costs, done, available, scene))
    assert auction.without_scene == 0 and auction.plan is not None
    auction.decide(DecisionInputs(alloc, costs, done, available))
    assert auction.without_scene == 1 and auction.plan is None
