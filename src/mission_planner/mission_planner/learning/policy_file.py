# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Policy files: a learned Q table and everything needed to use it, in one ``.npz``.

Format version 1 (``numpy.savez_compressed``, loaded with ``allow_pickle=False``):

``meta``
    uint8 bytes of a UTF-8 JSON object: ``format`` (``"mission-planner-policy"``),
    ``format_version`` (1), ``n_agents``, ``n_tasks``, ``n_actions``, ``encoding`` (name and
    parameters, e.g. thresholds), ``rules`` (action masks), ``n_states`` (nominal),
    ``n_states_visited``, ``q_dtype``, ``training`` (the Q-learning hyperparameters, rewards,
    seed, steps, seconds) and ``checksum`` (SHA-256 over the arrays below).
``keys``
    ``(K,)`` int64, strictly increasing state codes of the states visited in training.
``q``
    ``(K, A)`` float16 Q values (``-inf`` for actions never tried); read on the slow path only
    (an unavailable agent or a forbidden pair).
``best_action``
    ``(K,)`` uint8/uint16, the allowed action of highest Q with every agent available (exact,
    computed from the float64 table before rounding ``q``).
``value``
    ``(K,)`` float32, V(s) under the same mask.
``open_bits``
    ``(K,)`` uint16, the open tasks of each state (canonical slots).

Loading validates everything and raises :class:`PolicyFileError` with a one-line message
``<path>: <problem>``: before anything is inflated, what the archive declares (at most
:data:`MAX_POLICY_BYTES` uncompressed, each array's header within its member: no zip bomb, no
header declaring a huge array); then the checksum, which covers the ``guided`` metadata too,
and that metadata itself (:func:`~mission_planner.guided.format.guided_problem`).

