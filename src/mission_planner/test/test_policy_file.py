# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Policy files: round trip, validation errors (one line naming the file), shipped policies."""

import json
import zipfile

import numpy as np
import pytest

from mission_planner.learning.policy_file import (
    DEFAULT_ENCODING,
    FORMAT_VERSION,
    load_policy,
    MAX_POLICY_BYTES,
    PolicyFileError,
    read_meta,
    save_policy,
    SHIPPED_ENCODINGS,
    shipped_policy_path,
)
from mission_planner.learning.qlearning import recipe, train
from mission_planner.policy.protocol import DecisionInputs


@pytest.fixture(scope='module')
def trained():
    res = train(recipe('paper', 2, 2, seed=3, total_steps=100_000))
    return res, res.policy({'training': {'seed': 3}})


@pytest.fixture
def saved(tmp_path, trained):
    return save_policy(tmp_path / 'p.npz', trained[1])


def _decisions(policy, n=300):
    rng = np.random.default_rng(0)
    out = []
    for _ in range(n):
        costs = rng.random((2, 2))
        done = rng.random(2) < 0.3
        costs[:, done] = 0.0
        out.append(policy.decide(DecisionInputs(np.array([-1, -1]), costs, done)).tolist())
    return out


def test_round_trip_keeps_decisions_and_metadata(saved, trained):
    _, policy = trained
    loaded = load_policy(saved, expect_agents=2, expect_tasks=2, expect_encoding='paper')
    assert _decisions(loaded) == _decisions(policy)
    np.testing.assert_array_equal(loaded.keys, policy.keys)
    np.testing.assert_allclose(loaded.values, policy.values, rtol=1e-6)
    meta = read_meta(saved)
    assert meta['format_version'] == FORMAT_VERSION
    assert meta['encoding'] == {'name': 'paper', 'n_agents': 2, 'n_tasks': 2,
                                'threshold': policy.enc.threshold}
    assert meta['rules'] == policy.rules and meta['training'] == {'seed': 3}
    assert meta['n_states'] == 729 and meta['n_actions'] == 9


def _expect_error(path, match, **kw):
    with pytest.raises(PolicyFileError) as info:
        load_policy(path, **kw)
    message = str(info.value)
    assert message.startswith(f'{path}: ') and '\n' not in message
    assert match in message
    return message


def test_missing_file(tmp_path):
    _expect_error(tmp_path / 'nope.npz', 'no such policy file')


