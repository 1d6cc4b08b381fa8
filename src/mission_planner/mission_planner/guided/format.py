# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The ``guided`` metadata of a policy file, checked before anything uses it (pure: stdlib).

A guided policy file (:func:`~mission_planner.learning.policy_file.save_versioned`) carries
the learned preference term in its metadata (:meth:`~.reward.GuidedAdapter.to_dict`); a planner
loading it adopts the weights, which go into every policy's costs. So a file whose weights are
not finite numbers >= 0 in a list per feature (NaN would stop every allocation; a list or a
string would be a traceback in a callback), or whose other entries are not what they must be,
is refused whole, in one line (:func:`guided_problem`).
"""

import math


def _number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _count(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0


def _weights_problem(name: str, values) -> str | None:
    if not isinstance(values, list) or not all(_number(v) for v in values):
        return f'weights of {name!r} are not a list of numbers (one per agent): {values!r}'
    bad = [v for v in values if not (math.isfinite(v) and v >= 0)]
    if bad:
        return f'weights of {name!r} must be finite and >= 0, got {bad[0]!r}'
    return None


def guided_problem(data) -> str | None:
    """Return why ``data`` (a policy file's ``guided``) cannot be used, or None when it can."""
    if not isinstance(data, dict):
        return f'not an object: {type(data).__name__}'
    for key in ('overrides', 'forbids', 'q_updates'):
        if key in data and not _count(data[key]):
            return f'{key} is not a count: {data[key]!r}'
    pref = data.get('preference', {})
    if not isinstance(pref, dict):
        return 'preference is not an object'
    weights = pref.get('weights', {})
    if not isinstance(weights, dict):
        return f'weights are not an object of feature: [weight per agent], got {weights!r}'
    for name, values in weights.items():
        problem = _weights_problem(name, values)
        if problem:
            return problem
    if 'lessons' in pref and not _count(pref['lessons']):
        return f'lessons is not a count: {pref["lessons"]!r}'
    tags = pref.get('tags_seen', [])
    if not isinstance(tags, list) or not all(isinstance(t, str) for t in tags):
        return f'tags_seen is not a list of strings: {tags!r}'
    if 'world_size' in pref and not (_number(pref['world_size'])
                                     and math.isfinite(pref['world_size'])
                                     and pref['world_size'] > 0):
        return f'world_size must be finite and > 0, got {pref["world_size"]!r}'
    steps = pref.get('forbid_steps', [])
    if not isinstance(steps, list):
        return 'forbid_steps is not a list'
    for entry in steps:
        if (not isinstance(entry, list) or len(entry) != 3 or not _count(entry[0])
                or not _count(entry[1]) or not isinstance(entry[2], dict)
                or not all(_number(v) and math.isfinite(v) for v in entry[2].values())):
            return f'a forbid_steps entry is not [agent, task, {{feature: step}}]: {entry!r}'
    return None
