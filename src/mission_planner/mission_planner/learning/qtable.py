# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The Q table of the trainer: Q values and visit counts of the states seen so far."""

import numpy as np


class QTable:
    """Q values and visit counts of the states seen so far, with each row's masked argmax.

    Dense encodings index rows directly by state code (``n_states`` rows up front); sparse ones
    give rows in order of first visit, growing by doubling, and find them through an
    open-addressing hash table (multiplicative hash, linear probing, at most 1/8 full, so
    nearly every code is at its home slot): one gather and one comparison per lookup where
    ``searchsorted`` took a dozen dependent ones.

    With ``penalty`` (``(2^m, A)`` 0 / -inf per open-task bitmask, see
    :meth:`~.ActionSpace.rule_tables`) the table also keeps, per row, the allowed
    action of highest Q (ties: lowest index) and its value, so the trainer's greedy action and
    ``max Q(s')`` are two 1-D gathers instead of a masked argmax over ``(B, A)`` every step;
    :meth:`refresh` recomputes the rows whose Q changed.

    :ivar q: ``(capacity, A)`` float64 Q values; :ivar n: ``(capacity, A)`` int32 visits N(s, a).
    :ivar best: ``(capacity,)`` masked argmax per row; :ivar value: its Q value.
    """

    def __init__(self, n_actions: int, q_init: float = 0.0, dense_states: int | None = None,
                 penalty=None):
        self.n_actions = n_actions
        self.q_init = q_init
        self.dense = dense_states is not None
        self.penalty = None if penalty is None else np.asarray(penalty, dtype=float)
        cap = dense_states if self.dense else 4096
        self.q = np.full((cap, n_actions), q_init)
        self.n = np.zeros((cap, n_actions), dtype=np.int32)
        self.best = np.zeros(cap, dtype=np.int64)
        self.value = np.full(cap, float(q_init))
        self._open = np.zeros(cap, dtype=np.int64)
        self._seen = np.zeros(cap, dtype=bool)
        self._keys = np.arange(cap, dtype=np.int64) if self.dense else np.zeros(cap, np.int64)
        self._hash_keys = np.full(0 if self.dense else 8 * cap, -1, dtype=np.int64)
        self._hash_rows = np.zeros(self._hash_keys.size, dtype=np.int64)
        self.size = cap if self.dense else 0
        self._scratch = self._scratch_pen = np.empty((0, n_actions))

    def _grow(self, need):
        cap = self.q.shape[0]
        if need <= cap:
            return
        new = max(need, 2 * cap)
        for name, fill in (('q', self.q_init), ('n', 0), ('best', 0), ('value', self.q_init),
                           ('_open', 0), ('_seen', False), ('_keys', 0)):
            old = getattr(self, name)
            arr = np.full((new,) + old.shape[1:], fill, dtype=old.dtype)
            arr[:cap] = old
            setattr(self, name, arr)

    def rows(self, codes, open_bits) -> np.ndarray:
        """Rows of ``codes`` (>= 0), inserting unseen states with their ``open_bits``."""
        codes = np.asarray(codes, dtype=np.int64)
        if not self.dense:
            rows = self._find(codes)
            missing = rows < 0
            if missing.any():
                new = np.unique(codes[missing])
                start = self.size
                self._grow(start + new.size)
                new_rows = np.arange(start, start + new.size, dtype=np.int64)
                self._keys[new_rows] = new
                self.size += new.size
                if 8 * self.size > self._hash_keys.size:
                    size = 4 * self._hash_keys.size
                    while 8 * self.size > size:
                        size *= 4
                    self._hash_keys = np.full(size, -1, dtype=np.int64)
                    self._hash_rows = np.zeros(size, dtype=np.int64)
                    self._insert(self._keys[:self.size], np.arange(self.size, dtype=np.int64))
                else:
                    self._insert(new, new_rows)
                rows[missing] = self._find(codes[missing])
                # A sparse row is fresh exactly when it was just inserted.
                self._open[rows[missing]] = np.asarray(open_bits, dtype=np.int64)[missing]
                self.refresh(new_rows)
            return rows
        rows = codes
        fresh = ~self._seen[rows]
        if fresh.any():
            new_rows = rows[fresh]
            self._seen[new_rows] = True
            self._open[new_rows] = np.asarray(open_bits, dtype=np.int64)[fresh]
            self.refresh(new_rows)
        return rows

    def _slots(self, codes):
        """Home slot of every code: the top bits of a 64-bit multiplicative hash.

        In int64 (the product wraps like uint64's; the arithmetic shift's sign bits are
        masked off): no conversions.
        """
        bits = self._hash_keys.size.bit_length() - 1
        mixed = codes * np.int64(-0x61C8864680B583EB)        # 0x9E3779B97F4A7C15
        mixed >>= np.int64(64 - bits)
        mixed &= np.int64(self._hash_keys.size - 1)
        return mixed

    def _find(self, codes) -> np.ndarray:
        """Rows of ``codes``, -1 for codes not in the table."""
        slot = self._slots(codes)
        # mode='clip': the indices are in range by construction, and numpy's default mode
        # is about twice as slow.
        key = self._hash_keys.take(slot, mode='clip')
        rows = self._hash_rows.take(slot, mode='clip')
        hit = key == codes
        if hit.all():
            return rows
        rows[~hit] = -1
        # Linear probing for the codes whose home slot holds another key.
        wait = np.flatnonzero(~hit & (key >= 0))
        mask = self._hash_keys.size - 1
        while wait.size:
            slot_w = (slot[wait] + 1) & mask
            slot[wait] = slot_w
            key_w = self._hash_keys[slot_w]
            found = key_w == codes[wait]
            rows[wait[found]] = self._hash_rows[slot_w[found]]
            wait = wait[~found & (key_w >= 0)]
        return rows

    def _insert(self, keys, rows) -> None:
        """Add distinct ``keys`` (absent from the table) with their ``rows``."""
        slot = self._slots(keys)
        mask = self._hash_keys.size - 1
        todo = np.arange(keys.size)
        while todo.size:
            free = self._hash_keys[slot[todo]] < 0
            # One key per free slot per round (the first asking for it); the rest probe on.
            cand = todo[free]
            taken_slots, first = np.unique(slot[cand], return_index=True)
            placed = cand[first]
            self._hash_keys[taken_slots] = keys[placed]
            self._hash_rows[taken_slots] = rows[placed]
            left = np.ones(todo.size, dtype=bool)
            left[np.flatnonzero(free)[first]] = False
            todo = todo[left]
            slot[todo] = (slot[todo] + 1) & mask

    def refresh(self, rows) -> None:
        """Recompute :attr:`best` and :attr:`value` of ``rows`` from their Q and open bits."""
        if self.penalty is None or not len(rows):
            return
        rows = np.asarray(rows, dtype=np.int64)
        count, width = rows.size, self.n_actions
        if self._scratch.shape[0] < count:
            self._scratch = np.empty((2 * count, width))
            self._scratch_pen = np.empty((2 * count, width))
        masked = np.take(self.q, rows, 0, out=self._scratch[:count], mode='clip')
        masked += np.take(self.penalty, self._open.take(rows, mode='clip'), 0,
                          out=self._scratch_pen[:count], mode='clip')
        best = masked.argmax(-1)
        self.best[rows] = best
        # The max is the entry at the argmax: a gather instead of a second reduction.
        self.value[rows] = masked.reshape(-1).take(best + np.arange(0, count * width, width),
                                                   mode='clip')

    def state_keys(self) -> np.ndarray:
        return self._keys[:self.size]

    def open_of(self, rows) -> np.ndarray:
        return self._open[rows]
