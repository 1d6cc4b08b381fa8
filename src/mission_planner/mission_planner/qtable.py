"""The Q table of the trainer: Q values and visit counts of the states seen so far."""

import numpy as np


class QTable:
    """Q values and visit counts of the states seen so far.

    Dense encodings index rows directly by state code (``n_states`` rows up front); sparse ones
    give rows in order of first visit and find them through a sorted key array and
    ``searchsorted``, growing by doubling.

    :ivar q: ``(capacity, A)`` float64 Q values; :ivar n: ``(capacity, A)`` int32 visits N(s, a).
    """

    def __init__(self, n_actions: int, q_init: float = 0.0, dense_states: int | None = None):
        self.n_actions = n_actions
        self.q_init = q_init
        self.dense = dense_states is not None
        cap = dense_states if self.dense else 4096
        self.q = np.full((cap, n_actions), q_init)
        self.n = np.zeros((cap, n_actions), dtype=np.int32)
        self._open = np.zeros(cap, dtype=np.int64)
        self._seen = np.zeros(cap, dtype=bool)
        self._keys = np.arange(cap, dtype=np.int64) if self.dense else np.zeros(cap, np.int64)
        self._sorted_keys = np.zeros(0, dtype=np.int64)
        self._sorted_rows = np.zeros(0, dtype=np.int64)
        self.size = cap if self.dense else 0

    def _grow(self, need):
        cap = self.q.shape[0]
        if need <= cap:
            return
        new = max(need, 2 * cap)
        for name, fill in (('q', self.q_init), ('n', 0), ('_open', 0), ('_seen', False),
                           ('_keys', 0)):
            old = getattr(self, name)
            arr = np.full((new,) + old.shape[1:], fill, dtype=old.dtype)
            arr[:cap] = old
            setattr(self, name, arr)

    def rows(self, codes, open_bits) -> np.ndarray:
        """Rows of ``codes`` (inserting unseen states); ``open_bits`` is stored for new rows."""
        codes = np.asarray(codes, dtype=np.int64)
        if self.dense:
            rows = codes
        else:
            pos = np.searchsorted(self._sorted_keys, codes)
            found = pos < self._sorted_keys.size
            found[found] = self._sorted_keys[pos[found]] == codes[found]
            if not found.all():
                new = np.unique(codes[~found])
                start = self.size
                self._grow(start + new.size)
                new_rows = np.arange(start, start + new.size, dtype=np.int64)
                self._keys[new_rows] = new
                self.size += new.size
                ins = np.searchsorted(self._sorted_keys, new)
                self._sorted_keys = np.insert(self._sorted_keys, ins, new)
                self._sorted_rows = np.insert(self._sorted_rows, ins, new_rows)
                pos = np.searchsorted(self._sorted_keys, codes)
            rows = self._sorted_rows[pos]
        fresh = ~self._seen[rows]
        if fresh.any():
            self._seen[rows[fresh]] = True
            self._open[rows[fresh]] = np.asarray(open_bits, dtype=np.int64)[fresh]
        return rows

    def state_keys(self) -> np.ndarray:
        return self._keys[:self.size]

    def open_of(self, rows) -> np.ndarray:
        return self._open[rows]
