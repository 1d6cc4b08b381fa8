# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The decision bar of a fleet size x task count, and the fleet planner keeping to a budget."""

import math

import pytest

from mission_planner.fleet.budget import (
    BudgetShares,
    COST_RATE,
    Deadline,
    decision_bar_s,
    DecisionBudget,
    moving_average,
)
from mission_planner.fleet.policy import make_fleet_policy
from peer_cases import paper_episode, run_with_scene


def test_the_bar_goes_through_the_two_given_points_and_is_clamped():
    assert decision_bar_s(10) == pytest.approx(2e-3)
    assert decision_bar_s(30) == pytest.approx(10e-3)
    assert decision_bar_s(16) == pytest.approx(4.4e-3)
    assert decision_bar_s(2) == pytest.approx(2e-3)
    assert decision_bar_s(50) == pytest.approx(10e-3)


def test_fleet_does_auction_ls_work_past_its_edits_and_always_leaves_a_margin():
    shares = BudgetShares()
    for tasks in (2, 8, 10, 16, 20, 30, 50):
        bar = decision_bar_s(tasks)
        budget = DecisionBudget(bar)
        plan_s, edit_s = budget.plan_s, budget.edit_s
        assert edit_s <= plan_s <= bar - shares.plan_margin_s + 1e-12
        assert plan_s == pytest.approx(min(shares.plan * bar, bar - shares.plan_margin_s))
        assert edit_s == pytest.approx(min(shares.edits * bar, plan_s))
        assert budget.edits.deadline <= budget.plan.deadline
    # At 16 tasks the plans may run past the edits' deadline; at the 2 ms floor they share it.
    at_16 = DecisionBudget(decision_bar_s(16))
    assert at_16.plan_s > at_16.edit_s
    assert DecisionBudget(decision_bar_s(8)).plan_s == pytest.approx(2e-3 - shares.plan_margin_s)
    assert DecisionBudget(1.0).edit_estimate_s(2.0) == pytest.approx(shares.unmeasured_edit * 2)


def test_out_of_time_the_fleet_planner_follows_its_continuation_and_edits_nothing():
    # A budget of 0: the first decision makes one fresh plan (without local search), every
    # later one only continues it; no plan edit is tried. Without a budget it searches.
    for budget, searches in ((0.0, False), (None, True)):
        policy = make_fleet_policy(bar_s=budget)
        for episode in range(3):
            mission, rng = paper_episode(12, episode, 5, 10)
            policy.reset()
            run_with_scene(policy, mission, rng)
            assert policy.plan is not None
        assert (policy.tried > 0) == searches
        if not searches:
            assert policy.replans == 3 and policy.decisions > 3


def test_work_starts_only_when_what_it_took_lately_still_fits():
    deadline = Deadline(3600.0, 0.5)
    assert deadline.in_time() and deadline.affords(1.0) and not deadline.affords(7200.0)
    # Unknown length: only in the first half of the deadline.
    assert deadline.affords(math.nan)
    assert not Deadline(3600.0, 0.0).affords(math.nan)
    late = Deadline(0.0, 0.5)
    assert not late.in_time() and not late.affords(math.nan) and not late.affords(0.0)
    assert moving_average(math.nan, 2.0) == 2.0
    assert moving_average(2.0, 6.0) == pytest.approx(2.0 + COST_RATE * 4.0)
