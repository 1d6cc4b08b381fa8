"""Reduced-state encodings (paper Table I and richer ones) and the joint-action index.

An encoding maps the live inputs of a decision, ``(alloc, costs, done)`` (costs in unit-square
units, see docs/design.md), to one integer state code. Two implementations of every encoding
agree bit for bit (tested): :meth:`Encoding.encode_batch` (numpy, the trainer) and
:meth:`Encoding.encode` (plain Python ints and floats, a live decision in a few microseconds).

Encodings may relabel the tasks into a *canonical order* (equivalent states share one Q row):
both methods then also return ``perm`` with ``perm[c]`` = the real task in canonical slot ``c``;
open tasks come first. Q-table actions are in canonical labels; :func:`canonical_to_real`
converts them back.

Joint actions (docs/design.md): the next allocation vector, index = mixed radix of ``alloc + 1``
over base ``m + 1``, agent 0 most significant. The paper's ``A_i in {0..m}`` is ``alloc + 1``.
"""

import bisect
import math

import numpy as np

ENCODING_NAMES = ('paper', 'order', 'rank', 'relative')


# --- joint actions ----------------------------------------------------------------------------

def n_actions(n_agents: int, n_tasks: int) -> int:
    return (n_tasks + 1) ** n_agents


def action_index(alloc, n_tasks: int) -> int:
    """Index of the joint action ``alloc`` (sequence of -1..m-1)."""
    index = 0
    for a in alloc:
        index = index * (n_tasks + 1) + int(a) + 1
    return index


