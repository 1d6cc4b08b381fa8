# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The order encoding: the joint order of the open agent-task costs and threshold cuts."""

import bisect
import math

import numpy as np

from mission_planner.encoding_base import Encoding
from mission_planner.encoding_rank import RankEncoding
from mission_planner.encoding_relative import RelativeEncoding


class OrderEncoding(Encoding):
    """The joint order of all open agent-task costs, plus where absolute thresholds cut it.

    All ``n * k`` costs of the ``k`` open tasks are sorted (ties: agent, then task); the state is
    the sequence of ``(agent, task)`` pairs in that order with tasks relabelled by first
    appearance (the canonical order), and, per threshold, how many costs are ``<= threshold``.
    Every pairwise comparison of costs is in the state, so greedy (a function of the cost order
    only) is one of the policies the table can represent, and so is comparing the bottlenecks
    of two assignments; the cuts add the absolute scale (e.g. one and two steps).

    The full order has ``(n k)! / k!`` patterns: with more than ``summary_above`` open tasks the
    state is instead the compact :class:`RankEncoding` summary (codes above the order codes),
    which trains far better on the budget there (docs/learning.md).

    :param thresholds: absolute cut points in unit-square units.
    :param summary_above: open-task count above which the rank summary is used (0 = never).
    :param summary_thresholds: the summary's absolute bins.
    """

    name = 'order'
    canonical = True
    DEFAULT_THRESHOLDS = (0.185, 0.37)
    DEFAULT_SUMMARY_ABOVE = 3
    DEFAULT_SUMMARY_THRESHOLDS = RankEncoding.DEFAULT_THRESHOLDS
    #: Sorted pair orders whose code and perm :meth:`encode` keeps (bounded memory).
    PATTERN_CACHE = 100_000

    def __init__(self, n_agents, n_tasks, thresholds=DEFAULT_THRESHOLDS,
                 summary_above=DEFAULT_SUMMARY_ABOVE,
                 summary_thresholds=DEFAULT_SUMMARY_THRESHOLDS, summary='rank'):
        super().__init__(n_agents, n_tasks)
        self.thresholds = tuple(float(t) for t in thresholds)
        self.summary_above = int(summary_above)
        self.summary_thresholds = tuple(float(t) for t in summary_thresholds)
        self.summary_kind = str(summary)
        if self.summary_kind not in ('rank', 'relative'):
            raise ValueError(f'summary must be rank or relative, got {summary!r}')
        n, m = self.n_agents, self.n_tasks
        self.pairs = n * m
        self.radix = self.pairs + 1
        self.order_states = self.radix ** (self.pairs + len(self.thresholds))
        self.n_states = self.order_states
        self.summary = None
        if 0 < self.summary_above < m:
            self.summary = (RankEncoding(n, m, self.summary_thresholds)
                            if self.summary_kind == 'rank'
                            else RelativeEncoding(n, m, self.summary_thresholds))
            self.n_states += self.summary.n_states
        if self.n_states >= 2 ** 62:
            raise ValueError(f'order encoding of {n} x {m} does not fit int64')
        self._weights = self.radix ** np.arange(self.pairs - 1, -1, -1, dtype=np.int64)
        self._agent_offset = np.arange(self.pairs) // m * m
        self._task_of = tuple(f % m for f in range(self.pairs))
        self._digit_base = tuple(1 + f // m * m for f in range(self.pairs))
        self._pair_range = range(self.pairs)
        self._patterns = {}

    def params(self):
        return {'thresholds': list(self.thresholds), 'summary_above': self.summary_above,
                'summary_thresholds': list(self.summary_thresholds),
                'summary': self.summary_kind}

    def encode_batch(self, alloc, costs, done):
        if self.summary is None:
            return self._order_batch(alloc, costs, done)
        costs = np.asarray(costs, dtype=float)
        done = np.asarray(done, dtype=bool)
        n_done = np.zeros(len(done), dtype=np.int8)
        for j in range(self.n_tasks):
            n_done += done[:, j].view(np.int8)
        many = n_done < self.n_tasks - self.summary_above
        if not many.any():
            return self._order_batch(alloc, costs, done)
        # Each env through one encoder only: the summary where many tasks are open. Both work
        # pair-major (n, m, B): split the batch in that layout, hand over (B, n, m) views.
        by_pair = np.ascontiguousarray(costs.transpose(1, 2, 0))
        codes = np.empty(len(done), dtype=np.int64)
        perm = np.empty(done.shape[::-1], dtype=np.int64)     # slot-major, returned as .T
        for which, encode, offset in ((np.flatnonzero(many), self.summary.encode_batch,
                                       self.order_states),
                                      (np.flatnonzero(~many), self._order_batch, 0)):
            if which.size:
                part = by_pair.take(which, 2).transpose(2, 0, 1)
                code, slots = encode(None, part, done.take(which, 0))
                codes[which] = code + offset
                perm[:, which] = slots.T
        return codes, perm.T

    def encode(self, alloc, costs, done):
        if self.summary is not None and done.count(False) > self.summary_above:
            code, perm = self.summary.encode(alloc, costs, done)
            return self.order_states + code, perm
        return self._order(alloc, costs, done)

    def _order_batch(self, alloc, costs, done):
        costs = np.asarray(costs, dtype=float)
        done = np.asarray(done, dtype=bool)
        b, n, m = costs.shape
        pairs = self.pairs
        # Pair-major layout (pairs, B): every step below is a contiguous op over the batch.
        # Branch-free throughout (boolean algebra, int8 counts): np.where and masked stores
        # over an irregular mask cost several times more than a comparison.
        flat = np.ascontiguousarray(costs.transpose(1, 2, 0)).reshape(pairs, b)
        done_t = np.ascontiguousarray(done.T)
        done_pair = np.concatenate([done_t] * n)
        open_pair = ~done_pair
        # Done pairs count as infinite: `f[q] <= f[p]` is done[p], else inf(c[p]) for a done q,
        # else c[q] <= c[p]. Forbidden (infinite) open costs only need the middle term.
        any_inf = not np.isfinite(flat.sum())
        inf_open = np.isinf(flat) & open_pair if any_inf else None
        # rank[p] = position of pair p when sorting by (cost, pair index): one comparison per
        # pair of pairs, `f[q] <= f[p]` for q < p counts for p and against q (numpy sorts of
        # short rows are much slower).
        rank = np.zeros((pairs, b), dtype=np.int8)
        for p in range(1, pairs):
            before = flat[:p] <= flat[p]
            before &= open_pair[:p]
            before |= done_pair[p]
            if any_inf:
                before |= done_pair[:p] & inf_open[p]
            rank[:p] -= before.view(np.int8)
            rank[p] += before.sum(0, dtype=np.int8)
        rank += np.arange(pairs - 1, -1, -1, dtype=np.int8)[:, None]
        first = rank[:m].copy()
        for i in range(1, n):
            np.minimum(first, rank[i * m:(i + 1) * m], out=first)
        # Done tasks take the last canonical slots, in index order (above every rank).
        np.maximum(first, done_t * (pairs + np.arange(m, dtype=np.int8))[:, None], out=first)
        # label[j] = canonical slot of task j (first appearances are distinct positions).
        label = np.zeros((m, b), dtype=np.int8)
        for k in range(m):
            label += (first[k] < first).view(np.int8)
        # perm[c] = the task labelled c (built task-major, returned as its (B, m) view).
        tasks = np.arange(m, dtype=np.int8)[:, None]
        perm = np.empty((m, b), dtype=np.int64)
        for c in range(m):
            perm[c] = ((label == c).view(np.int8) * tasks).sum(0, dtype=np.int8)
        digit = np.concatenate([label] * n)
        digit += (1 + self._agent_offset[:, None]).astype(np.int8)
        digit *= open_pair.view(np.int8)
        value = self._weights[rank.astype(np.intp)]
        value *= digit
        code = value.sum(0)
        for thr in self.thresholds:
            near = flat <= thr
            near &= open_pair
            code = code * self.radix + near.sum(0, dtype=np.int8)
        return code, perm.T

    def _order(self, alloc, costs, done):
        m = self.n_tasks
        flat = costs[0] + costs[1] if len(costs) == 2 else [c for row in costs for c in row]
        any_done = True in done
        if any_done:
            inf = math.inf
            for j in range(m):
                if done[j]:
                    for f in range(j, self.pairs, m):
                        flat[f] = inf
        # sorted() is stable: ties by pair index (agent, then task), as in the batch rank.
        order = sorted(self._pair_range, key=flat.__getitem__)
        # The order part of the code and perm depend on the order and the done tasks only:
        # cached per pattern (live decisions meet a few thousand).
        pattern = (tuple(order), tuple(done)) if any_done else tuple(order)
        known = self._patterns.get(pattern)
        if known is None:
            known = self._order_pattern(order, done)
            if len(self._patterns) < self.PATTERN_CACHE:
                self._patterns[pattern] = known
        code, perm = known
        radix = self.radix
        for thr in self.thresholds:
            code = code * radix + bisect.bisect_right(order, thr, key=flat.__getitem__)
        return code, perm

    def _order_pattern(self, order, done):
        """Order part of the code and perm of one sorted pair order (before the cuts)."""
        m = self.n_tasks
        label = [-1] * m
        perm = []
        code = 0
        radix = self.radix
        task_of, base_of = self._task_of, self._digit_base
        for f in order:
            j = task_of[f]
            if done[j]:
                code *= radix
                continue
            c = label[j]
            if c < 0:
                c = label[j] = len(perm)
                perm.append(j)
            code = code * radix + base_of[f] + c
        if len(perm) < m:
            perm.extend(j for j in range(m) if done[j])
        return code, tuple(perm)
