# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The decision bar of a fleet size x task count, and the fleet planner keeping to a budget."""

import math

import pytest

from mission_planner.fleet.budget import (
    COST_RATE,
    decision_bar_s,
    DecisionBudget,
    EDIT_SHARE,
    fleet_budget_s,
    fleet_deadlines_s,
    moving_average,
    PLAN_MARGIN_S,
    PLAN_SHARE,
)
from mission_planner.fleet.policy import make_fleet_policy
from peer_cases import paper_episode, run_with_scene


def test_the_bar_goes_through_the_two_given_points_and_is_clamped():
    assert decision_bar_s(10) == pytest.approx(2e-3)
    assert decision_bar_s(30) == pytest.approx(10e-3)
    assert decision_bar_s(16) == pytest.approx(4.4e-3)
    assert decision_bar_s(2) == pytest.approx(2e-3)
    assert decision_bar_s(50) == pytest.approx(10e-3)
    assert fleet_budget_s(8, 16) == pytest.approx(decision_bar_s(16))
    assert fleet_budget_s(2, 16) == fleet_budget_s(10, 16)


def test_fleet_does_auction_ls_work_past_its_edits_and_always_leaves_a_margin():
    for tasks in (2, 8, 10, 16, 20, 30, 50):
        bar = decision_bar_s(tasks)
        plan_s, edit_s = fleet_deadlines_s(bar)
        assert edit_s <= plan_s <= bar - PLAN_MARGIN_S + 1e-12
        assert plan_s == pytest.approx(min(PLAN_SHARE * bar, bar - PLAN_MARGIN_S))
        assert edit_s == pytest.approx(min(EDIT_SHARE * bar, plan_s))
    # At 16 tasks the plans may run past the edits' deadline; at the 2 ms floor they share it.
    plan_s, edit_s = fleet_deadlines_s(decision_bar_s(16))
    assert plan_s > edit_s
    assert fleet_deadlines_s(decision_bar_s(8))[0] == pytest.approx(2e-3 - PLAN_MARGIN_S)


def test_out_of_time_the_fleet_planner_follows_its_continuation_and_edits_nothing():
    # A budget of 0: the first decision makes one fresh plan (without local search), every
    # later one only continues it; no plan edit is tried. Without a budget it searches.
    for budget, searches in ((0.0, False), (None, True)):
        policy = make_fleet_policy(budget_s=budget)
        for episode in range(3):
            mission, rng = paper_episode(12, episode, 5, 10)
            policy.reset()
            run_with_scene(policy, mission, rng)
            assert policy.plan is not None
        assert (policy.tried > 0) == searches
        if not searches:
            assert policy.replans == 3 and policy.decisions > 3


def test_work_starts_only_when_what_it_took_lately_still_fits():
    budget = DecisionBudget(3600.0)
    assert budget.in_time() and budget.affords(1.0) and not budget.affords(7200.0)
    # Unknown length: only in the first half of the budget.
    assert budget.affords(math.nan)
    late = DecisionBudget(0.0)
    assert not late.in_time() and not late.affords(math.nan) and not late.affords(0.0)
    assert moving_average(math.nan, 2.0) == 2.0
    assert moving_average(2.0, 6.0) == pytest.approx(2.0 + COST_RATE * 4.0)
