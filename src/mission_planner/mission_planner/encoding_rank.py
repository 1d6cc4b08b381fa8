"""The rank encoding: per open task, the agents' distance ranks, distance bins, nearest agent."""

import math

import numpy as np

from mission_planner.encoding_base import Encoding


class _TaskFeatureEncoding(Encoding):
    """Canonical encodings built from one feature digit per open task.

    Each open task gets a digit describing it from the agents' points of view; the state is the
    sorted multiset of digits (tasks with equal digits are interchangeable for the policy), with
    done tasks last (digit 0). ``perm`` sorts the tasks by ``(done, digit, index)``.
    Subclasses define :meth:`_digits_batch`, :meth:`_digits` and ``radix`` (digits are
    ``1 .. radix - 1``).
    """

    canonical = True

    def _finish(self):
        m = self.n_tasks
        self.n_states = self.radix ** m
        if self.n_states >= 2 ** 62:
            raise ValueError(f'{self.name} encoding of {self.n_agents} x {m} does not fit int64')
        self._weights = self.radix ** np.arange(m - 1, -1, -1, dtype=np.int64)

    def encode_batch(self, alloc, costs, done):
        costs = np.asarray(costs, dtype=float)
        done = np.asarray(done, dtype=bool)
        digits = np.where(done, 0, self._digits_batch(costs, done))
        # Open tasks first (digit 0 sorts last via the key), stable by index for equal digits.
        key = np.where(done, self.radix, digits)
        perm = np.argsort(key, axis=-1, kind='stable')
        sorted_digits = np.take_along_axis(digits, perm, -1)
        return sorted_digits @ self._weights, perm

    def encode(self, alloc, costs, done):
        digits = self._digits(costs, done)
        radix = self.radix
        keys = [k or radix for k in digits]      # done tasks (digit 0) last
        perm = sorted(range(self.n_tasks), key=keys.__getitem__)
        code = 0
        for j in perm:
            code = code * radix + digits[j]
        return code, tuple(perm)


class RankEncoding(_TaskFeatureEncoding):
    """Per open task: every agent's distance rank of it, absolute bins, the nearest agent.

    The relative information of the learning findings: for every agent the task's distance rank
    among that agent's open tasks and an absolute distance bin, plus which agent is nearest to
    it; canonical task order.

    :param thresholds: absolute bin edges (unit-square units), e.g. one edge = near/far.
    """

    name = 'rank'
    DEFAULT_THRESHOLDS = (0.2,)

    def __init__(self, n_agents, n_tasks, thresholds=DEFAULT_THRESHOLDS):
        super().__init__(n_agents, n_tasks)
        self.thresholds = tuple(sorted(float(t) for t in thresholds))
        n, m = self.n_agents, self.n_tasks
        self.n_bins = len(self.thresholds) + 1
        self.per_agent = m * self.n_bins
        self.radix = 1 + n * self.per_agent ** n
        self._top = self.per_agent ** n
        self._tasks = list(range(m))
        self._finish()

    def params(self):
        return {'thresholds': list(self.thresholds)}

    def _digits_batch(self, costs, done):
        n, m = self.n_agents, self.n_tasks
        c = np.where(done[:, None, :], np.inf, costs)
        # rank[b, i, j] = open tasks strictly before j for agent i (ties by index).
        idx = np.arange(m)
        before = (c[:, :, None, :] < c[:, :, :, None]) | (
            (c[:, :, None, :] == c[:, :, :, None]) & (idx[None, :] < idx[:, None]))
        rank = (before & ~done[:, None, None, :]).sum(-1)
        bins = np.searchsorted(np.array(self.thresholds), costs, side='left')
        per = rank * self.n_bins + bins
        digit = np.zeros(costs.shape[:1] + (m,), dtype=np.int64)
        for i in range(n):
            digit = digit * self.per_agent + per[:, i]
        nearest = np.argmin(costs, axis=1)
        return 1 + nearest * self.per_agent ** n + digit

    def _digits(self, costs, done):
        m = self.n_tasks
        thr = self.thresholds
        nb, pa = self.n_bins, self.per_agent
        inf = math.inf
        open_tasks = [j for j in range(m) if not done[j]] if True in done else self._tasks
        if len(costs) == 2 and len(thr) == 1:
            return self._digits_two_agents(costs, open_tasks)
        acc = [0] * m
        best = [inf] * m
        nearest = [0] * m
        for i, row in enumerate(costs):
            # A stable sort of the (increasing) open tasks: ties by index, like the batch rank.
            rank = 0
            for j in sorted(open_tasks, key=row.__getitem__):
                c = row[j]
                b = rank * nb
                for t in thr:
                    if c > t:
                        b += 1
                acc[j] = acc[j] * pa + b
                if c < best[j]:
                    best[j] = c
                    nearest[j] = i
                rank += 1
        top = self._top
        return [1 + nearest[j] * top + acc[j] if j in open_tasks else 0 for j in range(m)]

    def _digits_two_agents(self, costs, open_tasks):
        """:meth:`_digits` unrolled for two agents and one bin edge (the live hot path)."""
        m, nb, pa, t0 = self.n_tasks, self.n_bins, self.per_agent, self.thresholds[0]
        row0, row1 = costs
        acc = [0] * m
        for rank, j in enumerate(sorted(open_tasks, key=row0.__getitem__)):
            acc[j] = (rank * nb + (row0[j] > t0)) * pa
        top = self._top
        digits = [0] * m
        for rank, j in enumerate(sorted(open_tasks, key=row1.__getitem__)):
            c = row1[j]
            digits[j] = 1 + (top if c < row0[j] else 0) + acc[j] + rank * nb + (c > t0)
        return digits
