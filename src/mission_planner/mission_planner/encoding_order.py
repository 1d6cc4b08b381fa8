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

    def params(self):
        return {'thresholds': list(self.thresholds), 'summary_above': self.summary_above,
                'summary_thresholds': list(self.summary_thresholds),
                'summary': self.summary_kind}

    def encode_batch(self, alloc, costs, done):
        codes, perm = self._order_batch(alloc, costs, done)
        if self.summary is not None:
            many = (~np.asarray(done, dtype=bool)).sum(-1) > self.summary_above
            if many.any():
                sc, sp = self.summary.encode_batch(alloc[many], costs[many], done[many])
                codes[many] = self.order_states + sc
                perm[many] = sp
        return codes, perm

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
        flat = costs.transpose(1, 2, 0).reshape(pairs, b)
        done_pair = np.tile(done.T, (n, 1))
        flat = np.where(done_pair, np.inf, flat)
        # rank[p] = position of pair p when sorting by (cost, pair index), done pairs counting
        # as infinite: pairwise counting (numpy sorts of short rows are much slower).
        rank = np.zeros((pairs, b), dtype=np.int64)
        for q in range(pairs):
            rank[:q + 1] += flat[q] < flat[:q + 1]
            rank[q + 1:] += flat[q] <= flat[q + 1:]
        first = rank[:m].copy()
        for i in range(1, n):
            np.minimum(first, rank[i * m:(i + 1) * m], out=first)
        # Done tasks take the last canonical slots, in index order.
        first = np.where(done.T, pairs + np.arange(m)[:, None], first)
        # label[j] = canonical slot of task j (first appearances are distinct positions).
        label = np.zeros((m, b), dtype=np.int64)
        for k in range(m):
            label += first[k] < first
        perm = np.empty((b, m), dtype=np.int64)
        perm[np.arange(b)[None, :], label] = np.arange(m)[:, None]
        digit = np.where(done_pair, 0, 1 + self._agent_offset[:, None] + np.tile(label, (n, 1)))
        weight = self._weights[rank]
        code = (digit * weight).sum(0)
        for thr in self.thresholds:
            code = code * self.radix + (flat <= thr).sum(0)
        return code, perm

    def _order(self, alloc, costs, done):
        m = self.n_tasks
        inf = math.inf
        if True in done:
            flat = [inf if done[j] else c for row in costs for j, c in enumerate(row)]
        else:
            flat = [c for row in costs for c in row]
        # sorted() is stable: ties by pair index (agent, then task), as in the batch rank.
        order = sorted(range(self.pairs), key=flat.__getitem__)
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
        if self.thresholds:
            values = [flat[f] for f in order]
            for thr in self.thresholds:
                code = code * radix + bisect.bisect_right(values, thr)
        return code, tuple(perm)
