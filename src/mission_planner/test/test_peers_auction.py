# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The auction peers: the route model, the commit rule, local search, online tasks."""

import hashlib
import itertools
import json

import numpy as np
import pytest

from mission_planner.experiments.scale import run_cell
from mission_planner.peers.auction import AuctionPolicy
from mission_planner.peers.local_search import _others, improve, two_opt
from mission_planner.peers.routes import (
    auction_plan,
    best_insertion,
    leg_steps,
    plan_key,
    route_problem,
    route_time,
)
from mission_planner.policy.protocol import DecisionInputs, Scene
from peer_cases import (
    check_allocation,
    decide_across_changing_inputs,
    paper_episode,
    random_decision,
    random_problem,
    run_with_scene,
)


def test_legs_count_the_simulators_steps():
    # 0.185 per step: 0.37 is exactly two steps, 0.3701 three; arriving takes at least one.
    assert leg_steps(np.array([0.37, 0.3701, 0.0, 0.1]), 0.185).tolist() == [2, 3, 1, 1]
    assert leg_steps(0.5, 0.185, radius=0.2).tolist() == 2
    assert leg_steps(0.1, 0.185, dwell_left=3.0).tolist() == 3


def test_best_insertion_is_the_cheapest_position():
    rng = np.random.default_rng(1)
    for _ in range(50):
        problem, _ = random_problem(rng, 1, 6, p_done=0.0, p_forbidden=0.0, p_unavailable=0.0)
        route = [0, 1, 2, 3, 4]
        base = route_time(problem, 0, route)
        added, where = best_insertion(problem, 0, route, 5)
        trials = [route_time(problem, 0, route[:p] + [5] + route[p:]) - base for p in range(6)]
        assert added == min(trials) and where == trials.index(min(trials))


def test_auction_plans_cover_every_allowed_task_once():
    rng = np.random.default_rng(2)
    for _ in range(100):
        n, m = int(rng.integers(1, 6)), int(rng.integers(1, 12))
        problem, _ = random_problem(rng, n, m)
        routes, times = auction_plan(problem)
        planned = [j for r in routes for j in r]
        assert len(planned) == len(set(planned))
        doable = {j for j in range(problem.n_tasks)
                  if any(problem.start[i][j] < np.inf for i in range(n) if problem.planning[i])}
        assert set(planned) == doable
        for i, route in enumerate(routes):
            assert not route or problem.planning[i]
            assert times[i] == route_time(problem, i, route)


def test_local_search_never_worsens_a_plan_and_keeps_its_tasks():
    rng = np.random.default_rng(4)
    improved = 0
    for _ in range(100):
        n, m = int(rng.integers(2, 6)), int(rng.integers(2, 16))
        problem, _ = random_problem(rng, n, m, p_done=0.0)
        routes, times = auction_plan(problem)
        before, tasks = plan_key(times), sorted(j for r in routes for j in r)
        improved += improve(problem, routes, times) > 0
        assert plan_key(times) <= before
        assert times == [route_time(problem, i, r) for i, r in enumerate(routes)]
        assert sorted(j for r in routes for j in r) == tasks
    assert improved > 0


def test_local_search_out_of_time_mid_round_makes_the_best_move_so_far_and_ends():
    # in_time turns False after its first few answers: the search asks no more and makes at
    # most the one move it had found (a round is not finished past the deadline).
    rng = np.random.default_rng(7)
    stopped_mid_round = 0
    for _ in range(60):
        problem, _ = random_problem(rng, 3, 14, p_done=0.0, p_forbidden=0.0, p_unavailable=0.0)
        routes, times = auction_plan(problem)
        before, tasks = plan_key(times), sorted(j for r in routes for j in r)
        answers = []

        def in_time(answers=answers, agents=problem.n_agents):
            answers.append(len(answers) < agents + 3)
            return answers[-1]

        moves = improve(problem, routes, times, in_time=in_time)
        assert plan_key(times) <= before
        assert times == [route_time(problem, i, r) for i, r in enumerate(routes)]
        assert sorted(j for r in routes for j in r) == tasks
        if False in answers:        # else the search ended on its own first
            assert answers.count(False) == 1 and answers[-1] is False and moves <= 1
            stopped_mid_round += moves == 1
    assert stopped_mid_round > 0


def test_two_opt_finds_the_best_order_of_a_short_route():
    rng = np.random.default_rng(5)
    for _ in range(30):
        problem, _ = random_problem(rng, 1, 5, p_done=0.0, p_forbidden=0.0, p_unavailable=0.0)
        route = [0, 1, 2, 3, 4]
        steps = two_opt(problem, 0, route, route_time(problem, 0, route))
        assert steps == route_time(problem, 0, route)
        best = min(route_time(problem, 0, list(p)) for p in itertools.permutations(range(5)))
        assert steps <= best + 2     # 2-opt is a local optimum, close on five tasks


