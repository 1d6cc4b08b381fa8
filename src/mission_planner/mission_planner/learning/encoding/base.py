# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The base of every reduced-state encoding (the package's ``__init__`` has the registry)."""

import numpy as np

#: Bits of a perm id in the packed ``code << ID_BITS | perm id`` entries of encoding tables.
ID_BITS = 16
ID_MASK = (1 << ID_BITS) - 1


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

    def takes_pair_rows(self, batch) -> bool:
        """Whether ``encode_pair_rows`` (the trainer's pair-major path) serves ``batch`` envs."""
        return False

    def encode_pair_rows(self, flat, done_t):
        """Return the codes, relabellings and open bits of pair-major costs (``flat``)."""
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

    def encode_batch_ids(self, alloc, costs, done, finite=False):
        """:meth:`encode_batch` with each ``perm`` as one integer: ``(codes, ids)`` (B,) int64.

        The id is the mixed radix of ``perm`` over base ``m``, slot 0 most significant
        (:func:`perm_ids`, inverse :func:`perms_of_ids`): the trainer relabels its actions
        through one lookup per agent instead of a gather along the task axis. ``finite``
        promises every cost is finite (no check needed).
        """
        codes, perm = self.encode_batch(alloc, costs, done)
        if not self.canonical:      # the identity
            return codes, np.full(len(codes), perm_ids(np.arange(self.n_tasks)))
        return codes, perm_ids(perm)

    def encode(self, alloc, costs, done):
        """Encode one decision from plain lists: ``(code, perm)``.

        ``alloc`` (n,) ints, ``costs`` n rows of m floats, ``done`` (m,) bools; ``perm`` is a
        tuple (identity if not canonical).
        """
        raise NotImplementedError

    def decision_key(self, flat, done):
        """Return a hashable key fixing :meth:`encode`'s ``(code, perm)`` cheaply, or None.

        Live decisions cache their answer under it (:class:`~.policies.LearnedPolicy`).

        :param flat: the ``n m`` finite costs, agent-major (a list of floats of the caller's
            own: it may be extended).
        :param done: ``(m,)`` bools.
        """
        return None

    def encode_keyed(self, key, alloc, costs, done):
        """Return :meth:`encode` of inputs whose :meth:`decision_key` is ``key``.

        Encodings with decision keys may reuse the key's work.
        """
        return self.encode(alloc, costs, done)

    def __repr__(self):
        args = ', '.join(f'{k}={v!r}' for k, v in self.params().items())
        sep = ', ' if args else ''
        return f'{type(self).__name__}({self.n_agents}, {self.n_tasks}{sep}{args})'


def perm_ids(perm) -> np.ndarray:
    """``(B,)`` int64 ids of the ``(B, m)`` perms: mixed radix base ``m``, slot 0 first."""
    perm = np.asarray(perm)
    m = perm.shape[-1]
    ids = np.zeros(perm.shape[:-1], dtype=np.int64)
    for c in range(m):
        ids *= m
        ids += perm[..., c]
    return ids


def perms_of_ids(ids, m: int) -> np.ndarray:
    """Return the ``(B, m)`` int64 perms of ``ids`` (inverse of :func:`perm_ids`)."""
    ids = np.asarray(ids, dtype=np.int64)
    perm = np.empty(ids.shape + (m,), dtype=np.int64)
    for c in range(m - 1, -1, -1):
        ids, perm[..., c] = np.divmod(ids, m)
    return perm
