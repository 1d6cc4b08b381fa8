# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Encodings: paper index bijection, batch/scalar agreement, canonical order, actions, masks."""

import itertools

import numpy as np
import pytest

from mission_planner.learning.encoding import (
    action_index,
    action_table,
    ActionSpace,
    canonical_to_real,
    encoding_from_meta,
    ENCODING_NAMES,
    make_encoding,
    n_actions,
    open_bits_of,
    OrderEncoding,
    PaperEncoding,
)
from mission_planner.learning.encoding.base import perm_ids, perms_of_ids


@pytest.mark.parametrize('m, states, actions', [(1, 36, 4), (2, 729, 9), (3, 11664, 16),
                                                (4, 164025, 25)])
def test_paper_counts_match_table3(m, states, actions):
    enc = PaperEncoding(2, m)
    assert enc.n_states == states
    assert n_actions(2, m) == actions
    assert enc.dense


@pytest.mark.parametrize('n, m', [(1, 1), (2, 1), (2, 2), (2, 3), (2, 4), (3, 2)])
def test_paper_index_is_a_bijection_over_the_whole_table(n, m):
    enc = PaperEncoding(n, m)
    alloc, levels = enc.decode_all()
    assert alloc.min() == -1 and alloc.max() == m - 1
    assert levels.min() == 0 and levels.max() == 2
    idx = enc.index(alloc, levels)
    np.testing.assert_array_equal(idx, np.arange(enc.n_states))
    # Distinct (alloc, levels) for distinct indices: the rows are all different.
    rows = np.concatenate([alloc, levels.reshape(len(alloc), -1)], axis=1)
    assert np.unique(rows, axis=0).shape[0] == enc.n_states
    # The scalar decoder agrees on a sample, and rejects out-of-range indices.
    for code in np.linspace(0, enc.n_states - 1, 50).astype(int):
        a, lv = enc.decode(int(code))
        np.testing.assert_array_equal(a, alloc[code])
        np.testing.assert_array_equal(lv, levels[code])
    with pytest.raises(ValueError):
        enc.decode(enc.n_states)


def test_paper_levels_use_done_flags_not_zero_cost():
    enc = PaperEncoding(2, 2, threshold=0.3)
    costs = [[0.0, 0.5], [0.2, 0.3]]
    # Task 0 is open with cost 0 for agent 0: near (1), not done (0).
    code, perm = enc.encode([-1, 0], costs, [False, False])
    alloc, levels = enc.decode(code)
    np.testing.assert_array_equal(alloc, [-1, 0])
    np.testing.assert_array_equal(levels, [[1, 2], [1, 1]])
    assert perm == (0, 1)
    # Done task -> level 0 for every agent whatever its cost.
    code, _ = enc.encode([1, -1], [[0.9, 0.0], [0.9, 0.1]], [False, True])
    np.testing.assert_array_equal(enc.decode(code)[1], [[2, 0], [2, 0]])


def _random_inputs(rng, b, n, m):
    costs = rng.random((b, n, m)) * 0.8
    costs[::7, 0, 0] = costs[::7, -1, 0]          # ties between agents
    costs[::13] = 0.1                              # all equal
    costs[::11, 0, :] = np.inf                     # forbidden pairs
    done = rng.random((b, m)) < 0.3
    done[::5] = False
    costs = np.where(done[:, None, :], 0.0, costs)
    alloc = rng.integers(-1, m, (b, n))
    return alloc, costs, done


CASES = [(name, n, m) for name in ENCODING_NAMES for n, m in [(1, 3), (2, 1), (2, 2), (2, 3),
                                                               (2, 4), (3, 3)]]


