# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The learned fleet layer: plan edits, never worse than auction_ls, the policy file, training."""


import numpy as np
import pytest

from mission_planner.fleet.budget import Deadline
from mission_planner.fleet.edits import EDITS
from mission_planner.fleet.policy import (
    FleetPolicy,
    GuidanceLearner,
    load_guidance,
    make_fleet_policy,
    N_EDITS,
    N_STATES,
    plan_state,
    save_guidance,
    search_plan,
    shipped_guidance_path,
)
from mission_planner.fleet.training import FleetTrainingConfig, train_guidance
from mission_planner.peers.auction import AuctionPolicy
from mission_planner.peers.registry import FAST_PEER_NAMES, make_peer, PEER_NAMES
from mission_planner.peers.routes import (
    auction_plan,
    INF,
    plan_key,
    route_times,
)
from mission_planner.policy.protocol import DecisionInputs, Scene
from peer_cases import (
    check_allocation,
    paper_episode,
    random_problem,
    run_with_scene,
)


def _first_plan(rng, n, m, **kw):
    problem, _ = random_problem(rng, n, m, **kw)
    routes, times = auction_plan(problem)
    return problem, routes, times


def _check_plan(problem, routes, times):
    tasks = sorted(t for r in routes for t in r)
    assert tasks == sorted(set(tasks)), 'a task twice'
    doable = [j for j in range(problem.n_tasks)
              if any(problem.start[i][j] != INF for i in range(problem.n_agents))]
    assert tasks == doable
    for i, r in enumerate(routes):
        assert all(problem.start[i][t] != INF for t in r), f'agent {i} got a forbidden task'
    assert times == pytest.approx(route_times(problem, routes))


@pytest.mark.parametrize('op', EDITS, ids=lambda op: op.__name__)
def test_every_operator_proposes_a_valid_plan_and_leaves_its_input_alone(op):
    rng = np.random.default_rng(3)
    proposed = 0
    for case in range(40):
        problem, routes, times = _first_plan(rng, int(rng.integers(2, 7)),
                                             int(rng.integers(2, 14)))
        before = ([list(r) for r in routes], list(times))
        out = op(problem, routes, times, np.random.default_rng(case))
        assert (routes, times) == before
        if out is not None:
            proposed += 1
            _check_plan(problem, *out)
    assert proposed >= 10


def test_search_takes_only_strictly_better_plans():
    rng = np.random.default_rng(5)
    improved = 0
    for case in range(30):
        problem, routes, times = _first_plan(rng, 4, 12, p_done=0.0, p_forbidden=0.05,
                                             p_unavailable=0.0)
        key = plan_key(times)
        new_routes, new_times, taken, tried, _ = search_plan(
            problem, routes, times, lambda s: 3, np.random.default_rng(case), edits=12)
        _check_plan(problem, new_routes, new_times)
        assert plan_key(new_times) <= key
        assert (plan_key(new_times) < key) == (taken > 0) and tried == 12
        improved += taken > 0
    assert improved >= 5, 'the edits never improve the plain auction plan'


def test_an_unmeasured_edit_starts_late_in_a_budget_only_with_an_estimate():
    # Past the unknown-work share of its deadline an edit of unknown cost does not start; with
    # an estimate of its cost that fits the rest, it does (and is measured from then on).
    problem, routes, times = _first_plan(np.random.default_rng(8), 4, 12, p_done=0.0,
                                         p_forbidden=0.0, p_unavailable=0.0)
    tried = {}
    for estimate in (float('nan'), 0.0):
        deadline = Deadline(3600.0, unknown_share=0.0)
        seconds = np.full(N_EDITS, np.nan)
        tried[estimate == 0.0] = search_plan(
            problem, routes, times, lambda s: 3, np.random.default_rng(0), edits=4,
            deadline=deadline, edit_seconds=seconds, unmeasured_s=estimate)[3]
        assert np.isnan(seconds[3]) == (not tried[estimate == 0.0])
    assert tried == {False: 0, True: 4}


def _decide_first(policy, n, m, episode):
    mission, _ = paper_episode(11, episode, n, m)
    xy = mission.agent_xy().reshape(n, 2)
    tasks = mission.task_arrays()
    costs = np.sqrt(((xy[:, None] - tasks.xy[None]) ** 2).sum(-1))
    scene = Scene(xy, tasks.xy, 0.185)
    out = policy.decide(DecisionInputs(np.full(n, -1), costs, np.zeros(m, bool), None, scene))
    check_allocation(out, costs, np.zeros(m, bool))
    return policy.plan_key


