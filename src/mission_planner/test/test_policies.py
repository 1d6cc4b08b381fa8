# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Greedy, learned and route policies: the protocol, decide contract, masks, fallback, batch."""

import math

import numpy as np
import pytest

from mission_planner.learning.encoding import make_encoding
from mission_planner.learning.policy_file import load_policy, shipped_policy_path
from mission_planner.learning.qlearning import recipe, train
from mission_planner.policy.greedy import greedy_allocation, greedy_allocation_batch, GreedyPolicy
from mission_planner.policy.learned import LearnedPolicy
from mission_planner.policy.protocol import (
    BatchPolicy,
    DecisionInputs,
    DecisionTrace,
    NO_TRACE,
    Policy,
)
from planner_helpers import RoutePolicy

RULES = {'no_done': True, 'no_dual': True, 'work_conserving': True}


@pytest.fixture(scope='module')
def learned_2x3():
    return train(recipe('order', 2, 3, seed=0, total_steps=300_000)).policy()


def _inputs(rng, n, m):
    costs = rng.random((n, m))
    done = rng.random(m) < 0.3
    costs[:, done] = 0.0
    return np.full(n, -1), costs, done


def test_greedy_is_closest_agent_to_closest_task():
    costs = np.array([[0.3, 0.1, 0.9], [0.2, 0.05, 0.4]])
    np.testing.assert_array_equal(greedy_allocation(costs, [False] * 3), [0, 1])
    np.testing.assert_array_equal(greedy_allocation(costs, [False, True, False]), [2, 0])
    np.testing.assert_array_equal(greedy_allocation(costs, [True, True, True]), [-1, -1])
    np.testing.assert_array_equal(greedy_allocation(costs, [False] * 3, [False, True]), [-1, 1])
    costs[1, 1] = math.inf
    np.testing.assert_array_equal(greedy_allocation(costs, [False] * 3), [1, 0])


def test_batched_greedy_matches_greedy():
    rng = np.random.default_rng(0)
    for n, m in ((2, 1), (2, 4), (3, 3), (1, 2)):
        costs = rng.random((300, n, m))
        costs[::5, 0, 0] = costs[::5, -1, 0]
        costs[::7, 0, :] = np.inf
        done = rng.random((300, m)) < 0.3
        costs = np.where(done[:, None, :], 0.0, costs)
        batch = greedy_allocation_batch(costs, done)
        for k in range(300):
            np.testing.assert_array_equal(batch[k], greedy_allocation(costs[k], done[k]))


def test_every_shipped_policy_class_implements_the_protocol(learned_2x3):
    greedy, route = GreedyPolicy(), RoutePolicy([(0,), (1,)])
    for policy in (greedy, learned_2x3, route):
        assert isinstance(policy, Policy)
        assert isinstance(policy.last, DecisionTrace)
    assert isinstance(greedy, BatchPolicy) and isinstance(learned_2x3, BatchPolicy)
    assert not isinstance(route, BatchPolicy)
    assert greedy.enc is None and route.enc is None and learned_2x3.enc.name == 'order'
    assert greedy.last == NO_TRACE and route.last == NO_TRACE


def test_greedy_policy_reports_like_a_learned_one():
    g = GreedyPolicy()
    costs = np.array([[0.1, 0.2], [0.3, 0.4]])
    out = g.decide(DecisionInputs(np.array([-1, -1]), costs, np.zeros(2, bool)))
    assert out.dtype == np.int64 and g.decisions == 1 and g.fallbacks == 0
    assert g.last.state_index == -1 and math.isnan(g.last.value) and not g.last.fallback


def test_learned_decide_contract(learned_2x3):
    pol = learned_2x3
    assert (pol.n_agents, pol.n_tasks, pol.encoding) == (2, 3, 'order')
    rng = np.random.default_rng(1)
    for _ in range(300):
        alloc, costs, done = _inputs(rng, 2, 3)
        out = pol.decide(DecisionInputs(alloc, costs, done))
        assert out.shape == (2,) and out.dtype == np.int64
        chosen = out[out >= 0]
        assert len(set(chosen.tolist())) == len(chosen)          # no dual allocation
        assert not done[chosen].any()                            # no done task
        assert (out >= 0).sum() == min(2, int((~done).sum()))    # nobody idles
        assert isinstance(pol.last, DecisionTrace)
        code, _ = pol.enc.encode(alloc.tolist(), costs.tolist(), done.tolist())
        assert pol.last.state_index == code
        if not pol.last.fallback:
            assert math.isfinite(pol.last.value)
    assert pol.decisions >= 300


