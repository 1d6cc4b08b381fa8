# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The order encoding: the joint order of the open agent-task costs and threshold cuts."""

import bisect
import itertools
import math

import numpy as np

from mission_planner.learning.encoding.base import (
    Encoding,
    ID_BITS,
    ID_MASK,
    perm_ids,
    perms_of_ids,
)
from mission_planner.learning.encoding.rank import RankEncoding
from mission_planner.learning.encoding.relative import RelativeEncoding

#: Batch code tables by (agents, tasks, cuts, summary bin edges): built once per process.
_TABLES = {}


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
    #: Largest lookup table (entries) of the batch encoder's table path.
    TABLE_LIMIT = 1 << 20
    #: Smallest batch that builds the table (it takes up to a second; smaller batches take
    #: the direct path until it exists: the same codes).
    TABLE_BATCH = 4096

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
        self._keyed = (self.summary is None or self.summary_above == m - 1
                       and isinstance(self.summary, RankEncoding))
        self._ranked = {}
        self._key_patterns = {}
        # The cut values decision_key sorts in, at indices pairs + k (the summary's after).
        self._cut_values = list(self.thresholds) + (list(self.summary_thresholds)
                                                    if self.summary is not None else [])
        # The batch table path: the sorted order as a factorial number (with the done set)
        # indexes a table of order codes and perm ids; with every task open, the order and
        # the summary's near counts index its part of the table.
        orders = math.factorial(self.pairs)
        self._table_path = (orders << m <= self.TABLE_LIMIT and m ** m <= 1 << ID_BITS
                            and (self.summary is None or self.summary_above == m - 1
                                 and isinstance(self.summary, RankEncoding)
                                 and orders * self.summary.near_codes <= 2 * self.TABLE_LIMIT))
        # Open bits (canonical: the low n_open) per done-task bits.
        self._open_of_done = np.array([(1 << m - bin(d).count('1')) - 1 for d in range(1 << m)])

    def params(self):
        return {'thresholds': list(self.thresholds), 'summary_above': self.summary_above,
                'summary_thresholds': list(self.summary_thresholds),
                'summary': self.summary_kind}

    def encode_batch(self, alloc, costs, done):
        costs = np.asarray(costs, dtype=float)
        if self._use_table(len(costs)) and np.isfinite(costs.sum()):
            codes, ids = self.encode_batch_ids(alloc, costs, done, finite=True)
            return codes, perms_of_ids(ids, self.n_tasks)
        return self._encode_batch_direct(alloc, costs, done)

    def _use_table(self, batch):
        """Take the table path once its table exists, or for a batch big enough to pay."""
        return self._table_path and (batch >= self.TABLE_BATCH or self._table_key in _TABLES)

    def encode_batch_ids(self, alloc, costs, done, finite=False):
        costs = np.asarray(costs, dtype=float)
        if not self._use_table(len(costs)):
            return super().encode_batch_ids(alloc, costs, done)
        done = np.asarray(done, dtype=bool)
        b = len(costs)
        flat = np.ascontiguousarray(costs.transpose(1, 2, 0)).reshape(self.pairs, b)
        if not finite and not np.isfinite(flat.sum()):
            # Forbidden (infinite) costs tie with the done pairs: orders not in the tables.
            codes, perm = self._encode_batch_direct(alloc, costs, done)
            return codes, perm_ids(perm)
        return self._table_codes(flat, np.ascontiguousarray(done.T))[:2]

    def takes_pair_rows(self, batch):
        """Whether :meth:`encode_pair_rows` serves batches of ``batch`` envs (the table path)."""
        return self._use_table(batch)

    def encode_pair_rows(self, flat, done_t):
        """Return :meth:`encode_batch_ids` and :meth:`open_bits_batch` at once (the trainer's).

        Of pair-major ``(pairs, B)`` finite costs, +inf at the done pairs (no masks needed).
        """
        return self._table_codes(flat, done_t, inf_done=True)

    def _table_codes(self, flat, done_t, inf_done=False):
        """Codes, perm ids (and with ``inf_done`` open bits) through the table."""
        key, open_pair = self._order_keys(flat, done_t, inf_done)
        done_bits = key & ((1 << self.n_tasks) - 1)
        open_bits = self._open_of_done.take(done_bits, mode='clip') if inf_done else None
        cuts = None
        for thr in self.thresholds:
            near = flat <= thr
            if not inf_done:
                near &= open_pair
            count = near.view(np.int8).sum(0, dtype=np.int8)
            if cuts is None:    # int8 while the cut codes fit (same-type products are fast)
                cuts = count if self.radix ** len(self.thresholds) <= 128 else count * np.int64(1)
            else:
                cuts *= self.radix
                cuts += count
        if self.summary is not None and (fresh := np.flatnonzero(done_bits == 0)).size:
            # Every task open: the summary's entry for the order and its near counts, and no
            # cuts (on those envs only: a third or so of a training batch).
            near = self.summary.open_near(flat.reshape(self.n_agents, -1, len(key)))
            summary = key.take(fresh, mode='clip') >> self.n_tasks
            summary *= self.summary.near_codes
            summary += near.take(fresh, mode='clip')
            summary += self._summary_offset
            key[fresh] = summary
            if cuts is not None:
                cuts[fresh] = 0
        packed = self._table().take(key, mode='clip')
        code = packed >> ID_BITS
        if cuts is not None:
            code += cuts
        return code, packed & ID_MASK, open_bits

    def _order_keys(self, flat, done_t, inf_done=False):
        """Table index of every env of a pair-major ``(pairs, B)`` batch; the open pairs.

        Done pairs sort last in index order (as if infinite: with ``inf_done`` they are, and
        no open pairs are returned). The sorted order (ties by pair index) is the factorial
        number ``sum_p p! s_p``, ``s_p`` the pairs before ``p`` among ``0..p-1`` (one
        comparison per pair of pairs), above the done-task bits.
        """
        m, done8 = self.n_tasks, done_t.view(np.int8)
        bits = done8[0].copy()
        for j in range(1, m):
            bits |= done8[j] << j
        key, done_pair, open_pair = bits.astype(np.int64), None, None
        if not inf_done:
            done_pair = np.concatenate([done_t] * self.n_agents)
            open_pair = ~done_pair
        # Runs of digits [a, p] summed as s_q q! / a! in int8 while (p + 1)! / a! <= 128 (mixed
        # int8 * int64 products are several times slower), then times a!.
        start = 1
        for p in range(1, self.pairs):
            before = flat[:p] <= flat[p]
            if not inf_done:
                before &= open_pair[:p]
                before |= done_pair[p]
            digit = before.view(np.int8).sum(0, dtype=np.int8)
            if p == start:
                group = digit
            else:
                digit *= np.int8(math.factorial(p) // math.factorial(start))
                group += digit
            if p + 1 == self.pairs or math.factorial(p + 2) > 128 * math.factorial(start):
                group = group.astype(np.int64)
                group *= math.factorial(start) << m
                key += group
                start = p + 1
        return key, open_pair

    @property
    def _summary_offset(self):
        return math.factorial(self.pairs) << self.n_tasks

    @property
    def _table_key(self):
        return (self.n_agents, self.n_tasks, self.thresholds,
                None if self.summary is None else self.summary.thresholds)

    def _table(self):
        """Return the code table of this encoding (built on first use, shared by equal ones)."""
        table = _TABLES.get(self._table_key)
        if table is None:
            table = _TABLES[self._table_key] = self._build_table()
        return table

    def _build_table(self):
        """Build ``code << ID_BITS | perm id`` of every sorted order and done set.

        Then (with the summary) of every order and near code with every task open; -1 where
        no state has that key.

        Order codes are stored times ``radix ** len(thresholds)``: the cuts are added.
        """
        n, m, pairs = self.n_agents, self.n_tasks, self.pairs
        size = self._summary_offset
        if self.summary is not None:
            size += math.factorial(pairs) * self.summary.near_codes
        table = np.full(size, -1, dtype=np.int64)
        above = max(self.thresholds, default=0.0) + 1.0     # no cost within a cut
        for bits in range(1 << m):
            done = np.array([bits >> j & 1 for j in range(m)], dtype=bool)
            open_pairs = [p for p in range(pairs) if not done[p % m]]
            orders = list(itertools.permutations(range(len(open_pairs))))
            orders = np.array(orders, dtype=float).reshape(len(orders), len(open_pairs))
            for part in np.array_split(orders, -(-len(orders) // 4096)):
                flat = np.zeros((pairs, len(part)))
                flat[open_pairs] = above + part.T
                done_b = np.broadcast_to(done, (len(part), m))
                key, _ = self._order_keys(flat, np.ascontiguousarray(done_b.T))
                if self.summary is not None and not done.any():
                    # The summary's entries: positions of the pairs in this order.
                    near = self.summary.near_codes
                    pos = flat.T.reshape(-1, n, m)
                    entries = self.summary.codes_of_orders(pos)
                    entries += self.order_states << ID_BITS
                    where = self._summary_offset + (key >> m)[:, None] * near + np.arange(near)
                    table[where] = entries
                    continue
                code, perm = self._order_batch(None, flat.T.reshape(-1, n, m), done_b)
                if (table[key] >= 0).any() or np.unique(key).size != key.size:
                    raise AssertionError('order table keys collide')
                table[key] = code << ID_BITS | perm_ids(perm)
        return table

    def _encode_batch_direct(self, alloc, costs, done):
        """:meth:`encode_batch` without tables (big problems, the relative summary)."""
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

    def decision_key(self, flat, done):
        """Return the sorted open pairs with the cuts sorted in among them, as bytes.

        That fixes the code and perm: the order, which pairs are open, and how many costs
        are within each cut (a cut sorts after the costs equal to it). With every task open
        and the rank summary, its bin edges instead of the cuts: with the order, they fix
        each agent's count within them, so its ranks, nearest agents and bins. ``flat`` is
        extended by the cut values (pass a list of your own).
        """
        if not self._keyed:
            return None
        done = tuple(done)
        ranked = self._ranked.get(done)
        if ranked is None:
            ranked = self._ranked[done] = self._ranked_items(done)
        flat += self._cut_values
        return bytes(sorted(ranked, key=flat.__getitem__))

    def _ranked_items(self, done):
        """Return the indices :meth:`decision_key` sorts: open pairs, then cuts (``pairs + k``)."""
        pairs, cuts = self.pairs, len(self.thresholds)
        items = [f for f in self._pair_range if not done[f % self.n_tasks]]
        if self.summary is not None and len(items) == pairs:
            return items + [pairs + cuts + k for k in range(len(self.summary_thresholds))]
        return items + [pairs + k for k in range(cuts)]

    def encode_keyed(self, key, alloc, costs, done):
        """Return :meth:`encode` of inputs whose :meth:`decision_key` is ``key`` (no sort)."""
        if self.summary is not None and True not in done:
            return self.encode(alloc, costs, done)
        pairs = self.pairs
        pattern = bytes(f for f in key if f < pairs)
        known = self._key_patterns.get(pattern)
        if known is None:
            # The pair order with the done pairs last, in index order (as if infinite).
            order = list(pattern) + [f for f in self._pair_range if done[f % self.n_tasks]]
            known = self._order_pattern(order, done)
            if len(self._key_patterns) < self.PATTERN_CACHE:
                self._key_patterns[pattern] = known
        code, perm = known
        within, count = {}, 0          # per cut, the pairs sorted before it
        for f in key:
            if f < pairs:
                count += 1
            else:
                within[f] = count
        for k in range(len(self.thresholds)):
            code = code * self.radix + within[pairs + k]
        return code, perm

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
