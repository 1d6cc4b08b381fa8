"""The learned fleet layer against auction_ls and against random operator selection, paired.

Run (from the repository root)::

    PYTHONPATH=src/mission_common:src/mission_planner python bench/bench_fleet.py \
        [--agents 2,3,5,8,10] [--tasks 8,16,30] [--episodes 100] [--seed 2026] [--edits 32] \
        [--budget-ms MS|none|planner] [--guidance FILE] [--json FILE]

Per cell (paired episodes of :func:`~.scale.run_cell`, seed 2026: never used in
training, which runs seeds 100000 and up): mean steps of ``auction_ls``, of ``fleet`` (the
shipped operator table, or ``--guidance``) and of ``fleet_random`` (the same layer and budget,
operators drawn uniformly), the paired differences with their 95% CI, and decision time p50 /
p99 (thread CPU time). The learned and random layers keep to the planner's decision bar of
the cell (:func:`mission_planner.fleet.budget.decision_bar_s`) unless ``--budget-ms`` says
otherwise; ``auction_ls`` has none. ``worse`` marks a cell whose CI of ``fleet - auction_ls``
lies above 0, ``better`` one whose CI lies below 0. ``--random-edits K`` gives ``fleet_random``
another edit cap (e.g. one that matches the learned layer's mean decision time).
"""

import argparse
import json
from pathlib import Path
import sys
import time

import numpy as np

from mission_planner.experiments.scale import _paired, run_cell
from mission_planner.fleet.budget import decision_bar_s
from mission_planner.fleet.policy import (
    DEFAULT_EDITS,
    FleetPolicy,
    load_guidance,
    shipped_guidance_path,
)


def _ints(text):
    return tuple(int(v) for v in text.split(',') if v.strip())


def _ms(run, q):
    return float(1e3 * np.percentile(run.decision_seconds, q))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--agents', type=_ints, default=(2, 3, 5, 8, 10))
    parser.add_argument('--tasks', type=_ints, default=(8, 16, 30))
    parser.add_argument('--episodes', type=int, default=100)
    parser.add_argument('--seed', type=int, default=2026)
    parser.add_argument('--edits', type=int, default=DEFAULT_EDITS)
    parser.add_argument('--budget-ms', default='planner',
                        help="the decision bar in ms, 'none', or 'planner' (default: the "
                             "planner's bar of the cell, mission_planner.fleet.budget)")
    parser.add_argument('--guidance', default=None, help='operator table (default: shipped)')
    parser.add_argument('--random-edits', type=int, default=None,
                        help='edits per decision of fleet_random (default: --edits)')
    parser.add_argument('--no-random', action='store_true', help='skip fleet_random')
    parser.add_argument('--json', default=None)
    args = parser.parse_args(argv)
    path = args.guidance or shipped_guidance_path()
    table = load_guidance(path)[0]
    budget = {'planner': decision_bar_s, 'none': None}.get(args.budget_ms)
    if args.budget_ms not in ('planner', 'none'):
        budget = float(args.budget_ms) / 1e3
    makers = {'fleet': lambda: FleetPolicy(table, edits=args.edits, bar_s=budget),
              'fleet_random': lambda: FleetPolicy(None, edits=args.random_edits or args.edits,
                                                  bar_s=budget)}
    if args.no_random:
        del makers['fleet_random']
    print(f'{args.episodes} paired episodes per cell, seed {args.seed}, {args.edits} edits '
          f'per decision (random: {args.random_edits or args.edits}), budget '
          f"{'the planner' if args.budget_ms == 'planner' else args.budget_ms}"
          f"{' ms' if args.budget_ms not in ('planner', 'none') else ''}, table {path}")
    print(f'{"cell":>6} {"auction_ls":>10} {"fleet":>7} {"random":>7} {"fleet-als":>15} '
          f'{"fleet-random":>15} {"p50/p99 als":>12} {"p50/p99 fleet":>14} {"p99 rnd":>7}  '
          'verdict')
    cells, start = [], time.perf_counter()
    for n in args.agents:
        for m in args.tasks:
            runs = {'auction_ls': run_cell('auction_ls', n, m, args.episodes, args.seed)}
            for name, make in makers.items():
                runs[name] = run_cell(make, n, m, args.episodes, args.seed)
            cell = {'agents': n, 'tasks': m}
            for name, run in runs.items():
                cell[name] = {'mean': float(run.steps.mean()), 'p50_ms': _ms(run, 50),
                              'mean_ms': float(1e3 * run.decision_seconds.mean()),
                              'p99_ms': _ms(run, 99), 'livelocks': int(run.livelock.sum()),
                              'dual': run.dual}
            d, h = _paired(runs['fleet'].steps, runs['auction_ls'].steps)
            cell['fleet_minus_auction_ls'] = [d, h]
            dr, hr = (_paired(runs['fleet'].steps, runs['fleet_random'].steps)
                      if 'fleet_random' in runs else (float('nan'), float('nan')))
            cell['fleet_minus_random'] = [dr, hr]
            verdict = 'worse' if d - h > 0 else ('better' if d + h < 0 else 'tie')
            cell['verdict'] = verdict
            cells.append(cell)
            rnd = cell.get('fleet_random', {}).get('mean', float('nan'))
            rnd_ms = cell.get('fleet_random', {}).get('p99_ms', float('nan'))
            als, fleet = cell['auction_ls'], cell['fleet']
            print(f'{n:>3}x{m:<3}{als["mean"]:>10.3f} {fleet["mean"]:>7.3f} '
                  f'{rnd:>7.3f} {d:>+8.3f}±{h:.3f} {dr:>+8.3f}±{hr:.3f} '
                  f'{als["p50_ms"]:>5.1f}/{als["p99_ms"]:<5.1f} '
                  f'{fleet["p50_ms"]:>6.1f}/{fleet["p99_ms"]:<6.1f} {rnd_ms:>6.1f}  {verdict}',
                  flush=True)
    wall = time.perf_counter() - start
    big = [c for c in cells if c['tasks'] >= 8]
    print(f'fleet better than auction_ls in {sum(c["verdict"] == "better" for c in big)}/'
          f'{len(big)} cells with m >= 8, worse in {sum(c["verdict"] == "worse" for c in cells)}'
          f'/{len(cells)}; {wall:.0f} s')
    if args.json:
        Path(args.json).write_text(json.dumps({'seed': args.seed, 'episodes': args.episodes,
                                               'edits': args.edits, 'budget_ms': args.budget_ms,
                                               'random_edits': args.random_edits or args.edits,
                                               'guidance': str(path), 'cells': cells,
                                               'wall_seconds': wall}, indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