def action_table(n_agents: int, n_tasks: int) -> np.ndarray:
    """Return ``(A, n)`` int64: the allocation of every joint action, in index order."""
    base = n_tasks + 1
    idx = np.arange(n_actions(n_agents, n_tasks))
    digits = [(idx // base ** (n_agents - 1 - i)) % base for i in range(n_agents)]
    return np.stack(digits, axis=-1).astype(np.int64) - 1


class ActionSpace:
    """The joint actions of ``n`` agents and ``m`` tasks and the masks on them.

    Masks (all optional, see :meth:`masks`): ``no_done`` (never a done task), ``no_dual`` (never
    two agents on one task) and ``work_conserving`` (allocate as many agents as the other rules
    allow: no agent idles while an open task is unallocated). An unavailable agent always gets
    -1. ``usage`` holds per action the bitmask of tasks used, ``agents`` the bitmask of agents
    allocated, so a mask is a few integer operations per (state, action).
    """

    def __init__(self, n_agents: int, n_tasks: int):
        self.n, self.m = n_agents, n_tasks
        self.size = n_actions(n_agents, n_tasks)
        self.table = action_table(n_agents, n_tasks)
        self.allocs = [tuple(int(x) for x in row) for row in self.table]
        usage = np.zeros(self.size, dtype=np.int64)
        agents = np.zeros(self.size, dtype=np.int64)
        for a, row in enumerate(self.allocs):
            for i, j in enumerate(row):
                if j >= 0:
                    usage[a] |= 1 << j
                    agents[a] |= 1 << i
        self.usage = usage
        self.agents = agents
        self.n_alloc = (self.table >= 0).sum(-1)
        self.dual_free = np.array([len({j for j in r if j >= 0}) == sum(j >= 0 for j in r)
                                   for r in self.allocs])

    def masks(self, open_bits, avail_bits=None, allowed=None, *, no_done=True, no_dual=True,
              work_conserving=False) -> np.ndarray:
        """``(B, A)`` bool of allowed actions.

        :param open_bits: ``(B,)`` int64, bit ``c`` set when (canonical) task ``c`` is open.
        :param avail_bits: ``(B,)`` int64 bits of available agents (None = all).
        :param allowed: ``(B, n, m)`` bool feasible agent-task pairs (None = all).
        """
        open_bits = np.asarray(open_bits, dtype=np.int64)
        valid = np.ones((open_bits.shape[0], self.size), dtype=bool)
        if no_done:
            valid &= (self.usage[None, :] & ~open_bits[:, None]) == 0
        if no_dual:
            valid &= self.dual_free[None, :]
        if avail_bits is not None:
            valid &= (self.agents[None, :] & ~np.asarray(avail_bits)[:, None]) == 0
        if allowed is not None:
            allowed = np.asarray(allowed, dtype=bool)
            rows = np.arange(self.n)
            pair_ok = allowed[:, rows[None, :], np.clip(self.table, 0, None)]  # (B, A, n)
            valid &= (pair_ok | (self.table[None] < 0)).all(-1)
        if work_conserving:
            count = np.where(valid, self.n_alloc[None, :], -1)
            valid &= count == count.max(-1, keepdims=True)
        return valid

    def rule_tables(self, **rules):
        """Mask tables per open-task bitmask (all agents available, no forbidden pair).

        Returns ``(valid (2^m, A) bool, penalty (2^m, A) 0 / -inf, choices (2^m, A) allowed
        actions first, count (2^m,))``, cached: the trainer looks masks up instead of building
        them.
        """
        key = tuple(sorted(rules.items()))
        cache = self.__dict__.setdefault('_rule_tables', {})
        if key not in cache:
            bits = np.arange(2 ** self.m, dtype=np.int64)
            valid = self.masks(bits, **rules)
            penalty = np.where(valid, 0.0, -np.inf)
            choices = np.argsort(~valid, axis=-1, kind='stable')
            cache[key] = (valid, penalty, choices, valid.sum(-1))
        return cache[key]

    def mask_one(self, open_bits: int, avail_bits=None, allowed=None, **rules) -> np.ndarray:
        allowed = None if allowed is None else np.asarray(allowed)[None]
        avail = None if avail_bits is None else np.array([avail_bits])
        return self.masks(np.array([open_bits]), avail, allowed, **rules)[0]


def canonical_to_real(alloc_c, perm):
    """Map canonical task labels (-1 none) to real ones; numpy, broadcasts over a batch."""
    alloc_c = np.asarray(alloc_c)
    real = np.take_along_axis(np.asarray(perm), np.clip(alloc_c, 0, None), -1)
    return np.where(alloc_c >= 0, real, -1)


def open_bits_of(done, perm=None) -> np.ndarray:
    """``(B,)`` int64 bitmask of open tasks in (canonical) slot order."""
    done = np.asarray(done, dtype=bool)
    if perm is not None:
        done = np.take_along_axis(done, perm, -1)
    weights = np.int64(1) << np.arange(done.shape[-1], dtype=np.int64)
    return ((~done) * weights).sum(-1)


# --- encodings ----------------------------------------------------------------------------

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

    def levels_batch(self, costs, done):
        costs = np.asarray(costs, dtype=float)
        lv = np.where(costs <= self.threshold, 1, 2)
        return np.where(np.asarray(done, dtype=bool)[..., None, :], 0, lv)

    def encode_batch(self, alloc, costs, done):
        costs = np.asarray(costs, dtype=float)
        # Levels as floats, 2 - near, zeroed where done; a float matmul is exact here (codes
        # stay far below 2**53) and much faster than an integer one.
        lv = (2.0 - (costs <= self.threshold)) * ~np.asarray(done, dtype=bool)[:, None, :]
        code = lv.reshape(len(costs), -1) @ self._level_weights_f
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


def _bin(value, thresholds):
    """Index of the first threshold >= value (len(thresholds) if none): plain Python."""
    for k, thr in enumerate(thresholds):
        if value <= thr:
            return k
    return len(thresholds)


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


class RelativeEncoding(Encoding):
    """Who should take which task: nearest agent, its lead, every agent's rank of the task.

    Per open task: the nearest agent and by how much (relative levels) and every agent's
    distance rank of the task; tasks in order of agent 0's advantage.

    For two agents A, B and task costs ``a_j, b_j`` the tasks are sorted by ``a_j - b_j`` (most
    A-ish first: the order along which the optimum splits the tasks between the agents); each
    task's digit holds the nearest agent, whether it is nearer by more than ``margins``, and the
    task's rank among A's and among B's open tasks. The state keeps what greedy uses (every
    agent's nearest task and who is nearest to it) plus the contest information greedy
    ignores: how clear-cut each task's owner is and how the two agents' preferences interleave.
    In general the sort key is ``c_0j - min_{i>0} c_ij``.

    :param margins: bin edges of the lead of the nearest agent over the second nearest.
    """

    name = 'relative'
    canonical = True
    DEFAULT_MARGINS = (0.185,)

    def __init__(self, n_agents, n_tasks, margins=DEFAULT_MARGINS):
        super().__init__(n_agents, n_tasks)
        self.margins = tuple(float(t) for t in margins)
        n, m = self.n_agents, self.n_tasks
        self.n_margin_bins = len(self.margins) + 1 if n > 1 else 1
        self.rank_radix = m ** n
        self.radix = 1 + n * self.n_margin_bins * self.rank_radix
        self.n_states = self.radix ** m
        if self.n_states >= 2 ** 62:
            raise ValueError(f'relative encoding of {n} x {m} does not fit int64')
        self._weights = self.radix ** np.arange(m - 1, -1, -1, dtype=np.int64)
        self._margins = np.array(self.margins)

    def params(self):
        return {'margins': list(self.margins)}

    def encode_batch(self, alloc, costs, done):
        costs = np.asarray(costs, dtype=float)
        done = np.asarray(done, dtype=bool)
        b, n, m = costs.shape
        idx = np.arange(m)
        # rank[b, i, j]: open tasks before j for agent i (ties by index).
        ci, ck = costs[:, :, :, None], costs[:, :, None, :]
        before = (ck < ci) | ((ck == ci) & (idx[None, :] < idx[:, None]))
        rank = (before & ~done[:, None, None, :]).sum(-1)
        ranks = np.zeros((b, m), dtype=np.int64)
        for i in range(n):
            ranks = ranks * m + rank[:, i]
        nearest = np.argmin(costs, axis=1)
        if n > 1:
            ordered = np.sort(costs, axis=1)
            with np.errstate(invalid='ignore'):
                lead = ordered[:, 1] - ordered[:, 0]
            lead = np.where(np.isnan(lead), np.inf, lead)
            lead_bin = np.searchsorted(self._margins, lead, side='left')
            with np.errstate(invalid='ignore'):
                key = costs[:, 0] - costs[:, 1:].min(axis=1)
            key = np.where(np.isnan(key), 0.0, key)
        else:
            lead_bin = np.zeros((b, m), dtype=np.int64)
            key = costs[:, 0]
        digit = 1 + (nearest * self.n_margin_bins + lead_bin) * self.rank_radix + ranks
        digit = np.where(done, 0, digit)
        # Open tasks by key, then done tasks; ties by index (lexsort is stable).
        perm = np.lexsort((np.where(done, 0.0, key), done), axis=-1)
        code = np.take_along_axis(digit, perm, -1) @ self._weights
        return code, perm

    def encode(self, alloc, costs, done):
        n, m = self.n_agents, self.n_tasks
        margins = self.margins
        open_tasks = [j for j in range(m) if not done[j]]
        keys = []
        digits = [0] * m
        for j in open_tasks:
            ranks = 0
            best, second, nearest = math.inf, math.inf, 0
            for i in range(n):
                row = costs[i]
                cj = row[j]
                rank = 0
                for k in open_tasks:
                    ck = row[k]
                    if ck < cj or (ck == cj and k < j):
                        rank += 1
                ranks = ranks * m + rank
                if cj < best:
                    best, second, nearest = cj, best, i
                elif cj < second:
                    second = cj
            if n > 1:
                lead = second - best
                if lead != lead:  # inf - inf
                    lead = math.inf
                lead_bin = _bin(lead, margins)
                other = min(costs[i][j] for i in range(1, n))
                key = costs[0][j] - other
                if key != key:
                    key = 0.0
            else:
                lead_bin, key = 0, costs[0][j]
            digits[j] = 1 + (nearest * self.n_margin_bins + lead_bin) * self.rank_radix + ranks
            keys.append((key, j))
        keys.sort()
        perm = [j for _, j in keys] + [j for j in range(m) if done[j]]
        code = 0
        radix = self.radix
        for j in perm:
            code = code * radix + digits[j]
        return code, tuple(perm)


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


_REGISTRY = {'paper': PaperEncoding, 'rank': RankEncoding, 'relative': RelativeEncoding,
             'order': OrderEncoding}


def make_encoding(name: str, n_agents: int, n_tasks: int, **params) -> Encoding:
    """Build a registered encoding by name (``params`` as in :meth:`Encoding.params`)."""
    try:
        cls = _REGISTRY[name]
    except KeyError:
        raise ValueError(f'unknown encoding {name!r}; known: {", ".join(_REGISTRY)}') from None
    return cls(n_agents, n_tasks, **params)


def encoding_from_meta(meta: dict) -> Encoding:
    meta = dict(meta)
    return make_encoding(meta.pop('name'), meta.pop('n_agents'), meta.pop('n_tasks'), **meta)
