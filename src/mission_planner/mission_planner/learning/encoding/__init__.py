# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Reduced-state encodings (paper Table I and richer ones): the registry and the public names.

An encoding maps the live inputs of a decision, ``(alloc, costs, done)`` (costs in unit-square
units, see docs/design.md), to one integer state code. Two implementations of every encoding
agree bit for bit (tested): :meth:`Encoding.encode_batch` (numpy, the trainer) and
:meth:`Encoding.encode` (plain Python ints and floats, a live decision in a few microseconds).

Encodings may relabel the tasks into a *canonical order* (equivalent states share one Q row):
both methods then also return ``perm`` with ``perm[c]`` = the real task in canonical slot ``c``;
open tasks come first. Q-table actions are in canonical labels; :func:`canonical_to_real`
converts them back.

The encodings live in this package's ``paper``, ``rank``, ``relative`` and ``order`` modules
(base class in ``base``), the joint actions and masks in :mod:`~.learning.action_space`; this
module is where the rest of the code imports them from.
"""

from mission_planner.learning.action_space import (
    action_index,
    action_table,
    ActionSpace,
    canonical_to_real,
    n_actions,
    open_bits_of,
)
from mission_planner.learning.encoding.base import Encoding
from mission_planner.learning.encoding.order import OrderEncoding
from mission_planner.learning.encoding.paper import PaperEncoding
from mission_planner.learning.encoding.rank import RankEncoding
from mission_planner.learning.encoding.relative import RelativeEncoding

__all__ = [
    'action_index', 'action_table', 'ActionSpace', 'canonical_to_real', 'Encoding',
    'encoding_from_meta', 'ENCODING_NAMES', 'make_encoding', 'n_actions', 'open_bits_of',
    'OrderEncoding', 'PaperEncoding', 'RankEncoding', 'RelativeEncoding',
]

ENCODING_NAMES = ('paper', 'order', 'rank', 'relative')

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
