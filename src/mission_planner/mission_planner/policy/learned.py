# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The learned policy: masked argmax of a Q table, greedy in states never visited in training.

:class:`LearnedPolicy` implements :class:`~.protocol.Policy` and :class:`~.protocol.BatchPolicy`.
"""

import math

import numpy as np

from mission_planner.learning.action_space import ActionSpace, canonical_to_real
from mission_planner.policy.greedy import greedy_allocation, greedy_allocation_batch
from mission_planner.policy.protocol import DecisionInputs, DecisionTrace, NO_TRACE, PolicyBase


class LearnedPolicy(PolicyBase):
    """Masked argmax of a learned Q table; greedy in states never visited in training.

    The Q table holds only visited states (``keys``, sorted or not) with their Q rows. For the
    usual case (every agent available, no forbidden pair) the best allowed action and V(s) of
    every state are precomputed, so a decision is: encode in plain Python, one dict lookup,
    relabel. An unavailable agent or a forbidden pair takes the slow path: the mask is rebuilt
    and the argmax taken over the stored row.

    :param encoding: the :class:`~mission_planner.learning.encoding.Encoding` trained with.
    :param keys: ``(K,)`` state codes; :param q: ``(K, A)`` Q values (masked entries may hold
        anything); :param open_bits: ``(K,)`` open-task bits of every state (canonical slots).
    :param rules: the action-mask rules of training (``no_done``, ``no_dual``,
        ``work_conserving``).
    :param meta: free metadata (what the policy file stores).
    """

    name = 'learned'

    def __init__(self, encoding, keys, q, open_bits, rules, meta=None, best_action=None,
                 values=None):
        self.enc = encoding
        self.encoding = encoding.name
        self.n_agents, self.n_tasks = encoding.n_agents, encoding.n_tasks
        self.space = ActionSpace(self.n_agents, self.n_tasks)
        self.rules = dict(rules)
        self.meta = dict(meta or {})
        self.keys = np.asarray(keys, dtype=np.int64)
        self.q = np.asarray(q)
        self.open_bits = np.asarray(open_bits, dtype=np.int64)
        if self.q.shape != (self.keys.size, self.space.size):
            raise ValueError(f'Q table shape {self.q.shape} does not match {self.keys.size} '
                             f'states x {self.space.size} actions')
        if best_action is None or values is None:
            valid = self.space.masks(self.open_bits, **self.rules)
            masked = np.where(valid, self.q, -np.inf)
            best_action = np.argmax(masked, axis=-1)
            values = masked.max(-1) if self.keys.size else np.zeros(0)
        #: ``(K,)`` the allowed action of highest Q with every agent available, per state.
        self.best_action = np.asarray(best_action, dtype=np.int64)
        #: ``(K,)`` V(s) under the same mask.
        self.values = np.asarray(values, dtype=np.float64)
        self._row = dict(zip(self.keys.tolist(), range(self.keys.size)))
        order = np.argsort(self.keys, kind='stable')
        self._sorted_keys, self._sorted_rows = self.keys[order], order
        allocs = self.space.allocs
        self._best = [allocs[a] for a in self.best_action.tolist()]
        self._value = self.values.tolist()
        self._answers = {}
        self._answers_get = self._answers.get
        self._decision_key = encoding.decision_key
        # Whether the encoding has decision keys (probed on an all-done input).
        self._keyed = encoding.decision_key([0.0] * (self.n_agents * self.n_tasks),
                                            [True] * self.n_tasks) is not None
        # Frozen traces take a while to build: one per visited state, made on first use.
        self._traces = [None] * self.keys.size
        self._uses_alloc = encoding.name == 'paper'
        self.last = NO_TRACE
        self.decisions = 0
        self.fallbacks = 0

    @property
    def n_states_visited(self) -> int:
        return int(self.keys.size)

    def decide(self, inputs: DecisionInputs) -> np.ndarray:
        """Next allocation ``(n,)`` int64 (-1 none); sets :attr:`last`."""
        alloc, costs, done, available = inputs.alloc, inputs.costs, inputs.done, inputs.available
        # The usual case (every agent available, no forbidden pair) decided before for an
        # equivalent input is one lookup: under the encoding's decision key (it fixes the
        # state and relabelling, and is cheaper than the code) or else under both.
        self.decisions += 1
        usual = available is None or all(available)
        key = None
        if self._keyed:
            try:
                flat, done_l = costs.ravel().tolist(), done.tolist()
            except AttributeError:          # plain sequences instead of arrays
                flat, done_l = [float(c) for r in costs for c in r], [bool(d) for d in done]
            usual = usual and math.inf not in flat
            if usual:
                key = self._decision_key(flat, done_l)
                known = self._answers_get(key)
                if known is not None:
                    self.last = known[1]
                    return known[0].copy()
            m = self.n_tasks
            costs_l = [flat[i * m:(i + 1) * m] for i in range(self.n_agents)]
        else:
            try:
                costs_l, done_l = costs.tolist(), done.tolist()
            except AttributeError:
                costs_l, done_l = [list(r) for r in costs], [bool(d) for d in done]
            if usual:
                for r in costs_l:
                    if math.inf in r:
                        usual = False
                        break
        alloc_l = (alloc.tolist() if isinstance(alloc, np.ndarray) else list(alloc)) \
            if self._uses_alloc else None
        if key is None:
            code, perm = self.enc.encode(alloc_l, costs_l, done_l)
        else:
            code, perm = self.enc.encode_keyed(key, alloc_l, costs_l, done_l)
        if usual and key is None:
            key = (code, perm)
            known = self._answers_get(key)
            if known is not None:
                self.last = known[1]
                return known[0].copy()
        row = self._row.get(code)
        if row is None:
            self.fallbacks += 1
            self.last = DecisionTrace(code, math.nan, True)
            return greedy_allocation(costs, done, available)
        if not usual:
            return self._decide_masked(code, row, perm, costs, done, available)
        trace = self._traces[row]
        if trace is None:
            trace = self._traces[row] = DecisionTrace(code, self._value[row], False)
        self.last = trace
        # The answer only depends on the key: cached arrays, returned as copies.
        out = np.array([perm[j] if j >= 0 else -1 for j in self._best[row]], dtype=np.int64)
        if len(self._answers) < 100_000:
            self._answers[key] = (out, trace)
        return out.copy()

    def preview(self, inputs: DecisionInputs) -> np.ndarray:
        last, decisions, fallbacks = self.last, self.decisions, self.fallbacks
        try:
            return self.decide(inputs)
        finally:
            self.last, self.decisions, self.fallbacks = last, decisions, fallbacks

    def alternatives(self, inputs: DecisionInputs, alloc, k: int = 3) -> tuple:
        """Return ``('q', [(alloc, Q), ...])``: the ``k`` best allowed joint actions of the table.

        Empty in a state the table never visited. ``inputs`` are those the policy decided from.
        """
        costs, done = inputs.costs.tolist(), inputs.done.tolist()
        code, perm = self.enc.encode(inputs.alloc.tolist() if self._uses_alloc else None,
                                     costs, done)
        row = self._row.get(code)
        if row is None:
            return 'q', []
        ok = [True] * self.n_agents if inputs.available is None else inputs.available.tolist()
        avail_bits = sum(1 << i for i, a in enumerate(ok) if a)
        allowed = np.isfinite(np.asarray(inputs.costs)[:, list(perm)])
        valid = self.space.mask_one(int(self.open_bits[row]), avail_bits, allowed, **self.rules)
        q = np.where(valid, np.asarray(self.q[row], dtype=float), -np.inf)
        order = np.argsort(-q, kind='stable')[:k]
        return 'q', [([perm[j] if j >= 0 else -1 for j in self.space.allocs[a]], float(q[a]))
                     for a in order.tolist() if q[a] > -np.inf]

    def decide_batch(self, alloc, costs, done):
        """Decisions for a batch (every agent available): ``((B, n) alloc, (B,) fallback)``.

        The same table lookup as :meth:`decide` through the batched encoder; states never
        visited, and forbidden pairs, are decided by greedy.
        """
        codes, perm = self.enc.encode_batch(alloc, costs, done)
        pos = np.clip(np.searchsorted(self._sorted_keys, codes), 0, max(self.keys.size - 1, 0))
        found = self._sorted_keys[pos] == codes if self.keys.size else np.zeros(len(codes), bool)
        rows = self._sorted_rows[pos]
        out = canonical_to_real(self.space.table[self.best_action[rows]], perm)
        slow = ~found | ~np.isfinite(np.asarray(costs)).all((-1, -2))
        if slow.any():
            out[slow] = greedy_allocation_batch(np.asarray(costs)[slow], np.asarray(done)[slow])
        self.decisions += len(codes)
        self.fallbacks += int((~found).sum())
        return out, ~found

    def _decide_masked(self, code, row, perm, costs, done, available):
        """Slow path: some agent unavailable or some pair forbidden.

        Training saw every agent available, so joint actions that leave an agent idle may never
        have been tried. Every tried action is therefore projected onto what is possible now
        (unavailable agents and forbidden pairs set to none) and a possible action scores the
        best Q of the actions projecting onto it: "agent 1 does task j" is worth the best joint
        plan in which agent 1 does j. The best possible action under the masks wins.
        """
        n = self.n_agents
        space = self.space
        avail_bits = sum(1 << i for i in range(n) if available is None or available[i])
        real = np.asarray(costs, dtype=float)
        allowed = np.isfinite(real[:, list(perm)])
        table = space.table
        keep = ((avail_bits >> np.arange(n)) & 1).astype(bool)[None, :] & (table >= 0)
        keep &= allowed[np.arange(n)[None, :], np.clip(table, 0, None)]
        projected = np.where(keep, table, -1) + 1
        proj_index = projected @ ((self.n_tasks + 1) ** np.arange(n - 1, -1, -1))
        score = np.full(space.size, -np.inf)
        np.maximum.at(score, proj_index, self.q[row].astype(float))
        valid = space.mask_one(int(self.open_bits[row]), avail_bits, allowed, **self.rules)
        masked = np.where(valid, score, -np.inf)
        a = int(np.argmax(masked))
        if masked[a] == -np.inf:
            # Nothing tried in this state leads to an allowed action: greedy decides.
            self.fallbacks += 1
            self.last = DecisionTrace(code, math.nan, True)
            return greedy_allocation(costs, done, available)
        self.last = DecisionTrace(code, float(masked[a]), False)
        return np.array([perm[j] if j >= 0 else -1 for j in space.allocs[a]], dtype=np.int64)


# --- exact optimum ---------------------------------------------------------------------------
