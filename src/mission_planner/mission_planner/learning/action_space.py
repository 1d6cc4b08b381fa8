# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Joint actions of ``n`` agents and ``m`` tasks, their index and the masks on them.

A joint action (docs/design.md) is the next allocation vector; its index is the mixed radix of
``alloc + 1`` over base ``m + 1``, agent 0 most significant. The paper's ``A_i in {0..m}`` is
``alloc + 1``. Q-table actions are in an encoding's canonical task labels:
:func:`canonical_to_real` converts them back.
"""

import numpy as np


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
