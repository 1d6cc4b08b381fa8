# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""How long one live decision may take, and how the ``fleet`` planner shares that time.

:func:`decision_bar_s` is the bar of a mission's task count: linear in the task count through
the two points the project holds decisions to (2 ms at 10 tasks, 10 ms at 30), never below the
first nor above the second, since the route planners' work grows with the tasks on the routes
and hardly with the agents. A planner *fits* a cell when its decision time p99 is at most the
bar (``scale`` and ``bench/bench_scale.py`` say which peers fit).

:class:`DecisionBudget` is what one ``fleet`` decision asks: made at the decision's start from
the bar and the :class:`BudgetShares`, it holds two :class:`Deadline` s, one for the work of
``auction_ls`` (the continuation, the fresh plans and their local search) and an earlier one
for the plan edits. A decision ends once it is out of time, after at most one more local-search
move or plan edit, which the rest of the bar covers. Time is CPU time of the deciding thread
(:data:`BUDGET_CLOCK`): what a decision costs whatever else the machine runs.
"""

from dataclasses import dataclass
import math
import time

#: The bar at 10 and at 30 tasks (seconds), its floor and its cap.
BAR_AT_10_TASKS_S = 2e-3
BAR_AT_30_TASKS_S = 10e-3
#: The clock of a budget: CPU time of the deciding thread (the scale benchmark times decisions
#: on it too).
BUDGET_CLOCK = time.thread_time
#: Weight of the latest measurement in :func:`moving_average`.
COST_RATE = 0.25


def decision_bar_s(n_tasks: int) -> float:
    """Return the seconds one decision of a mission of ``n_tasks`` tasks may take."""
    slope = (BAR_AT_30_TASKS_S - BAR_AT_10_TASKS_S) / 20.0
    bar = BAR_AT_10_TASKS_S + slope * (n_tasks - 10)
    return min(max(bar, BAR_AT_10_TASKS_S), BAR_AT_30_TASKS_S)


@dataclass(frozen=True)
class BudgetShares:
    """How a ``fleet`` decision shares its bar.

    :ivar plan: share of the bar ``auction_ls``'s work may run to: nearly all of it, so that
        ``fleet`` does that work wherever ``auction_ls`` alone fits the bar.
    :ivar plan_margin_s: seconds always left for the last step past the plan deadline (about
        as long at the 2 ms floor as at 16 tasks).
    :ivar edits: share of the bar within which the plan edits start and end.
    :ivar unknown_work: share of a deadline after which work of unknown length does not start
        (a fresh plan that could not be polished in the rest would rarely beat the
        continuation).
    :ivar unmeasured_edit: what an edit not measured yet is taken to cost, as a share of what a
        fresh plan took (a ruin and recreate re-plans part of a plan); unknown, an edit could
        start only in the first ``unknown_work`` of its deadline, which the first decisions of
        a mission (the most tasks, the most to gain) spend on the plans.
    """

    plan: float = 0.85
    plan_margin_s: float = 0.5e-3
    edits: float = 0.75
    unknown_work: float = 0.5
    unmeasured_edit: float = 0.5


class Deadline:
    """A deadline ``seconds`` from ``start`` (default now) on :data:`BUDGET_CLOCK`.

    :param unknown_share: work of unknown length starts only before this share of it.
    """

    def __init__(self, seconds: float, unknown_share: float, start: float | None = None):
        now = BUDGET_CLOCK() if start is None else start
        self.deadline, self.unknown_by = now + seconds, now + unknown_share * seconds

    def in_time(self) -> bool:
        return BUDGET_CLOCK() < self.deadline

    def affords(self, seconds: float) -> bool:
        """Whether work of about ``seconds`` ends before the deadline (NaN: unknown length)."""
        if math.isnan(seconds):
            return BUDGET_CLOCK() < self.unknown_by
        return BUDGET_CLOCK() + seconds < self.deadline


class DecisionBudget:
    """The time one ``fleet`` decision of bar ``bar_s`` has, from now (see the module).

    :ivar plan: the :class:`Deadline` of ``auction_ls``'s work.
    :ivar edits: the :class:`Deadline` of the plan edits (never after :attr:`plan`).
    """

    def __init__(self, bar_s: float, shares: BudgetShares = BudgetShares()):
        self.shares = shares
        plan_s = min(shares.plan * bar_s, bar_s - shares.plan_margin_s)
        self.plan_s, self.edit_s = plan_s, min(shares.edits * bar_s, plan_s)
        start = BUDGET_CLOCK()
        self.plan = Deadline(self.plan_s, shares.unknown_work, start)
        self.edits = Deadline(self.edit_s, shares.unknown_work, start)

    def edit_estimate_s(self, fresh_plan_s: float) -> float:
        """Return what an edit not measured yet is taken to cost, from what a fresh plan took."""
        return self.shares.unmeasured_edit * fresh_plan_s


def moving_average(known: float, took: float) -> float:
    """Return what a piece of work takes, updated by ``took`` (``known`` NaN: not measured)."""
    return took if math.isnan(known) else known + COST_RATE * (took - known)