def test_truncated_file(tmp_path, saved):
    data = saved.read_bytes()
    bad = tmp_path / 'truncated.npz'
    bad.write_bytes(data[:len(data) // 2])
    _expect_error(bad, 'corrupt or truncated')


def test_corrupt_file(tmp_path, saved):
    data = bytearray(saved.read_bytes())
    for k in range(200, 400):
        data[k] ^= 0xFF
    bad = tmp_path / 'corrupt.npz'
    bad.write_bytes(bytes(data))
    with pytest.raises(PolicyFileError) as info:
        load_policy(bad)
    assert str(info.value).startswith(f'{bad}: ')


def test_not_a_policy_file(tmp_path):
    path = tmp_path / 'other.npz'
    np.savez(path, x=np.zeros(3))
    _expect_error(path, 'missing')


def test_a_file_that_is_no_npz_archive_is_one_clear_line_without_numpy_advice(tmp_path):
    cases = {'text.npz': (b'hello\n', 'not an .npz archive'),
             'empty.npz': (b'', 'the file is empty')}
    np.save(tmp_path / 'array.npy', np.arange(3))
    np.save(tmp_path / 'objects.npy', np.array([{}], dtype=object))
    for name in ('array.npy', 'objects.npy'):
        cases[name] = ((tmp_path / name).read_bytes(), 'a single .npy array')
    for name, (data, problem) in cases.items():
        path = tmp_path / name
        path.write_bytes(data)
        message = _expect_error(path, f'not a policy file: {problem}')
        assert 'pickle' not in message and 'allow_pickle' not in message, message
    # An .npz of Python objects: refused by name, pickles are never loaded.
    objects = tmp_path / 'objects.npz'
    np.savez(objects, meta=np.array([{}], dtype=object),
             **{name: np.zeros(1) for name in ('keys', 'q', 'best_action', 'value',
                                               'open_bits')})
    message = _expect_error(objects, "not a policy file: 'meta' holds Python objects")
    assert 'allow_pickle' not in message


def _rewrite_meta(src, dst, **changes):
    with np.load(src) as npz:
        arrays = {k: npz[k] for k in npz.files}
    meta = json.loads(arrays.pop('meta').tobytes())
    meta.update(changes)
    np.savez_compressed(dst, meta=np.frombuffer(json.dumps(meta).encode(), np.uint8), **arrays)
    return dst


def test_wrong_format_version(tmp_path, saved):
    bad = _rewrite_meta(saved, tmp_path / 'v2.npz', format_version=2)
    _expect_error(bad, 'format version 2')


def test_checksum_mismatch(tmp_path, saved):
    with np.load(saved) as npz:
        arrays = {k: npz[k] for k in npz.files}
    arrays['best_action'] = (arrays['best_action'] + 1) % 9
    bad = tmp_path / 'tampered.npz'
    np.savez_compressed(bad, **arrays)
    _expect_error(bad, 'checksum')


def test_mismatched_problem_or_encoding(saved):
    _expect_error(saved, 'expected 2 agents x 3 tasks', expect_tasks=3)
    _expect_error(saved, 'expected 3 agents', expect_agents=3)
    _expect_error(saved, "expected 'order'", expect_encoding='order')


def test_npz_is_a_zip_with_the_documented_members(saved):
    with zipfile.ZipFile(saved) as z:
        names = sorted(n.removesuffix('.npy') for n in z.namelist())
    assert names == sorted(['meta', 'keys', 'q', 'best_action', 'value', 'open_bits'])


@pytest.mark.parametrize('encoding', SHIPPED_ENCODINGS)
@pytest.mark.parametrize('m', [1, 2, 3, 4])
def test_shipped_policies_load_and_are_small(encoding, m):
    path = shipped_policy_path(2, m, encoding)
    assert path is not None, f'no shipped {encoding} 2x{m}: run mission-planner ship'
    policy = load_policy(path, expect_agents=2, expect_tasks=m, expect_encoding=encoding)
    assert policy.n_states_visited > 0
    assert path.stat().st_size < 512 * 1024
    meta = read_meta(path)
    assert meta['training']['n_tasks'] == m and meta['training']['env_steps'] > 0


def test_default_encoding_is_shipped():
    assert DEFAULT_ENCODING in SHIPPED_ENCODINGS
    assert shipped_policy_path(2, 9, DEFAULT_ENCODING) is None


GOOD_GUIDED = {'preference': {'params': {'grid': 2}, 'world_size': 4.0, 'lessons': 1,
                              'tags_seen': [], 'weights': {'region:0,0': [0.0, 0.25]},
                              'forbid_steps': [[1, 0, {'region:0,0': 0.25}]]},
               'overrides': 0, 'forbids': 1, 'q_updates': 0}


@pytest.mark.parametrize('weights, problem', [
    ({'region:0,0': [float('nan'), 0.25]}, 'finite'),
    ([[0.0, 0.25]], 'weights'),
    ({'region:0,0': ['0.25', 0.0]}, 'numbers'),
    ({'region:0,0': 0.25}, 'numbers'),
    ({'region:0,0': [-1.0, 0.0]}, 'finite'),
])
def test_bad_guided_metadata_is_one_line(tmp_path, trained, weights, problem):
    guided = json.loads(json.dumps(GOOD_GUIDED))
    guided['preference']['weights'] = weights
    # Written with a checksum that covers it: only the content is wrong.
    path = save_policy(tmp_path / 'guided.npz', trained[1], guided=guided)
    message = _expect_error(path, 'guided')
    assert problem in message


def test_good_guided_metadata_loads_and_the_checksum_covers_it(tmp_path, trained):
    path = save_policy(tmp_path / 'guided.npz', trained[1], guided=GOOD_GUIDED)
    assert load_policy(path).meta['guided'] == GOOD_GUIDED
    forged = json.loads(json.dumps(GOOD_GUIDED))
    forged['preference']['weights']['region:0,0'] = [1.0, 0.0]
    bad = _rewrite_meta(path, tmp_path / 'forged.npz', guided=forged)
    _expect_error(bad, 'checksum mismatch')


def _npz_with(path, members: dict):
    """Write a zip of raw members (name -> bytes), as a crafted .npz would be."""
    with zipfile.ZipFile(path, 'w', zipfile.ZIP_DEFLATED) as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return path


def test_an_array_header_declaring_a_huge_array_is_refused_without_reading_it(tmp_path, saved):
    with zipfile.ZipFile(saved) as zf:
        members = {name: zf.read(name) for name in zf.namelist()}
    header = "{'descr': '<f2', 'fortran_order': False, 'shape': (1000000000, 100), }"
    header = header.ljust(118) + '\n'
    members['q.npy'] = b'\x93NUMPY\x01\x00' + len(header).to_bytes(2, 'little') + \
        header.encode() + b'\x00' * 64
    bad = _npz_with(tmp_path / 'huge.npz', members)
    message = _expect_error(bad, 'q.npy')
    assert 'declares' in message


def test_a_zip_bomb_is_refused_before_it_is_inflated(tmp_path, saved):
    bad = tmp_path / 'bomb.npz'
    with zipfile.ZipFile(saved) as src, zipfile.ZipFile(bad, 'w', zipfile.ZIP_DEFLATED) as zf:
        for name in src.namelist():
            if name != 'q.npy':
                zf.writestr(name, src.read(name))
        with zf.open('q.npy', 'w', force_zip64=True) as member:
            chunk = bytes(1 << 20)
            for _ in range(MAX_POLICY_BYTES // len(chunk) + 1):
                member.write(chunk)
    assert bad.stat().st_size < MAX_POLICY_BYTES // 100
    message = _expect_error(bad, 'q.npy')
    assert 'uncompressed' in message
