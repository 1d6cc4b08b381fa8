"""Allocation policies: greedy (the paper's baseline), learned (Q-table) and the exact optimum.

Every policy maps the live reduced inputs to the next joint allocation::

    decide(alloc, costs, done, available=None) -> next alloc

``alloc`` is ``(n,)`` int (-1 = none), ``costs`` ``(n, m)`` float (``inf`` = forbidden pair),
``done`` ``(m,)`` bool, ``available`` ``(n,)`` bool (agents with fresh odometry). A policy never
allocates two agents to one task, a done task, a forbidden pair or an unavailable agent.
"""

import math

import numpy as np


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


class GreedyPolicy:
    """The paper's hand-coded baseline."""

    name = 'greedy'

    def decide(self, alloc, costs, done, available=None) -> np.ndarray:
        return greedy_allocation(costs, done, available)
