# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The rank encoding: per open task, the agents' distance ranks, distance bins, nearest agent."""

import math

import numpy as np

from mission_planner.learning.encoding.base import Encoding, ID_BITS, perm_ids


class _TaskFeatureEncoding(Encoding):
    """Canonical encodings built from one feature digit per open task.

    Each open task gets a digit describing it from the agents' points of view; the state is the
    sorted multiset of digits (tasks with equal digits are interchangeable for the policy), with
    done tasks last (digit 0). ``perm`` sorts the tasks by ``(done, digit, index)``.
    Subclasses define :meth:`_digits_batch_t` (task-major ``(m, B)`` digits; those of done
    tasks are ignored), :meth:`_digits` and ``radix`` (digits are ``1 .. radix - 1``).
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
        m, radix = self.n_tasks, self.radix
        open_t = ~np.ascontiguousarray(done.T)
        # Task-major (m, B) digits, 0 for done tasks.
        digits = self._digits_batch_t(costs, done) * open_t
        # Open tasks first (done ones get the key radix), ties by index: slot[j] counts the
        # tasks before j, one comparison per pair of tasks (numpy sorts of short rows are slow).
        key = np.where(open_t, digits, radix)
        slot = np.zeros((m, len(costs)), dtype=np.int8)
        for j in range(1, m):
            before = key[:j] <= key[j]
            slot[:j] -= before.view(np.int8)
            slot[j] += before.sum(0, dtype=np.int8)
        slot += np.arange(m - 1, -1, -1, dtype=np.int8)[:, None]
        tasks = np.arange(m, dtype=np.int8)[:, None]
        perm = np.empty((m, len(costs)), dtype=np.int64)
        for c in range(m):
            perm[c] = ((slot == c).view(np.int8) * tasks).sum(0, dtype=np.int8)
        value = self._weights[slot.astype(np.intp)]
        value *= digits
        return value.sum(0), perm.T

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

    @property
    def near_codes(self) -> int:
        """Number of :meth:`open_near` codes."""
        return (self.n_tasks + 1) ** (self.n_agents * len(self.thresholds))

    def open_near(self, c) -> np.ndarray:
        """Per env, how many of each agent's costs are within each bin edge (mixed radix).

        :param c: pair-major ``(n, m, B)`` costs of envs whose every task is open.
        """
        code = np.zeros(c.shape[-1], dtype=np.int32)
        for i in range(self.n_agents):
            for t in self.thresholds:
                code *= np.int32(self.n_tasks + 1)
                code += (c[i] <= t).view(np.int8).sum(0, dtype=np.int8)
        return code

    def codes_of_orders(self, pos) -> np.ndarray:
        """Codes of every-task-open states from the joint cost order and the near counts.

        With every task open a state is fixed by the order of all agent-task costs (ties by
        pair index: each agent's task ranks, and which agent is nearer to each task) and by
        :meth:`open_near` (the bins): what :meth:`encode_batch` computes from the costs.

        :param pos: ``(K, n, m)`` position of every pair in K joint cost orders.
        :returns: ``(K, near_codes)`` int64 ``code << ID_BITS | perm id`` per order and near
            code.
        """
        n, m, nb, pa = self.n_agents, self.n_tasks, self.n_bins, self.per_agent
        pos = np.asarray(pos)
        rank = np.argsort(np.argsort(pos, axis=-1, kind='stable'), axis=-1)   # (K, n, m)
        nearest = pos.argmin(1)                                                # (K, m)
        near = np.arange(self.near_codes)
        counts = []                           # (N,) per (agent, edge), agent 0 first
        for _ in range(n * len(self.thresholds)):
            near, count = np.divmod(near, m + 1)
            counts.append(count)
        counts = counts[::-1]
        digits = (1 + nearest * self._top)[:, None, :]                         # (K, 1, m)
        per_agent = 0
        for i in range(n):
            per = rank[:, None, i, :] * nb
            for k in range(len(self.thresholds)):
                per = per + (rank[:, None, i, :] >= counts[i * len(self.thresholds) + k]
                             [None, :, None])
            per_agent = per_agent * pa + per
        digits = digits + per_agent                                             # (K, N, m)
        perm = np.argsort(digits, axis=-1, kind='stable')
        code = np.zeros(digits.shape[:2], dtype=np.int64)
        for c in range(m):
            code = code * self.radix + np.take_along_axis(digits, perm[..., c:c + 1], -1)[..., 0]
        return code << ID_BITS | perm_ids(perm)

    def encode(self, alloc, costs, done):
        if len(costs) == 2 and len(self.thresholds) == 1 and True not in done:
            return self._encode_two_all_open(costs)
        return super().encode(alloc, costs, done)

    def _encode_two_all_open(self, costs):
        """:meth:`encode` of two agents, one bin edge, every task open, in one function.

        The live hot path (the ``order`` summary decides with every task open): the same
        digits as :meth:`_digits_two_agents`, the same sort and code, no intermediate lists.
        """
        tasks, nb, pa, t0 = self._tasks, self.n_bins, self.per_agent, self.thresholds[0]
        row0, row1 = costs
        digits = [0] * self.n_tasks
        for rank, j in enumerate(sorted(tasks, key=row0.__getitem__)):
            digits[j] = (rank * nb + (row0[j] > t0)) * pa + 1
        top = self._top
        for rank, j in enumerate(sorted(tasks, key=row1.__getitem__)):
            c = row1[j]
            digits[j] += (top if c < row0[j] else 0) + rank * nb + (c > t0)
        perm = sorted(tasks, key=digits.__getitem__)
        code = 0
        radix = self.radix
        for j in perm:
            code = code * radix + digits[j]
        return code, tuple(perm)

    def _digits_batch_t(self, costs, done):
        n, m = self.n_agents, self.n_tasks
        # Agent- and task-major (n, m, B): contiguous ops over the batch, no np.where.
        c = np.ascontiguousarray(costs.transpose(1, 2, 0))
        open_t = ~np.ascontiguousarray(done.T)
        # rank[i, j] = open tasks before j for agent i (ties by index): for k < j,
        # `c[k] <= c[j]` counts for j if k is open, its negation for k if j is open.
        rank = np.zeros((n, m, len(costs)), dtype=np.int8)
        for j in range(1, m):
            before = c[:, :j] <= c[:, j:j + 1]
            rank[:, j] += (before & open_t[:j]).sum(1, dtype=np.int8)
            rank[:, :j] += (~before & open_t[j]).view(np.int8)
        # bins = thresholds below the cost (searchsorted, side left).
        per = rank.astype(np.int64) * self.n_bins
        for t in self.thresholds:
            per += (c > t).view(np.int8)
        digit = per[0]
        for i in range(1, n):
            digit = digit * self.per_agent + per[i]
        # The first agent of least cost.
        nearest = np.zeros((m, len(costs)), dtype=np.int64)
        low = c[0].copy()
        for i in range(1, n):
            nearer = c[i] < low
            nearest += nearer * (i - nearest)
            np.minimum(low, c[i], out=low)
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
