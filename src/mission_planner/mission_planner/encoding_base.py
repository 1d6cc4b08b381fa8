# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The base of every reduced-state encoding (:mod:`mission_planner.encoding` has the registry)."""

import numpy as np


class Encoding:
    """Base class: a named map from ``(alloc, costs, done)`` to a state code.

    :ivar name: registry name (saved in policy files).
    :ivar n_states: nominal number of codes (codes are ``0 <= code < n_states``).
    :ivar canonical: whether tasks are relabelled (``perm`` is returned).
    :ivar dense: whether a dense Q table over ``n_states`` is practical.
    """

    name = ''
    canonical = False

    def __init__(self, n_agents: int, n_tasks: int):
        self.n_agents, self.n_tasks = int(n_agents), int(n_tasks)

    @property
    def dense(self) -> bool:
        return self.n_states <= 2_000_000

    def params(self) -> dict:
        return {}

    def to_meta(self) -> dict:
        return {'name': self.name, 'n_agents': self.n_agents, 'n_tasks': self.n_tasks,
                **self.params()}

    def encode_batch(self, alloc, costs, done):
        """``(codes (B,) int64, perm (B, m) int64)`` for a batch."""
        raise NotImplementedError

    def open_bits_batch(self, done) -> np.ndarray:
        """``(B,)`` int64 bitmask of the open tasks in the slot order of :meth:`encode_batch`."""
        done = np.asarray(done, dtype=bool)
        bits = np.zeros(done.shape[0], dtype=np.int64)
        if self.canonical:
            # Open tasks come first in canonical order: the low n_open bits.
            for j in range(self.n_tasks):
                bits += ~done[:, j]
            return (np.int64(1) << bits) - 1
        for j in range(self.n_tasks):
            bits |= (~done[:, j]).astype(np.int64) << j
        return bits

    def encode(self, alloc, costs, done):
        """Encode one decision from plain lists: ``(code, perm)``.

        ``alloc`` (n,) ints, ``costs`` n rows of m floats, ``done`` (m,) bools; ``perm`` is a
        tuple (identity if not canonical).
        """
        raise NotImplementedError

    def __repr__(self):
        args = ', '.join(f'{k}={v!r}' for k, v in self.params().items())
        sep = ', ' if args else ''
        return f'{type(self).__name__}({self.n_agents}, {self.n_tasks}{sep}{args})'