**Versioned (guided) policies.** A policy the operator's overrides adapted
(:mod:`mission_planner.guided.reward`) is written by :func:`save_versioned` as a new file
``<base>.guided-<N>.npz`` (``order_2x3.guided-1.npz``: ``N`` the next free number in the
directory, ``<base>`` the file it was adapted from without any ``.guided-<N>``), with the
learned preference term in the metadata's ``guided``. It never overwrites a file (exclusive
create) and never writes into the shipped policies' directory.
"""

import hashlib
import json
from pathlib import Path
import re
import zipfile
import zlib

import numpy as np

from mission_planner.guided.format import guided_problem
from mission_planner.learning.encoding import encoding_from_meta, n_actions
from mission_planner.policy.learned import LearnedPolicy

FORMAT = 'mission-planner-policy'
FORMAT_VERSION = 1
#: Encodings shipped in the package for 2 agents x 1..4 tasks.
SHIPPED_ENCODINGS = ('paper', 'order')
#: The best shipped encoding: what the planner node loads by default.
DEFAULT_ENCODING = 'order'
SHIPPED_DIR = Path(__file__).resolve().parents[1] / 'shipped_policies'
_ARRAYS = ('keys', 'q', 'best_action', 'value', 'open_bits')
#: How a zip archive (an .npz) and a single .npy array begin.
_ZIP_MAGIC = b'PK'
#: ``<base>.guided-<N>.npz``: the name of a versioned (guided) policy file.
_GUIDED = re.compile(r'^(?P<base>.+?)\.guided-(?P<version>\d+)\.npz$')
_NPY_MAGIC = b'\x93NUMPY'
#: Most bytes a policy file may hold uncompressed, all members together (the shipped ones
#: hold well under 1 MB): what the archive declares is checked before anything is inflated.
MAX_POLICY_BYTES = 256 << 20


class PolicyFileError(ValueError):
    """A policy file that cannot be used; ``str`` is ``<path>: <problem>``."""

    def __init__(self, path, problem):
        self.path, self.problem = str(path), str(problem).replace('\n', ' ')
        super().__init__(f'{self.path}: {self.problem}')


def shipped_filename(n_agents: int, n_tasks: int, encoding: str) -> str:
    return f'{encoding}_{n_agents}x{n_tasks}.npz'


def shipped_policy_path(n_agents: int, n_tasks: int, encoding: str = DEFAULT_ENCODING):
    """Path of the shipped policy for this problem, or None if none is shipped."""
    path = SHIPPED_DIR / shipped_filename(n_agents, n_tasks, encoding)
    return path if path.is_file() else None


def _checksum(arrays, guided=None) -> str:
    """SHA-256 over the arrays and, when there is one, the guided metadata (canonical JSON)."""
    h = hashlib.sha256()
    for name in _ARRAYS:
        a = np.ascontiguousarray(arrays[name])
        h.update(name.encode())
        h.update(str(a.dtype).encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    if guided is not None:
        h.update(b'guided')
        h.update(json.dumps(guided, sort_keys=True, allow_nan=True).encode())
    return h.hexdigest()


def save_policy(path, policy: LearnedPolicy, training: dict | None = None, *,
                guided: dict | None = None, exclusive: bool = False) -> Path:
    """Write ``policy`` (and optional training metadata) to ``path``; returns the path.

    :param guided: the guided metadata (:func:`save_versioned`); :param exclusive: fail with
        ``FileExistsError`` instead of replacing an existing file.
    """
    path = Path(path)
    k = policy.keys.size
    action_dtype = np.uint8 if policy.space.size <= 256 else np.uint16
    order = np.argsort(policy.keys, kind='stable')
    arrays = {
        'keys': policy.keys[order].astype(np.int64),
        'q': policy.q[order].astype(np.float16),
        'best_action': policy.best_action[order].astype(action_dtype),
        'value': policy.values[order].astype(np.float32),
        'open_bits': policy.open_bits[order].astype(np.uint16),
    }
    meta = {
        'format': FORMAT, 'format_version': FORMAT_VERSION,
        'n_agents': policy.n_agents, 'n_tasks': policy.n_tasks,
        'n_actions': policy.space.size, 'encoding': policy.enc.to_meta(),
        'rules': policy.rules, 'n_states': int(policy.enc.n_states), 'n_states_visited': k,
        'q_dtype': 'float16', 'training': training if training is not None
        else policy.meta.get('training', {}),
        'checksum': _checksum(arrays, guided),
    }
    if guided is not None:
        meta['guided'] = guided
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, 'xb' if exclusive else 'wb') as f:
        np.savez_compressed(f, meta=np.frombuffer(json.dumps(meta, sort_keys=True).encode(),
                                                  dtype=np.uint8), **arrays)
    return path


def versioned_base(policy: LearnedPolicy) -> str:
    """Return the name a versioned file of ``policy`` starts with (``order_2x3``)."""
    source = Path(str(policy.meta.get('path', '')))
    name = source.name if source.name.endswith('.npz') else shipped_filename(
        policy.n_agents, policy.n_tasks, policy.encoding)
    match = _GUIDED.match(name)
    return match['base'] if match else name[:-len('.npz')]


def versioned_paths(directory, base: str) -> list[Path]:
    """Return the ``<base>.guided-<N>.npz`` files in ``directory``, by version number."""
    directory = Path(directory).expanduser()
    found = [(int(m['version']), p) for p in (directory.glob(f'{glob_escape(base)}.guided-*.npz')
                                              if directory.is_dir() else ())
             if (m := _GUIDED.match(p.name)) and m['base'] == base]
    return [p for _, p in sorted(found)]


def next_versioned_path(directory, base: str) -> Path:
    """Return ``directory/<base>.guided-<N>.npz`` with ``N`` one above any there (from 1)."""
    existing = versioned_paths(directory, base)
    last = int(_GUIDED.match(existing[-1].name)['version']) if existing else 0
    return Path(directory).expanduser() / f'{base}.guided-{last + 1}.npz'


def glob_escape(text: str) -> str:
    """Escape the glob wildcards of ``text``."""
    return re.sub(r'([*?\[])', r'[\1]', text)


def save_versioned(directory, policy: LearnedPolicy, guided: dict, keep: int = 0) -> Path:
    """Write ``policy`` as the next ``<base>.guided-<N>.npz`` in ``directory``; return its path.

    :param keep: when > 0, the versioned files of this base beyond the newest ``keep`` (by
        version number) are removed afterwards, so repeated saves take bounded space.
    :raises PolicyFileError: ``directory`` is the shipped policies' directory.
    :raises OSError: the directory cannot be created or written.
    """
    directory = Path(directory).expanduser()
    if directory.exists() and not directory.is_dir():
        raise PolicyFileError(directory, 'is not a directory: guided policies are written '
                                         'into a directory (guided_policy_dir)')
    if directory.resolve() == SHIPPED_DIR.resolve():
        raise PolicyFileError(directory, 'the shipped policies are never overwritten or added '
                                         'to: choose another directory for guided policies')
    base = versioned_base(policy)
    for _ in range(100):  # another writer may take a number between the scan and the create
        path = next_versioned_path(directory, base)
        try:
            written = save_policy(path, policy, guided=guided, exclusive=True)
        except FileExistsError:
            continue
        if keep > 0:
            for old in versioned_paths(directory, base)[:-keep]:
                old.unlink(missing_ok=True)
        return written
    raise PolicyFileError(directory, f'no free version number for {base}')


def _array(path: Path, npz, name: str) -> np.ndarray:
    """Return array ``name`` of ``npz``; an array of Python objects is refused in one line."""
    try:
        return npz[name]
    except ValueError as exc:
        if 'pickle' not in str(exc):  # numpy's words for an object array
            raise
        raise PolicyFileError(path, f'not a policy file: {name!r} holds Python objects '
                                    '(pickled data), which are never loaded') from None


def read_meta(path) -> dict:
    """Read the metadata of a policy file (validated like :func:`load_policy`)."""
    return _read(Path(path))[0]


def _check_archive(path: Path) -> None:
    """Refuse a file that is no ``.npz`` (zip) archive, in words of its own.

    ``np.load`` would take it for a pickle and answer with advice to allow pickles, which a
    policy file never needs (and a planner must never follow).
    """
    try:
        with open(path, 'rb') as f:
            head = f.read(6)
    except OSError as exc:
        raise PolicyFileError(path, f'cannot be read ({exc.strerror})') from exc
    if not head:
        raise PolicyFileError(path, 'not a policy file: the file is empty')
    if head.startswith(_NPY_MAGIC):
        raise PolicyFileError(path, 'not a policy file: a single .npy array, not an .npz '
                                    'archive')
    if not head.startswith(_ZIP_MAGIC):
        raise PolicyFileError(path, 'not a policy file: not an .npz archive (a policy file '
                                    'is written by mission-planner train)')


def check_sizes(path: Path) -> None:
    """Refuse an archive that would inflate past :data:`MAX_POLICY_BYTES`, before reading it.

    A member can inflate no further than the size the archive declares for it (zipfile stops
    there), and each array's header must declare no more than its member holds: a zip bomb or
    a header declaring a huge array is one line, never gigabytes of memory.
    """
    try:
        with zipfile.ZipFile(path) as archive:
            infos = archive.infolist()
            total = 0
            for info in infos:
                total += info.file_size
                if total > MAX_POLICY_BYTES:
                    raise PolicyFileError(path, f'{info.filename} takes the archive to {total} '
                                                f'bytes uncompressed (at most {MAX_POLICY_BYTES})')
            for info in infos:
                if info.filename.endswith('.npy'):
                    with archive.open(info) as member:
                        _check_npy_header(path, info, member)
    except PolicyFileError:
        raise
    except (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError, KeyError) as exc:
        raise PolicyFileError(path, f'corrupt or truncated policy file ({exc})') from exc


def _check_npy_header(path: Path, info, member) -> None:
    """Refuse a ``.npy`` member whose header declares more data than the member holds."""
    version = np.lib.format.read_magic(member)
    if version == (1, 0):
        shape, _, dtype = np.lib.format.read_array_header_1_0(member)
    else:
        shape, _, dtype = np.lib.format.read_array_header_2_0(member)
    declared = int(np.prod(shape, dtype=object)) * dtype.itemsize
    if declared > info.file_size:
        raise PolicyFileError(path, f'{info.filename} declares shape {shape} of {dtype} '
                                    f'({declared} bytes) in {info.file_size} bytes')


def _read(path: Path):
    if not path.exists():
        raise PolicyFileError(path, 'no such policy file')
    if not path.is_file():
        raise PolicyFileError(path, 'not a regular file')
    _check_archive(path)
    check_sizes(path)
    try:
        with np.load(path, allow_pickle=False) as npz:
            names = set(npz.files)
            missing = [n for n in ('meta',) + _ARRAYS if n not in names]
            if missing:
                raise PolicyFileError(path, f'not a policy file: missing {", ".join(missing)}')
            raw = {n: _array(path, npz, n) for n in ('meta',) + _ARRAYS}
    except PolicyFileError:
        raise
    except (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError, KeyError) as exc:
        raise PolicyFileError(path, f'corrupt or truncated policy file ({exc})') from exc
    try:
        meta = json.loads(raw.pop('meta').tobytes().decode('utf-8'))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise PolicyFileError(path, f'corrupt metadata ({exc})') from exc
    if not isinstance(meta, dict) or meta.get('format') != FORMAT:
        raise PolicyFileError(path, f'not a policy file (format {meta.get("format")!r})'
                              if isinstance(meta, dict) else 'not a policy file')
    version = meta.get('format_version')
    if version != FORMAT_VERSION:
        raise PolicyFileError(path, f'format version {version!r} is not supported '
                              f'(this code reads version {FORMAT_VERSION})')
    return meta, raw


def load_policy(path, expect_agents=None, expect_tasks=None,
                expect_encoding=None) -> LearnedPolicy:
    """Load and validate a policy file.

    :raises PolicyFileError: missing, truncated or corrupt file, wrong format version, arrays
        inconsistent with the metadata, or a problem size / encoding other than expected.
    """
    path = Path(path)
    meta, raw = _read(path)
    try:
        n, m = int(meta['n_agents']), int(meta['n_tasks'])
        enc_meta = dict(meta['encoding'])
        rules = dict(meta['rules'])
        checksum = meta['checksum']
    except (KeyError, TypeError, ValueError) as exc:
        raise PolicyFileError(path, f'incomplete metadata ({exc!r})') from exc
    if expect_agents is not None and n != expect_agents or (
            expect_tasks is not None and m != expect_tasks):
        raise PolicyFileError(
            path, f'policy is for {n} agents x {m} tasks, expected '
                  f'{expect_agents if expect_agents is not None else n} agents x '
                  f'{expect_tasks if expect_tasks is not None else m} tasks')
    if expect_encoding is not None and enc_meta.get('name') != expect_encoding:
        raise PolicyFileError(path, f'policy uses encoding {enc_meta.get("name")!r}, '
                                    f'expected {expect_encoding!r}')
    guided = meta.get('guided')
    if _checksum(raw, guided) != checksum:
        raise PolicyFileError(path, 'checksum mismatch: the arrays or the guided metadata are '
                                    'corrupt')
    if guided is not None:
        problem = guided_problem(guided)
        if problem:
            raise PolicyFileError(path, f'bad guided metadata: {problem}')
    try:
        enc = encoding_from_meta(enc_meta)
    except (KeyError, TypeError, ValueError) as exc:
        raise PolicyFileError(path, f'bad encoding {enc_meta!r}: {exc}') from exc
    if (enc.n_agents, enc.n_tasks) != (n, m):
        raise PolicyFileError(path, 'encoding size disagrees with n_agents / n_tasks')
    unknown = set(rules) - {'no_done', 'no_dual', 'work_conserving'}
    if unknown:
        raise PolicyFileError(path, f'unknown mask rules {sorted(unknown)}')
    keys, q = raw['keys'], raw['q']
    k, a = keys.shape[0] if keys.ndim == 1 else -1, n_actions(n, m)
    if keys.ndim != 1 or q.shape != (k, a):
        raise PolicyFileError(path, f'Q table shape {q.shape} does not match {k} states x '
                                    f'{a} actions')
    for name in ('best_action', 'value', 'open_bits'):
        if raw[name].shape != (k,):
            raise PolicyFileError(path, f'{name} has shape {raw[name].shape}, expected ({k},)')
    if k and (np.any(np.diff(keys) <= 0) or keys[0] < 0 or keys[-1] >= enc.n_states):
        raise PolicyFileError(path, 'state keys are not increasing codes of the encoding')
    best = raw['best_action'].astype(np.int64)
    if k and best.max() >= a:
        raise PolicyFileError(path, 'best action out of range')
    if k and int(raw['open_bits'].max()) >= 1 << m:
        raise PolicyFileError(path, 'open-task bits out of range')
    try:
        policy = LearnedPolicy(enc, keys, q.astype(np.float32),
                               raw['open_bits'].astype(np.int64), rules,
                               meta={**meta, 'path': str(path)}, best_action=best,
                               values=raw['value'].astype(np.float64))
    except (ValueError, TypeError) as exc:
        raise PolicyFileError(path, str(exc)) from exc
    valid = policy.space.masks(policy.open_bits, **rules)
    if k and not valid[np.arange(k), best].all():
        raise PolicyFileError(path, 'a stored best action violates the action masks')
    return policy
