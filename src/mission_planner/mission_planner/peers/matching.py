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
from mission_planner.policy.protocol import DecisionInputs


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

    def alternatives(self, inputs: DecisionInputs, alloc) -> tuple:
        """Return ``('total_cost', [(alloc, total), ...])``: :func:`matching_top_actions`."""
        return 'total_cost', matching_top_actions(inputs, alloc)


def _total(costs, alloc) -> float:
    return float(sum(costs[i][j] for i, j in enumerate(alloc) if j >= 0))


def matching_top_actions(inputs, alloc, k: int = 3) -> list:
    """Return the matching peer's best assignment and the runners-up, with total costs.

    ``[(alloc tuple, total cost), ...]``: ``alloc`` (the peer's own, on ``inputs``) first, then
    the best assignments without one of its pairs each (the second best is among them), those
    that idle fewer agents first, then by total: one small matching per allocated agent, on the
    peer's own terms (:func:`hungarian_allocation`: forbidden pairs last).
    """
    rows = inputs.costs.tolist()
    best = tuple(np.asarray(alloc).tolist())
    agents = (np.arange(len(rows)) if inputs.available is None
              else np.flatnonzero(inputs.available))
    tasks = np.flatnonzero(~inputs.done)
    sub = inputs.costs[np.ix_(agents, tasks)]
    finite = np.isfinite(sub)
    if not finite.any():
        return [(best, 0.0)]
    big = (float(sub[finite].max()) + 1.0) * (min(sub.shape) + 1)
    matrix = np.where(finite, sub, big)
    ok, agent_list, task_list = finite.tolist(), agents.tolist(), tasks.tolist()
    where_agent = {a: r for r, a in enumerate(agent_list)}
    where_task = {t: c for c, t in enumerate(task_list)}
    others = {}
    for i, j in enumerate(best):
        if j < 0 or i not in where_agent or j not in where_task:
            continue
        r, c = where_agent[i], where_task[j]
        matrix[r, c] = big  # the pair excluded for this one, then restored
        picked_rows, picked_cols = linear_sum_assignment(matrix)
        matrix[r, c] = sub[r, c]
        other = [-1] * len(best)
        for pr, pc in zip(picked_rows.tolist(), picked_cols.tolist()):
            if ok[pr][pc] and (pr, pc) != (r, c):
                other[agent_list[pr]] = task_list[pc]
        other = tuple(other)
        others.setdefault(other, (-sum(t >= 0 for t in other), _total(rows, other)))
    ranked = sorted(others, key=others.get)[:max(k - 1, 0)]
    return [(best, _total(rows, best))] + [(a, others[a][1]) for a in ranked]