@pytest.mark.parametrize('name, n, m', CASES)
def test_batch_and_scalar_encoders_agree(name, n, m):
    enc = make_encoding(name, n, m)
    alloc, costs, done = _random_inputs(np.random.default_rng(n * 10 + m), 400, n, m)
    codes, perm = enc.encode_batch(alloc, costs, done)
    open_bits = enc.open_bits_batch(done)
    assert codes.dtype == np.int64 and perm.shape == (400, m)
    assert (codes >= 0).all() and (codes < enc.n_states).all()
    for k in range(400):
        code, p = enc.encode(alloc[k].tolist(), costs[k].tolist(), done[k].tolist())
        assert code == codes[k]
        assert p == tuple(perm[k])
        assert sorted(p) == list(range(m))
        assert open_bits[k] == sum(1 << c for c, j in enumerate(p) if not done[k, j])
    np.testing.assert_array_equal(open_bits, open_bits_of(done, perm))


@pytest.mark.parametrize('name', ['order', 'rank', 'relative'])
def test_canonical_encodings_do_not_depend_on_task_labels(name):
    rng = np.random.default_rng(3)
    enc = make_encoding(name, 2, 4)
    for _ in range(200):
        costs = rng.random((2, 4))
        done = rng.random(4) < 0.3
        costs[:, done] = 0.0
        relabel = rng.permutation(4)
        code, perm = enc.encode([-1, -1], costs.tolist(), done.tolist())
        code2, perm2 = enc.encode([-1, -1], costs[:, relabel].tolist(),
                                  done[relabel].tolist())
        assert code == code2
        # Canonical slot c is the same physical task in both labellings (open slots).
        for c in range(int((~done).sum())):
            assert relabel[perm2[c]] == perm[c]
        # Open tasks come first.
        assert all(not done[j] for j in perm[:int((~done).sum())])


def test_order_encoding_holds_the_cost_order_and_cuts():
    enc = make_encoding('order', 2, 2, thresholds=[0.185])
    a, _ = enc.encode([-1, -1], [[0.1, 0.5], [0.3, 0.2]], [False, False])
    b, _ = enc.encode([-1, -1], [[0.1, 0.5], [0.2, 0.3]], [False, False])
    c, _ = enc.encode([-1, -1], [[0.15, 0.5], [0.3, 0.2]], [False, False])
    d, _ = enc.encode([-1, -1], [[0.2, 0.5], [0.3, 0.25]], [False, False])
    assert a != b          # agent 1 prefers another task
    assert a == c          # same order, same cut
    assert a != d          # same order, nothing within one step any more


def test_encoding_meta_round_trip():
    for name in ENCODING_NAMES:
        enc = make_encoding(name, 2, 3)
        again = encoding_from_meta(enc.to_meta())
        assert type(again) is type(enc) and again.params() == enc.params()
    with pytest.raises(ValueError, match='unknown encoding'):
        make_encoding('nope', 2, 2)
    with pytest.raises(ValueError):
        make_encoding('order', 3, 5)   # does not fit int64: refused, not overflowed


def test_action_index_is_mixed_radix_agent0_first():
    table = action_table(2, 3)
    assert table.shape == (16, 2)
    for a, row in enumerate(table):
        assert action_index(row, 3) == a
    assert action_index([-1, -1], 3) == 0
    assert action_index([0, -1], 3) == 4       # agent 0 is the most significant digit
    assert action_index([-1, 2], 3) == 3


def test_masks():
    space = ActionSpace(2, 3)
    allocs = space.table
    all_open = 0b111
    valid = space.mask_one(all_open, no_done=True, no_dual=True)
    dual = (allocs[:, 0] >= 0) & (allocs[:, 0] == allocs[:, 1])
    assert not valid[dual].any() and valid[~dual].all()
    # Task 1 done: never allocated.
    valid = space.mask_one(0b101, no_done=True, no_dual=False)
    assert not valid[(allocs == 1).any(-1)].any()
    # Work conserving with 3 open tasks: both agents allocated.
    valid = space.mask_one(all_open, work_conserving=True)
    assert ((allocs[valid] >= 0).all(-1)).all() and valid.sum() == 6
    # One open task: exactly one agent on it.
    valid = space.mask_one(0b010, work_conserving=True)
    assert sorted(map(tuple, allocs[valid])) == [(-1, 1), (1, -1)]
    # Agent 0 unavailable: always -1, the other still allocated.
    valid = space.mask_one(all_open, avail_bits=0b10, work_conserving=True)
    assert (allocs[valid, 0] == -1).all() and (allocs[valid, 1] >= 0).all()
    # Forbidden pair (agent 1, task 2).
    allowed = np.ones((2, 3), dtype=bool)
    allowed[1, 2] = False
    valid = space.mask_one(all_open, allowed=allowed)
    assert not valid[allocs[:, 1] == 2].any()
    # The cached per-open-bits tables agree with masks().
    tables = space.rule_tables(no_done=True, no_dual=True, work_conserving=True)
    np.testing.assert_array_equal(
        tables[0], space.masks(np.arange(8), no_done=True, no_dual=True, work_conserving=True))


