# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The decision explanations (mission_planner.core.explanation), without ROS."""

from itertools import permutations
import json

import numpy as np
import pytest

from mission_common.operator_state import OperatorState
from mission_planner.core.explanation import explain, explanation_json
from mission_planner.learning.policy_file import DEFAULT_ENCODING, load_policy, shipped_policy_path
from mission_planner.peers.auction import relocations
from mission_planner.peers.matching import matching_top_actions
from mission_planner.peers.registry import make_peer
from mission_planner.peers.routes import route_problem, route_times
from mission_planner.policy.protocol import DecidedBy, DecisionInputs, Scene
from planner_helpers import AGENTS, ready_core

SHIPPED = shipped_policy_path(2, 3, DEFAULT_ENCODING)


def test_each_agent_has_its_task_cost_runner_up_and_why():
    core = ready_core()
    state = OperatorState(2)
    state.pins[1] = 2
    state.forbidden.add((0, 1))
    core.set_operator(state)
    body = json.loads(explanation_json(AGENTS, core.decide(0.0)))
    first, second = body['agents']
    assert (first['agent'], first['task'], first['why']) == ('robot1', 0, 'greedy')
    assert first['cost'] == pytest.approx(2 ** 0.5 / 2 / 4, abs=1e-6)
    # Task 1 is forbidden to robot1 (null cost: not a runner-up), task 2 is the next best.
    assert first['forbidden'] == [1] and first['runner_up'] == 2
    assert (second['task'], second['why']) == (2, 'pinned')
    assert body['decided_by'] == 'greedy' and body['value'] is None
    assert body['top_actions'] == [] and body['plan'] is None and body['score_kind'] is None


def test_a_route_peer_reports_its_plan():
    core = ready_core()
    core.set_policy(3, make_peer('auction_ls'), DecidedBy.AUCTION_LS)
    body = explain(AGENTS, core.decide(0.0))
    assert body['policy'] == 'auction_ls' and set(body['plan']) == set(AGENTS)
    planned = sorted(j for route in body['plan'].values() for j in route)
    assert planned == [0, 1, 2]


@pytest.mark.parametrize('name', ['auction', 'auction_ls'])
def test_an_auction_lists_the_makespans_of_the_plans_it_compared(name):
    core = ready_core()
    peer = make_peer(name)
    core.set_policy(3, peer, DecidedBy(name))
    for t in (0.0, 0.5):  # the second decision also weighs the kept plan
        d = core.decide(t)
        body = explain(AGENTS, d)
        top = body['top_actions']
        assert body['score_kind'] == 'makespan' and 1 <= len(top)
        assert top[0] == {'alloc': d.alloc.tolist(), 'score': peer.plan_key[0]}
        assert all(set(a) == {'alloc', 'score'} and a['score'] >= 1 for a in top)
    assert len(top) >= 2 and top[1]['score'] >= top[0]['score']


def test_the_matching_lists_the_total_cost_of_its_best_assignments():
    core = ready_core()
    core.set_policy(3, make_peer('hungarian'), DecidedBy.HUNGARIAN)
    d = core.decide(0.0)
    body = explain(AGENTS, d)
    costs = d.inputs.costs
    top = body['top_actions']
    assert body['score_kind'] == 'total_cost' and len(top) == 3
    assert top[0]['alloc'] == d.alloc.tolist()
    for action in top:
        total = sum(costs[i, j] for i, j in enumerate(action['alloc']) if j >= 0)
        assert action['score'] == pytest.approx(total, abs=1e-6)
    # Every runner-up matches both agents here: none is cheaper than the best.
    assert [a['score'] for a in top] == sorted(a['score'] for a in top)
    assert len({tuple(a['alloc']) for a in top}) == 3


def test_peer_scores_fill_in_the_pins():
    core = ready_core()
    state = OperatorState(2)
    state.pins[1] = 2
    core.set_operator(state)
    core.set_policy(3, make_peer('hungarian'), DecidedBy.HUNGARIAN)
    body = explain(AGENTS, core.decide(0.0))
    # robot2 is held on task 2: robot1 alone is matched, to task 0 then to task 1.
    assert [a['alloc'] for a in body['top_actions']] == [[0, 2], [1, 2]]


@pytest.mark.skipif(SHIPPED is None, reason='no shipped 2 x 3 policy')
def test_a_learned_decision_lists_v_and_the_q_values_of_the_top_actions():
    core = ready_core()
    core.set_policy(3, load_policy(SHIPPED))
    d = core.decide(0.0)
    if d.decided_by != DecidedBy.LEARNED:
        pytest.skip('the start state is unvisited by the shipped policy')
    body = explain(AGENTS, d)
    top = body['top_actions']
    # (the table is stored in half precision: V(s) was computed before rounding)
    assert 1 <= len(top) <= 3 and top[0]['q'] == pytest.approx(body['value'], rel=1e-3)
    assert body['score_kind'] == 'q' and all(t['score'] == t['q'] for t in top)
    assert top[0]['alloc'] == d.alloc.tolist()
    assert [t['q'] for t in top] == sorted((t['q'] for t in top), reverse=True)


@pytest.mark.parametrize('seed', range(5))
def test_the_matching_runner_up_is_the_second_best_assignment(seed):
    rng = np.random.default_rng(seed)
    costs = rng.uniform(0.1, 1.0, (3, 5))
    inputs = DecisionInputs(np.full(3, -1), costs, np.zeros(5, bool), np.ones(3, bool))
    totals = sorted(sum(costs[i, j] for i, j in enumerate(p)) for p in permutations(range(5), 3))
    best = make_peer('hungarian').decide(inputs)
    top = matching_top_actions(inputs, best)
    assert [t for _, t in top[:2]] == pytest.approx(totals[:2])
    assert 2 <= len(top) <= 3 and all(t >= top[1][1] for _, t in top[2:])


@pytest.mark.parametrize('seed', range(5))
def test_relocations_are_the_best_single_moves_of_a_first_task(seed):
    rng = np.random.default_rng(seed)
    agent_xy, task_xy = rng.uniform(0, 1, (3, 2)), rng.uniform(0, 1, (6, 2))
    costs = np.sqrt(((agent_xy[:, None] - task_xy[None]) ** 2).sum(-1))
    problem = route_problem(costs, np.zeros(6, bool), None, Scene(agent_xy, task_xy, 0.1))
    routes = [[0, 1], [2, 3, 4], [5]]
    found = relocations(problem, routes)
    assert len(found) == 3
    for a, (alloc, span) in enumerate(found):
        # Every other route and position, brute force: the best makespan is the score.
        spans = []
        for b in range(3):
            for where in range(len(routes[b]) + 1):
                if b != a:
                    plan = [list(r) for r in routes]
                    plan[b].insert(where, plan[a].pop(0))
                    spans.append((max(route_times(problem, plan)), plan))
        assert span == min(s for s, _ in spans)
        heads = {tuple(r[0] if r else -1 for r in plan) for s, plan in spans if s == span}
        assert alloc in heads
