# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Hungarian matching every step: the minimum total cost assignment, one task per agent.

Memoryless like greedy: at each decision the available agents and the open tasks are matched so
that as many agents as possible get a task they may do (a forbidden pair is never used), and
among those matchings the total cost is smallest. Agents beyond the tasks stay idle. Solved by
``scipy.optimize.linear_sum_assignment``.
"""

import numpy as np
from scipy.optimize import linear_sum_assignment

from mission_planner.policy.greedy import CostFunctionPolicy


def hungarian_allocation(costs, done, available=None) -> np.ndarray:
    """Min total cost matching of the available agents to the open tasks (-1: no task)."""
    costs = np.asarray(costs, dtype=float)
    n, _ = costs.shape
    alloc = np.full(n, -1, dtype=np.int64)
    agents = np.arange(n) if available is None else np.flatnonzero(np.asarray(available, bool))
    tasks = np.flatnonzero(~np.asarray(done, dtype=bool))
    if not agents.size or not tasks.size:
        return alloc
    sub = costs[np.ix_(agents, tasks)]
    finite = np.isfinite(sub)
    if not finite.any():
        return alloc
    # Larger than any matching's total of allowed pairs: the fewest forbidden pairs come first,
    # and those are then dropped.
    big = (float(sub[finite].max()) + 1.0) * (min(sub.shape) + 1)
    rows, cols = linear_sum_assignment(np.where(finite, sub, big))
    keep = finite[rows, cols]
    alloc[agents[rows[keep]]] = tasks[cols[keep]]
    return alloc


class HungarianPolicy(CostFunctionPolicy):
    """:func:`hungarian_allocation` at every decision (no memory, no scene)."""

    name = 'hungarian'
    allocate = staticmethod(hungarian_allocation)
