# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The CLI's benchmarks on maps (``--map FILE`` or ``--map family``): paired map episodes.

Episode ``e`` of a run is :func:`~mission_planner.learning.map_simulator.map_episode_mission`
``(seed, e, n, m)`` on world ``e mod len(worlds)`` with the wander stream of
:func:`~mission_planner.learning.map_simulator.wander_rng` ``(seed, e)``: every policy and both
cost sources meet the same missions and the same random motion.
"""

import math
from pathlib import Path
import sys

import numpy as np

from mission_common import map_gen
from mission_common.maps import load_map
from mission_planner.learning.map_simulator import (
    map_episode_mission,
    MapWorld,
    run_map_episode,
    wander_rng,
)

#: ``--map family``: this many generated maps, from this seed (never the generator's tuning
#: seeds).
FAMILY_MAPS = 10
FAMILY_SEED = 9000


def shipped_map(spec: str) -> Path:
    """``spec`` as given if it exists, else the shipped map of that name (installed or source)."""
    given = Path(spec).expanduser()
    if given.is_absolute() or given.exists():
        return given
    for folder in (Path(sys.prefix, 'share', 'mission_planner', 'maps'),
                   Path(__file__).resolve().parents[2] / 'maps'):
        if (folder / given).exists():
            return folder / given
    return given


def map_worlds(spec: str, *, robot_radius: float = 0.2) -> list:
    """Return the worlds of ``--map``: a map_server YAML (shipped names too) or ``family``."""
    if spec == 'family':
        return [MapWorld(map_gen.family_map(np.random.default_rng(FAMILY_SEED + k)),
                         robot_radius=robot_radius) for k in range(FAMILY_MAPS)]
    return [MapWorld(load_map(shipped_map(spec)), robot_radius=robot_radius)]


def run_on_maps(make_policy, worlds, n_agents: int, n_tasks: int, episodes: int, seed: int,
                *, path_costs: bool = True) -> dict:
    """Run ``episodes`` paired map episodes of one policy; steps, live-locks, bad allocations."""
    steps, livelocks, bad = [], 0, 0
    arms = [w.with_path_costs(path_costs) for w in worlds]
    for e in range(episodes):
        world = arms[e % len(arms)]
        mission = map_episode_mission(world, seed, e, n_agents, n_tasks)
        result = run_map_episode(make_policy(), mission, world, wander_rng(seed, e))
        steps.append(result.steps)
        livelocks += int(result.livelock)
        bad += result.dual_allocations
        if e % len(arms) == len(arms) - 1 or e == episodes - 1:
            for w in arms:
                w.motion.forget()
                w.belief.forget()
    return {'steps': np.array(steps, dtype=float), 'livelocks': livelocks, 'bad': bad}


def paired_row(name: str, run: dict, base: dict | None = None) -> dict:
    """Mean steps with 95% CI, and the paired difference to ``base`` (same episodes)."""
    steps = run['steps']
    row = {'policy': name, 'episodes': int(steps.size), 'steps': float(steps.mean()),
           'ci95': _half(steps), 'livelocks': run['livelocks'],
           'unreachable_or_dual_allocations': run['bad']}
    if base is not None:
        diff = steps - base['steps']
        row.update(diff=float(diff.mean()), diff_ci95=_half(diff),
                   change_pct=100.0 * float(diff.mean()) / float(base['steps'].mean()))
    return row


def _half(values) -> float:
    return float(1.96 * values.std(ddof=1) / math.sqrt(values.size)) if values.size > 1 \
        else math.nan


def format_rows(rows, base_label: str) -> str:
    lines = [f'| policy | episodes | steps | vs {base_label} (paired) | live-locks | '
             'unreachable/dual allocations |', '|---|---|---|---|---|---|']
    for r in rows:
        vs = (f"{r['diff']:+.2f} ± {r['diff_ci95']:.2f} ({r['change_pct']:+.1f}%)"
              if 'diff' in r else '')
        lines.append(f"| {r['policy']} | {r['episodes']} | {r['steps']:.2f} ± {r['ci95']:.2f} "
                     f"| {vs} | {r['livelocks']} | {r['unreachable_or_dual_allocations']} |")
    return '\n'.join(lines)
