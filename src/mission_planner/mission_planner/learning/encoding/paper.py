# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The paper's Table I encoding: allocations and three cost levels per agent-task pair."""

import numpy as np

from mission_planner.learning.encoding.base import Encoding


class PaperEncoding(Encoding):
    """The paper's Table I: ``S = (A_1..A_n, J_1^1..J_m^1, ..., J_m^n)``, 3 cost levels.

    ``A_i = alloc_i + 1``; level 0 = done (from the ``done`` flags, not ``cost == 0``), 1 = near
    (``cost <= threshold``), 2 = far (``inf`` included). Dense index: mixed radix with the
    allocations (base ``m + 1``, agent 0 first) above the levels (base 3, agent-major, task
    minor, first most significant), so ``n_states = (m+1)^n * 3^(n*m)``.
    """

    name = 'paper'
    #: Near/far threshold in unit-square units: tuned (docs/learning.md), a bit over one step.
    DEFAULT_THRESHOLD = 0.2

    def __init__(self, n_agents, n_tasks, threshold: float = DEFAULT_THRESHOLD):
        super().__init__(n_agents, n_tasks)
        self.threshold = float(threshold)
        n, m = self.n_agents, self.n_tasks
        self.n_levels = 3 ** (n * m)
        self.n_states = (m + 1) ** n * self.n_levels
        self._level_weights = 3 ** np.arange(n * m - 1, -1, -1, dtype=np.int64)
        self._alloc_weights = (m + 1) ** np.arange(n - 1, -1, -1, dtype=np.int64)
        if self.n_states >= 2 ** 53:
            raise ValueError(f'paper encoding of {n} x {m} is too big for a dense index')
        self._level_weights_f = self._level_weights.astype(float)
        self._alloc_weights_f = (self._alloc_weights * self.n_levels).astype(float)

    def params(self):
        return {'threshold': self.threshold}

    def encode_batch(self, alloc, costs, done):
        costs = np.asarray(costs, dtype=float)
        done = np.asarray(done, dtype=bool)
        b, n, m = costs.shape
        # Pair-major (n m, B) levels as floats, 2 - near, zeroed where done; a float matmul is
        # exact here (every partial sum is an integer far below 2**53, in any order) and much
        # faster than an integer one.
        by_pair = np.ascontiguousarray(costs.transpose(1, 2, 0)).reshape(n * m, b)
        open_pair = ~np.concatenate([np.ascontiguousarray(done.T)] * n)
        lv = 2.0 - (by_pair <= self.threshold)
        lv *= open_pair
        code = self._level_weights_f @ lv
        code += (np.asarray(alloc, dtype=float) + 1.0) @ self._alloc_weights_f
        code = code.astype(np.int64)
        perm = np.broadcast_to(np.arange(self.n_tasks, dtype=np.int64), done.shape).copy()
        return code, perm

    def encode(self, alloc, costs, done):
        base = self.n_tasks + 1
        code = 0
        for a in alloc:
            code = code * base + a + 1
        thr = self.threshold
        for row in costs:
            for c, d in zip(row, done):
                code = code * 3 + (0 if d else 1 if c <= thr else 2)
        return code, tuple(range(self.n_tasks))

    def index(self, alloc, levels) -> np.ndarray:
        """Dense index of ``(alloc (..., n), levels (..., n, m))`` (vectorised)."""
        alloc = np.asarray(alloc, dtype=np.int64)
        levels = np.asarray(levels, dtype=np.int64)
        lv = levels.reshape(levels.shape[:-2] + (-1,))
        return (alloc + 1) @ self._alloc_weights * self.n_levels + lv @ self._level_weights

    def decode_all(self):
        """``(alloc (N, n), levels (N, n, m))`` of every index ``0..N-1`` (vectorised)."""
        n, m = self.n_agents, self.n_tasks
        idx = np.arange(self.n_states, dtype=np.int64)
        alloc_part, level_part = np.divmod(idx, self.n_levels)
        levels = (level_part[:, None] // self._level_weights) % 3
        alloc = (alloc_part[:, None] // (m + 1) ** np.arange(n - 1, -1, -1)) % (m + 1) - 1
        return alloc, levels.reshape(-1, n, m)

    def decode(self, code: int):
        """``(alloc (n,), levels (n, m))`` of a state index (inverse of the encoding)."""
        n, m = self.n_agents, self.n_tasks
        if not 0 <= code < self.n_states:
            raise ValueError(f'state index {code} out of range 0..{self.n_states - 1}')
        alloc_part, level_part = divmod(int(code), self.n_levels)
        levels = []
        for _ in range(n * m):
            level_part, d = divmod(level_part, 3)
            levels.append(d)
        alloc = []
        for _ in range(n):
            alloc_part, d = divmod(alloc_part, m + 1)
            alloc.append(d - 1)
        return (np.array(alloc[::-1], dtype=np.int64),
                np.array(levels[::-1], dtype=np.int64).reshape(n, m))