def test_others_are_the_top_route_and_its_count_without_a_and_b():
    rng = np.random.default_rng(6)
    for _ in range(300):
        n = int(rng.integers(1, 7))
        times = rng.integers(0, 4, n).astype(float).tolist()
        agents = sorted(rng.choice(n, int(rng.integers(1, n + 1)), replace=False).tolist())
        a = agents[int(rng.integers(len(agents)))]
        out = _others(times, agents, a)
        for b in agents:
            rest = [times[i] for i in agents if i not in (a, b)]
            top = max(rest, default=0.0)
            assert out[b] == (top, rest.count(top) if rest else 0)


def test_route_core_plans_are_pinned():
    # The auctions and the local search are tuned for speed: they must still make exactly the
    # plans they made before (digest of the plans of commit d5966cc).
    rng = np.random.default_rng(2031)
    digest = hashlib.sha256()
    for _ in range(60):
        n, m = int(rng.integers(2, 9)), int(rng.integers(4, 31))
        _, costs, done, available, scene = random_decision(rng, n, m)
        problem = route_problem(costs, done, available, scene)
        for order in ('regret', 'cheapest'):
            routes, times = auction_plan(problem, order)
            digest.update(json.dumps([routes, times]).encode())
            improve(problem, routes, times)
            digest.update(json.dumps([routes, times]).encode())
    assert digest.hexdigest()[:16] == '03f20402b2a9d401'


@pytest.mark.parametrize('local_search', [False, True])
def test_auction_decides_validly_across_changing_inputs(local_search):
    decide_across_changing_inputs(AuctionPolicy(local_search=local_search), 40, 0.05)


def test_commit_rule_never_increases_the_plan_makespan():
    spans = []
    record = lambda policy: spans[-1].append(policy.plan_key[0])  # noqa: E731
    stalled = {True: 0, False: 0}
    overran = {True: 0, False: 0}
    for commit in (True, False):
        for e in range(25):
            spans.append([])
            steps = run_with_scene(AuctionPolicy(commit=commit), *paper_episode(9, e, 3, 16),
                                   on_step=record)
            # Nothing changes but the agents' progress: each step takes one off the plan.
            stalled[commit] += any(b > a - 1 for a, b in zip(spans[-1], spans[-1][1:]))
            overran[commit] += steps > spans[-1][0]
    assert stalled[True] == 0 and overran[True] == 0
    # Re-planning from scratch every step is not monotone: the test fails without the rule.
    assert stalled[False] > 0 and overran[False] > 0


def test_auction_ls_is_no_worse_than_auction_on_paired_episodes():
    auction = run_cell('auction', 3, 8, 80, 17)
    with_ls = run_cell('auction_ls', 3, 8, 80, 17)
    assert with_ls.steps.mean() <= auction.steps.mean()
    assert not auction.livelock.any() and not with_ls.livelock.any()
    assert auction.dual == with_ls.dual == 0


def test_online_tasks_join_the_remembered_plan():
    rng = np.random.default_rng(8)
    _, costs, done, _, scene = random_decision(rng, 3, 5, p_done=0.0, p_forbidden=0.0)
    policy = AuctionPolicy(local_search=True)
    policy.decide(DecisionInputs(None, costs, done, None, scene))
    first = policy.plan
    xy = np.vstack([scene.task_xy, [[0.5, 0.5]]])
    more = Scene(scene.agent_xy, xy, scene.step)
    costs2 = np.hstack([costs, np.sqrt(((scene.agent_xy - 0.5) ** 2).sum(-1))[:, None]])
    out = policy.decide(DecisionInputs(None, costs2, np.zeros(6, bool), None, more))
    check_allocation(out, costs2, np.zeros(6, bool))
    assert sorted(j for r in policy.plan for j in r) == list(range(6))
    assert sorted(j for r in first for j in r) == list(range(5))
    # Tasks moved: another mission, the old plan is dropped (no stale continuation).
    moved = Scene(scene.agent_xy, scene.task_xy[::-1], scene.step)
    policy.decide(DecisionInputs(None, costs, done, None, moved))
    assert policy.replanned


def test_unavailable_agents_hand_their_route_over():
    rng = np.random.default_rng(12)
    _, costs, done, _, scene = random_decision(rng, 3, 6, p_done=0.0, p_forbidden=0.0)
    policy = AuctionPolicy()
    policy.decide(DecisionInputs(None, costs, done, None, scene))
    busy = max(range(3), key=lambda i: len(policy.plan[i]))
    available = np.ones(3, bool)
    available[busy] = False
    out = policy.decide(DecisionInputs(None, costs, done, available, scene))
    check_allocation(out, costs, done, available)
    assert policy.plan[busy] == () and sorted(j for r in policy.plan for j in r) == list(range(6))