def test_canonical_to_real():
    perm = np.array([[2, 0, 1]])
    np.testing.assert_array_equal(canonical_to_real(np.array([[0, -1]]), perm), [[2, -1]])
    np.testing.assert_array_equal(canonical_to_real(np.array([[1, 2]]), perm), [[0, 1]])


@pytest.mark.parametrize('n, m, params', [
    (2, 1, {}), (2, 2, {}), (2, 3, {}), (2, 4, {}), (2, 4, {'summary_above': 0}),
    (2, 3, {'summary_above': 2}), (3, 2, {}), (2, 4, {'thresholds': [0.1, 0.3, 0.6]}),
    (2, 4, {'summary_thresholds': [0.3]})])
def test_order_tables_give_the_direct_codes(n, m, params):
    # The batch table path (the sorted order as a factorial number indexes a table, the
    # summary's entries by the order and its near counts) against the direct comparisons,
    # on a batch big enough to take it: ties, done tasks, every task open.
    enc = make_encoding('order', n, m, **params)
    assert enc._table_path
    alloc, costs, done = _random_inputs(np.random.default_rng(7), OrderEncoding.TABLE_BATCH,
                                        n, m)
    finite = np.where(np.isinf(costs), 0.45, costs)
    for batch in (finite, costs):       # forbidden pairs take the direct path
        expected = enc._encode_batch_direct(alloc, batch, done)
        codes, perm = enc.encode_batch(alloc, batch, done)
        np.testing.assert_array_equal(codes, expected[0])
        np.testing.assert_array_equal(perm, expected[1])
        codes, ids = enc.encode_batch_ids(alloc, batch, done)
        np.testing.assert_array_equal(codes, expected[0])
        np.testing.assert_array_equal(perms_of_ids(ids, m), expected[1])


def test_perm_ids_round_trip():
    perms = np.array(list(itertools.permutations(range(4))))
    ids = perm_ids(perms)
    assert ids.dtype == np.int64 and len(set(ids.tolist())) == len(perms)
    np.testing.assert_array_equal(perms_of_ids(ids, 4), perms)


@pytest.mark.parametrize('n, m, params', [(2, 2, {}), (2, 3, {}), (2, 4, {}),
                                          (2, 4, {'summary_above': 0}), (3, 2, {})])
def test_order_decision_key_fixes_the_code_and_perm(n, m, params):
    # Live decisions answer from a cache under the key: inputs sharing a key must share the
    # encoding. Costs on a coarse grid (ties, values across every cut) share keys often.
    enc = make_encoding('order', n, m, **params)
    rng = np.random.default_rng(n * 10 + m)
    seen = {}
    for _ in range(4000):
        costs = rng.integers(0, 5, (n, m)) * 0.09
        done = rng.random(m) < 0.3
        key = enc.decision_key(costs.ravel().tolist(), done.tolist())
        assert key is not None
        code = enc.encode([-1] * n, costs.tolist(), done.tolist())
        assert seen.setdefault(key, code) == code
        assert enc.encode_keyed(key, [-1] * n, costs.tolist(), done.tolist()) == code
    assert len(seen) < 3500
    assert make_encoding('order', 2, 4, summary='relative').decision_key(
        costs.ravel().tolist(), [False] * 4) is None
