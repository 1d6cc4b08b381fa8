# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Greedy allocation, the paper's baseline: the closest open pair first, every step.

:class:`GreedyPolicy` implements :class:`~.protocol.Policy` and :class:`~.protocol.BatchPolicy`;
:class:`CostFunctionPolicy` is the base of a policy that is a function of the costs alone.
"""

import math

import numpy as np

from mission_planner.policy.protocol import DecisionInputs, NO_TRACE, PolicyBase


def greedy_allocation(costs, done, available=None) -> np.ndarray:
    """Closest agent to closest task, repeatedly, with no dual allocation (ties: lowest index).

    Memoryless, as in the paper: recomputed from the current costs at every decision.
    """
    costs = np.asarray(costs, dtype=float)
    n, m = costs.shape
    alloc = np.full(n, -1, dtype=np.int64)
    free_agents = [i for i in range(n) if available is None or available[i]]
    open_tasks = [j for j in range(m) if not done[j]]
    pairs = sorted((costs[i, j], i, j) for i in free_agents for j in open_tasks
                   if math.isfinite(costs[i, j]))
    used_agents, used_tasks = set(), set()
    for _, i, j in pairs:
        if i in used_agents or j in used_tasks:
            continue
        alloc[i] = j
        used_agents.add(i)
        used_tasks.add(j)
        if len(used_agents) == len(free_agents) or len(used_tasks) == len(open_tasks):
            break
    return alloc


_INF = math.inf


def greedy_allocation_batch(costs, done) -> np.ndarray:
    """:func:`greedy_allocation` for a batch ``(B, n, m)`` (same result, same ties)."""
    costs = np.asarray(costs, dtype=float)
    b, n, m = costs.shape
    alloc = np.full((b, n), -1, dtype=np.int64)
    c = np.where(np.asarray(done, dtype=bool)[:, None, :], np.inf, costs).reshape(b, -1)
    rows = np.arange(b)
    for _ in range(min(n, m)):
        # argmin over the flattened (agent, task) pairs: lowest agent, then task, on ties,
        # like sorting (cost, agent, task) tuples.
        k = c.argmin(-1)
        ok = np.isfinite(c[rows, k])
        i, j = np.divmod(k, m)
        alloc[rows[ok], i[ok]] = j[ok]
        c = c.reshape(b, n, m)
        c[rows[ok], i[ok], :] = np.inf
        c[rows[ok], :, j[ok]] = np.inf
        c = c.reshape(b, -1)
    return alloc


class CostFunctionPolicy(PolicyBase):
    """A policy that is a function of the live costs alone (no states, no memory).

    Subclasses set ``name`` and ``allocate(costs, done, available) -> (n,) allocation``.
    """

    encoding = 'none'
    enc = None

    def __init__(self):
        self.last = NO_TRACE
        self.decisions = 0
        self.fallbacks = 0

    def decide(self, inputs: DecisionInputs) -> np.ndarray:
        self.decisions += 1
        return self.allocate(inputs.costs, inputs.done, inputs.available)

    def preview(self, inputs: DecisionInputs) -> np.ndarray:
        return self.allocate(inputs.costs, inputs.done, inputs.available)


class GreedyPolicy(CostFunctionPolicy):
    """The paper's hand-coded baseline."""

    name = 'greedy'
    allocate = staticmethod(greedy_allocation)

    def decide_batch(self, alloc, costs, done):
        """``(B, n)`` allocations and ``(B,)`` fallback flags (all False) for a batch."""
        self.decisions += len(costs)
        return greedy_allocation_batch(costs, done), np.zeros(len(costs), dtype=bool)