def test_learned_value_is_max_masked_q(learned_2x3):
    pol = learned_2x3
    rng = np.random.default_rng(2)
    alloc, costs, done = _inputs(rng, 2, 3)
    done[:] = False
    out = pol.decide(DecisionInputs(alloc, costs, done))
    row = pol._row[pol.last.state_index]
    valid = pol.space.masks(pol.open_bits[row:row + 1], **pol.rules)[0]
    q = np.where(valid, pol.q[row], -np.inf)
    assert pol.last.value == pytest.approx(float(q.max()), abs=1e-4)
    _, perm = pol.enc.encode(alloc.tolist(), costs.tolist(), done.tolist())
    best = pol.space.allocs[int(np.argmax(q))]
    assert out.tolist() == [perm[j] if j >= 0 else -1 for j in best]


def test_unavailable_agent_gets_none_and_table_decides_the_rest(learned_2x3):
    pol = learned_2x3
    rng = np.random.default_rng(3)
    visited = 0
    for _ in range(100):
        alloc, costs, done = _inputs(rng, 2, 3)
        done[:] = False
        out = pol.decide(DecisionInputs(alloc, costs, done, np.array([False, True])))
        assert out[0] == -1 and out[1] >= 0
        # A visited state is decided by the table (no fallback) even though training never
        # left an agent idle with several tasks open.
        assert pol.last.fallback == (pol.last.state_index not in pol._row)
        visited += not pol.last.fallback
        out = pol.decide(DecisionInputs(alloc, costs, done, np.array([False, False])))
        assert (out == -1).all()
    assert visited > 50


def test_forbidden_pair_never_allocated(learned_2x3):
    pol = learned_2x3
    rng = np.random.default_rng(4)
    for _ in range(100):
        alloc, costs, done = _inputs(rng, 2, 3)
        costs[0, :] = np.inf
        costs[0, 1] = 0.3
        costs[:, done] = 0.0
        out = pol.decide(DecisionInputs(alloc, costs, done))
        assert out[0] in (-1, 1) or done[out[0]]


def test_unvisited_state_falls_back_to_greedy():
    enc = make_encoding('order', 2, 2)
    code, _ = enc.encode([-1, -1], [[0.1, 0.5], [0.3, 0.2]], [False, False])
    q = np.full((1, 9), -1.0, dtype=np.float32)
    pol = LearnedPolicy(enc, np.array([code]), q, np.array([0b11]), RULES)
    costs = np.array([[0.9, 0.5], [0.3, 0.8]])            # another state
    out = pol.decide(DecisionInputs(np.array([-1, -1]), costs, np.zeros(2, bool)))
    np.testing.assert_array_equal(out, greedy_allocation(costs, np.zeros(2, bool)))
    assert pol.last.fallback and pol.fallbacks == 1 and pol.decisions == 1


def test_batched_decisions_match_single_ones(learned_2x3):
    pol = learned_2x3
    rng = np.random.default_rng(5)
    costs = rng.random((500, 2, 3))
    done = rng.random((500, 3)) < 0.3
    costs = np.where(done[:, None, :], 0.0, costs)
    alloc = np.full((500, 2), -1)
    batch, fell_back = pol.decide_batch(alloc, costs, done)
    for k in range(500):
        one = pol.decide(DecisionInputs(alloc[k], costs[k], done[k]))
        np.testing.assert_array_equal(batch[k], one)
        assert fell_back[k] == pol.last.fallback


def test_shape_mismatch_is_refused():
    enc = make_encoding('paper', 2, 2)
    with pytest.raises(ValueError, match='does not match'):
        LearnedPolicy(enc, np.array([1, 2]), np.zeros((2, 4)), np.array([3, 3]), RULES)


@pytest.mark.parametrize('m', [2, 4])
def test_cached_decisions_equal_fresh_ones(m):
    # Answers come from a cache under the encoding's decision key: they must be what a policy
    # without a cache decides, trace included (2 x 4: the summary with every task open).
    pol = load_policy(shipped_policy_path(2, m, 'order'))
    rng = np.random.default_rng(m)
    states = []
    for _ in range(200):
        alloc, costs, done = _inputs(rng, 2, m)
        costs = np.round(costs * 12) / 12           # ties, and keys shared between states
        costs[:, done] = 0.0
        states.append((alloc, costs, done))
    for alloc, costs, done in states * 3:           # the cache answers the repeats
        fresh = LearnedPolicy(pol.enc, pol.keys, pol.q, pol.open_bits, pol.rules,
                              best_action=pol.best_action, values=pol.values)
        np.testing.assert_array_equal(pol.decide(DecisionInputs(alloc, costs, done)),
                                      fresh.decide(DecisionInputs(alloc, costs, done)))
        assert pol.last == fresh.last
    assert 0 < len(pol._answers) <= 200