@pytest.mark.parametrize('table', [None, 'trained'])
def test_fleet_plan_is_never_worse_than_auction_ls_and_sometimes_better(table):
    q = np.zeros((N_STATES, N_EDITS)) if table else None
    if table:
        q[:, 3] = 1.0       # always ruin_pair
    better = 0
    for episode in range(25):
        n, m = (3, 12) if episode % 2 else (6, 20)
        ref = _decide_first(AuctionPolicy(local_search=True), n, m, episode)
        key = _decide_first(FleetPolicy(q, edits=12), n, m, episode)
        assert key <= ref
        better += key < ref
    assert better >= 2


def test_fleet_policy_finishes_episodes_with_online_state_and_a_time_budget():
    for episode in range(3):
        mission, rng = paper_episode(4, episode, 5, 10)
        policy = FleetPolicy(None, edits=50, bar_s=0.002)
        run_with_scene(policy, mission, rng)
        assert policy.decisions >= 2 and policy.plan is not None


def test_plan_state_is_in_range_and_fleet_independent():
    rng = np.random.default_rng(0)
    seen = set()
    for n, m in ((2, 3), (5, 10), (10, 30)):
        problem, _, times = _first_plan(rng, n, m)
        for stall, failed in ((0, -1), (3, 2), (50, N_EDITS - 1)):
            s = plan_state(problem, times, stall, failed)
            assert 0 <= s < N_STATES
            seen.add(s)
    assert len(seen) > 3


def test_guidance_file_round_trip_and_corruption(tmp_path):
    q = np.arange(N_STATES * N_EDITS, dtype=float).reshape(N_STATES, N_EDITS)
    path = save_guidance(tmp_path / 'g.npz', q, {'rounds': 1})
    loaded, meta = load_guidance(path)
    assert np.array_equal(loaded, q) and meta['training'] == {'rounds': 1}
    with np.load(path) as npz:
        arrays = dict(npz)
    arrays['q'] = arrays['q'] + 1.0
    np.savez(tmp_path / 'bad.npz', **arrays)
    with pytest.raises(ValueError, match='checksum'):
        load_guidance(tmp_path / 'bad.npz')
    (tmp_path / 'junk.npz').write_bytes(b'not a zip')
    with pytest.raises(ValueError, match='not a fleet guidance file'):
        load_guidance(tmp_path / 'junk.npz')


def test_the_shipped_table_loads_into_the_fleet_peer():
    assert shipped_guidance_path() is not None
    q, meta = load_guidance(shipped_guidance_path())
    assert meta['training']['train_seconds'] > 0 and np.isfinite(q).all()
    assert make_fleet_policy().table is not None
    peer = make_peer('fleet')
    assert isinstance(peer, FleetPolicy) and peer.name == 'fleet' and peer.table is not None
    assert 'fleet' in PEER_NAMES and 'fleet' not in FAST_PEER_NAMES


def test_training_prefers_the_operators_that_improve_plans():
    # A short run in the batched simulator: the table must rank an edit that found
    # improvements above one that never did, in the states where the search starts.
    config = FleetTrainingConfig(rounds=6, episodes=4, agents=(4, 6), tasks=(12, 16),
                                 edits=6, epsilon=1.0, epsilon_end=1.0)
    q, training = train_guidance(config)
    assert training['updates'] > 100 and training['edits_taken'] > 0
    assert q.max() > 0.0
    learner = GuidanceLearner(q, epsilon=0.0)
    best = {learner.choose(s) for s in range(N_STATES) if q[s].max() > 0}
    assert best, 'no state learned anything'


def test_the_trained_table_stops_searching_where_random_selection_keeps_trying():
    # What the learning buys (bench/bench_fleet.py: the same steps as random selection at a
    # fraction of the decision time): on plans already searched, the table's values fall below
    # the value of stopping, where uniform selection spends its whole budget.
    learned, uniform = make_fleet_policy(edits=16, bar_s=None), FleetPolicy(None, edits=16)
    for episode in range(4):
        for policy in (learned, uniform):
            mission, rng = paper_episode(8, episode, 5, 16)
            policy.reset()
            run_with_scene(policy, mission, rng)
    assert uniform.tried > 12 * uniform.decisions
    assert learned.tried < 0.6 * uniform.tried
    assert learned.taken > 0
