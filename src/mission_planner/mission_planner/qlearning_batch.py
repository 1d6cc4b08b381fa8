# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Parts of the batched trainer (:func:`~.qlearning.train`): n-step ring, merges, relabels."""

import numpy as np

from mission_planner.action_space import ActionSpace


class NStepRing:
    """Per-env ring of the last ``n`` (state, action) with their discounted reward sums.

    Every env pushes once per batch, so all entries of one slot were written in the same batch
    and share one age: the age is kept per slot, the discounts ``gamma^k`` come from a table
    and an entry no longer valid (its episode ended) keeps stale values until its slot is
    written again.
    """

    def __init__(self, n, num_envs, gamma):
        self.n, self.gamma = n, gamma
        self.rows = np.zeros((n, num_envs), dtype=np.int64)
        self.act = np.zeros((n, num_envs), dtype=np.int64)
        self.ret = np.zeros((n, num_envs))
        self.valid = np.zeros((n, num_envs), dtype=bool)
        self.age = [0] * n
        # The discounts as numpy computes gamma ** age over an int64 array (same bits).
        self.discount = (gamma ** np.arange(n + 1, dtype=np.int64)).tolist()
        self.slot = 0

    def push(self, rows, action, reward, terminal, ended, next_v, batch, terminal_at=None):
        """Add this step; return ``(rows, actions, targets)`` of the entries now due.

        An entry is due when it holds n rewards or its episode just ended (terminal: no
        bootstrap; cut by the step cap: bootstrap). Entries come out slot by slot, envs in
        order within a slot. With ``action`` None, ``rows`` may be any per-env key (the
        trainer's row-action keys) and the actions returned are None. ``terminal_at``, the
        indices of ``terminal`` if known, saves a pass.
        """
        n, k, age, discount = self.n, self.slot, self.age, self.discount
        scaled = np.empty(reward.shape)
        for s in range(n):
            # Older entries gain this reward at their discount (slot k is about to be reused:
            # its entries were all due last batch).
            if s != k and age[s]:
                self.ret[s] += np.multiply(reward, discount[age[s]], out=scaled)
                age[s] += 1
        self.rows[k], self.ret[k], age[k] = rows, reward, 1
        if action is not None:
            self.act[k] = action
        self.valid[k] = True
        self.slot = (k + 1) % n
        boot = zero_where(terminal if terminal_at is None else terminal_at, next_v)
        any_ended = ended.any()
        out_rows, out_act, out_target = [], [], []
        for s in range(n):
            full = age[s] >= n
            # A young slot has nothing due unless an episode ended (slot k always goes in:
            # the outputs are never empty lists).
            if not age[s] or not (full or any_ended or s == k):
                continue
            due = self.valid[s] if full else self.valid[s] & ended
            idx = np.flatnonzero(due[:batch])
            out_rows.append(self.rows[s].take(idx, mode='clip'))
            if action is not None:
                out_act.append(self.act[s].take(idx, mode='clip'))
            if full:
                # Nearly every env is due: ret + gamma^age V over the whole row, then one
                # gather (the same sums).
                target = np.multiply(boot, discount[age[s]], out=scaled)
                target += self.ret[s]
                target = target.take(idx, mode='clip')
                self.valid[s, :batch] = False
            else:
                target = boot.take(idx, mode='clip')
                target *= discount[age[s]]
                target += self.ret[s].take(idx, mode='clip')
            out_target.append(target)
        # Entries of an ended episode never carry over into the next one (this also retires
        # the due entries of the younger slots).
        if any_ended:
            self.valid &= ~ended
        return (np.concatenate(out_rows), np.concatenate(out_act) if out_act else None,
                np.concatenate(out_target))


def zero_where(cond, values):
    """``np.where(cond, 0.0, values)`` for finite ``values`` (faster; ``cond`` may be indices).

    The values as ``values * ~cond + 0.0`` gave them: adding 0.0 turns ``-0.0`` into ``0.0``
    (the same bits).
    """
    out = values + 0.0
    out[cond] = 0.0
    return out


def relabel_table(space: ActionSpace) -> np.ndarray:
    """``(n, m^m A)``: agent ``i``'s real task under perm id ``p`` and action ``a`` at ``p A + a``.

    Perm ids as :func:`~.encoding_base.perm_ids` (mixed radix base ``m``), -1 for none.
    """
    m = space.m
    ids = np.arange(m ** m)
    perm = np.stack([ids // m ** (m - 1 - c) % m for c in range(m)], -1)      # (m^m, m)
    alloc = space.table.T                                                       # (n, A)
    real = np.where(alloc[:, None, :] >= 0,
                    perm[:, np.clip(alloc, 0, None)].transpose(1, 0, 2), -1)     # (n, m^m, A)
    return real.reshape(space.n, -1)


class UpdateMerger:
    """Merges the duplicate keys of a batch in passes over the batch only.

    No sort, no pass over the key space: a scratch array over the key space records, per
    key, one position holding it (whichever store lands last); the positions that find
    themselves there are the representatives.
    """

    def __init__(self):
        self._stamp = np.zeros(0, dtype=np.int32)

    def unique(self, key, key_space):
        """Return ``(first, rep)``: the representatives' positions, and per element its own.

        Distinct keys come in no particular order.
        """
        if self._stamp.size < key_space:
            self._stamp = np.zeros(max(key_space, 2 * self._stamp.size), dtype=np.int32)
        pos = np.arange(key.size, dtype=np.int32)
        self._stamp[key] = pos
        rep = self._stamp.take(key, mode='clip')
        return np.flatnonzero(rep == pos), rep

    def merge(self, key, target, key_space):
        """Return the unique keys, their counts and mean targets (sums in input order)."""
        first, rep = self.unique(key, key_space)
        slot = np.empty(key.size, dtype=np.int64)
        slot[first] = np.arange(first.size)
        which = slot.take(rep, mode='clip')
        cnt = np.bincount(which, minlength=first.size)
        total = np.bincount(which, weights=target, minlength=first.size)
        return key.take(first, mode='clip'), cnt, total / cnt
