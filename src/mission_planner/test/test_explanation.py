# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The decision explanations (mission_planner.explanation), without ROS."""

import json

import pytest

from mission_common.operator_state import OperatorState
from mission_planner.explanation import explain, explanation_json
from mission_planner.peers import make_peer
from mission_planner.policy_file import DEFAULT_ENCODING, load_policy, shipped_policy_path
from mission_planner.policy_protocol import DecidedBy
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
    assert body['top_actions'] == [] and body['plan'] is None


def test_a_route_peer_reports_its_plan():
    core = ready_core()
    core.set_policy(3, make_peer('auction_ls'), DecidedBy.AUCTION_LS)
    body = explain(AGENTS, core.decide(0.0))
    assert body['policy'] == 'auction_ls' and set(body['plan']) == set(AGENTS)
    planned = sorted(j for route in body['plan'].values() for j in route)
    assert planned == [0, 1, 2]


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
    assert top[0]['alloc'] == d.alloc.tolist()
    assert [t['q'] for t in top] == sorted((t['q'] for t in top), reverse=True)
