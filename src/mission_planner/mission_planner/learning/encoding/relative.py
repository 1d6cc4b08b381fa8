# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The relative encoding: per open task, the nearest agent, its lead and the agents' ranks."""

import math

import numpy as np

from mission_planner.learning.encoding.base import Encoding


def _bin(value, thresholds):
    """Index of the first threshold >= value (len(thresholds) if none): plain Python."""
    for k, thr in enumerate(thresholds):
        if value <= thr:
            return k
    return len(thresholds)


class RelativeEncoding(Encoding):
    """Who should take which task: nearest agent, its lead, every agent's rank of the task.

    Per open task: the nearest agent and by how much (relative levels) and every agent's
    distance rank of the task; tasks in order of agent 0's advantage.

    For two agents A, B and task costs ``a_j, b_j`` the tasks are sorted by ``a_j - b_j`` (most
    A-ish first: the order along which the optimum splits the tasks between the agents); each
    task's digit holds the nearest agent, whether it is nearer by more than ``margins``, and the
    task's rank among A's and among B's open tasks. The state keeps what greedy uses (every
    agent's nearest task and who is nearest to it) plus the contest information greedy
    ignores: how clear-cut each task's owner is and how the two agents' preferences interleave.
    In general the sort key is ``c_0j - min_{i>0} c_ij``.

    :param margins: bin edges of the lead of the nearest agent over the second nearest.
    """

    name = 'relative'
    canonical = True
    DEFAULT_MARGINS = (0.185,)

    def __init__(self, n_agents, n_tasks, margins=DEFAULT_MARGINS):
        super().__init__(n_agents, n_tasks)
        self.margins = tuple(float(t) for t in margins)
        n, m = self.n_agents, self.n_tasks
        self.n_margin_bins = len(self.margins) + 1 if n > 1 else 1
        self.rank_radix = m ** n
        self.radix = 1 + n * self.n_margin_bins * self.rank_radix
        self.n_states = self.radix ** m
        if self.n_states >= 2 ** 62:
            raise ValueError(f'relative encoding of {n} x {m} does not fit int64')
        self._weights = self.radix ** np.arange(m - 1, -1, -1, dtype=np.int64)
        self._margins = np.array(self.margins)

    def params(self):
        return {'margins': list(self.margins)}

    def encode_batch(self, alloc, costs, done):
        costs = np.asarray(costs, dtype=float)
        done = np.asarray(done, dtype=bool)
        b, n, m = costs.shape
        idx = np.arange(m)
        # rank[b, i, j]: open tasks before j for agent i (ties by index).
        ci, ck = costs[:, :, :, None], costs[:, :, None, :]
        before = (ck < ci) | ((ck == ci) & (idx[None, :] < idx[:, None]))
        rank = (before & ~done[:, None, None, :]).sum(-1)
        ranks = np.zeros((b, m), dtype=np.int64)
        for i in range(n):
            ranks = ranks * m + rank[:, i]
        nearest = np.argmin(costs, axis=1)
        if n > 1:
            ordered = np.sort(costs, axis=1)
            with np.errstate(invalid='ignore'):
                lead = ordered[:, 1] - ordered[:, 0]
            lead = np.where(np.isnan(lead), np.inf, lead)
            lead_bin = np.searchsorted(self._margins, lead, side='left')
            with np.errstate(invalid='ignore'):
                key = costs[:, 0] - costs[:, 1:].min(axis=1)
            key = np.where(np.isnan(key), 0.0, key)
        else:
            lead_bin = np.zeros((b, m), dtype=np.int64)
            key = costs[:, 0]
        digit = 1 + (nearest * self.n_margin_bins + lead_bin) * self.rank_radix + ranks
        digit = np.where(done, 0, digit)
        # Open tasks by key, then done tasks; ties by index (lexsort is stable).
        perm = np.lexsort((np.where(done, 0.0, key), done), axis=-1)
        code = np.take_along_axis(digit, perm, -1) @ self._weights
        return code, perm

    def encode(self, alloc, costs, done):
        n, m = self.n_agents, self.n_tasks
        margins = self.margins
        open_tasks = [j for j in range(m) if not done[j]]
        keys = []
        digits = [0] * m
        for j in open_tasks:
            ranks = 0
            best, second, nearest = math.inf, math.inf, 0
            for i in range(n):
                row = costs[i]
                cj = row[j]
                rank = 0
                for k in open_tasks:
                    ck = row[k]
                    if ck < cj or (ck == cj and k < j):
                        rank += 1
                ranks = ranks * m + rank
                if cj < best:
                    best, second, nearest = cj, best, i
                elif cj < second:
                    second = cj
            if n > 1:
                lead = second - best
                if lead != lead:  # inf - inf
                    lead = math.inf
                lead_bin = _bin(lead, margins)
                other = min(costs[i][j] for i in range(1, n))
                key = costs[0][j] - other
                if key != key:
                    key = 0.0
            else:
                lead_bin, key = 0, costs[0][j]
            digits[j] = 1 + (nearest * self.n_margin_bins + lead_bin) * self.rank_radix + ranks
            keys.append((key, j))
        keys.sort()
        perm = [j for _, j in keys] + [j for j in range(m) if done[j]]
        code = 0
        radix = self.radix
        for j in perm:
            code = code * radix + digits[j]
        return code, tuple(perm)
