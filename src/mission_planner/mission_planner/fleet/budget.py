# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""How long one live decision may take: the decision bar of a mission's task count.

The bar goes linearly through the two points the project holds decisions to (2 ms at 5 x 10,
10 ms at 10 x 30) in the task count, never below 2 ms nor above 10 ms: the route planners' work
grows with the tasks on the routes and hardly with the agents (``auction_ls`` p99 at 30 tasks
is 6.8-9.6 ms for 2 to 10 agents, ``bench/bench_fleet.py``). A planner *fits* a cell when its
decision time p99 is at most the bar (``scale`` and ``bench/bench_scale.py`` say which peers
fit). The ``fleet`` planner keeps its decisions to the bar (:func:`fleet_budget_s`): the work
of ``auction_ls`` (the continuation, the fresh plans and their local search) runs to
:data:`PLAN_SHARE` of it (at most the bar less :data:`PLAN_MARGIN_S`), so that ``fleet`` does
all of it nearly wherever ``auction_ls`` fits the bar, and its plan edits start and end within
:data:`EDIT_SHARE` (:func:`fleet_deadlines_s`); a decision ends once it is out of time, after
at most one more local-search move or plan edit, which the rest of the bar covers.
"""

import math
import time

#: The bar at 10 and at 30 tasks (seconds), its floor and its cap.
BAR_AT_10_TASKS_S = 2e-3
BAR_AT_30_TASKS_S = 10e-3
#: Share of the bar the ``fleet`` planner's ``auction_ls`` work may run to (the rest covers the
#: last step past it). At 0.75 with the edits, two processes on the two cores made ``fleet``
#: cut that work short at 16 tasks and lose to ``auction_ls`` (2 x 16, seed 3031: +0.033 +-
#: 0.024 steps; -0.017 +- 0.015 at 0.85).
PLAN_SHARE = 0.85
#: Seconds of the bar always left for the last step past the deadline: it is about as long at
#: the 2 ms floor as at 16 tasks (at 0.85 of 2 ms, 8 x 8 took 2.03 ms at p99).
PLAN_MARGIN_S = 0.5e-3
#: Share of the bar within which ``fleet``'s plan edits start and end.
EDIT_SHARE = 0.75
#: The clock of a budget: CPU time of the deciding thread (what a decision costs whatever else
#: the machine runs; the scale benchmark times decisions on it too).
BUDGET_CLOCK = time.thread_time
#: Share of a budget after which no fresh plan starts (one that could not be polished in the
#: rest would rarely beat the continuation).
REPLAN_SHARE = 0.5
#: Weight of the latest measurement in :func:`moving_average`.
COST_RATE = 0.25


def decision_bar_s(n_tasks: int) -> float:
    """Return the seconds one decision of a mission of ``n_tasks`` tasks may take."""
    slope = (BAR_AT_30_TASKS_S - BAR_AT_10_TASKS_S) / 20.0
    bar = BAR_AT_10_TASKS_S + slope * (n_tasks - 10)
    return min(max(bar, BAR_AT_10_TASKS_S), BAR_AT_30_TASKS_S)


def fleet_budget_s(n_agents: int, n_tasks: int) -> float:
    """Return the seconds the ``fleet`` planner keeps one decision to: the bar (any fleet)."""
    return decision_bar_s(n_tasks)


def fleet_deadlines_s(bar_s: float) -> tuple[float, float]:
    """Return the seconds of a ``fleet`` decision's ``auction_ls`` work and of its edits."""
    plan_s = min(PLAN_SHARE * bar_s, bar_s - PLAN_MARGIN_S)
    return plan_s, min(EDIT_SHARE * bar_s, plan_s)


class DecisionBudget:
    """The time one decision has (on :data:`BUDGET_CLOCK`), from its start.

    :param seconds: the whole decision's; no fresh plan starts after :data:`REPLAN_SHARE` of it.
    """

    def __init__(self, seconds: float):
        now = BUDGET_CLOCK()
        self.deadline, self.replan_by = now + seconds, now + REPLAN_SHARE * seconds

    def in_time(self) -> bool:
        return BUDGET_CLOCK() < self.deadline

    def in_time_to_replan(self) -> bool:
        return BUDGET_CLOCK() < self.replan_by

    def affords(self, seconds: float) -> bool:
        """Whether work of about ``seconds`` ends before the deadline.

        Work of unknown length (NaN) starts only before :data:`REPLAN_SHARE` of the budget.
        """
        if math.isnan(seconds):
            return self.in_time_to_replan()
        return BUDGET_CLOCK() + seconds < self.deadline


def moving_average(known: float, took: float) -> float:
    """Return what a piece of work takes, updated by ``took`` (``known`` NaN: not measured)."""
    return took if math.isnan(known) else known + COST_RATE * (took - known)
