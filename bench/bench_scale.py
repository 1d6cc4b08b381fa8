"""Run ``mission-planner scale``: every peer planner and ``fleet`` on the fleet x task grid.

Run (from the repository root)::

    PYTHONPATH=src/mission_common:src/mission_planner python bench/bench_scale.py [--quick]

The full grid is 2,3,5,8,10 agents x 2,4,8,16,30 tasks, 500 paired episodes per cell (the exact
optimum on 100 where m > 8), seed 2026 (never used for tuning), two processes; ``--quick`` runs
2,3,5 x 2,4,8 with 100 episodes. Other arguments go to ``scale`` (e.g. ``--seed 7``, ``--jobs
1``, ``--plots DIR``, ``--ortools-episodes 30`` where the optional ortools package is installed:
one 1 s solve per episode, about 30 s per cell). Prints the tables, the checks below, the wall
time against the 10 minute target and the load average before and after (the two cores are
shared).

The checks of ``fleet`` (the learned layer, the planner's default where no Q-table fits) are
the issue's bars per cell: no worse than the best *fitting* peer (paired 95% CI of the
difference not above 0; a peer fits when its decision p99 is within the cell's bar,
:func:`mission_planner.fleet.budget.decision_bar_s`: 2 ms at 5 x 10, 10 ms at 10 x 30,
linear in the task count between), >= 7% fewer steps than greedy where m >= 4, within 5% of
the optimum, its own p99 within the bar; and the stretch count (strictly better than the best
fitting peer, and than the best peer whether it fits or not, in cells with m >= 8).
"""

import json
import os
from pathlib import Path
import sys
import tempfile
import time

from mission_planner.cli.commands import main as cli_main

QUICK = ['--agents', '2,3,5', '--tasks', '2,4,8', '--episodes', '100']
FULL = ['--agents', '2,3,5,8,10', '--tasks', '2,4,8,16,30', '--episodes', '500']


def checks(report) -> list:
    """List what the issue's bars say about the peers and the learned ``fleet``, one line each."""
    lines = []
    for cell in report['cells']:
        best = cell['policies'][cell['best_peer']]
        label = f"{cell['agents']}x{cell['tasks']}"
        if cell['tasks'] >= 4 and best.get('vs_greedy', -1.0) > -0.07:
            lines.append(f'  {label}: best peer only {100 * best["vs_greedy"]:+.1f}% vs greedy')
        for name, row in cell['policies'].items():
            if row['livelocks'] or row['dual_allocations']:
                lines.append(f"  {label} {name}: {row['livelocks']} live-locks, "
                             f"{row['dual_allocations']} dual allocations")
    return lines or ['  every cell: no live-lock, no dual allocation, best peer >= 7% better '
                     'than greedy wherever m >= 4']


def fleet_checks(report, name='fleet') -> list:
    """List the learned planner's bars per cell, then the stretch count; one line each."""
    lines, strict, strict_any, large = [], 0, 0, 0
    ortools_cells = ortools_ok = 0
    for cell in report['cells']:
        row = cell['policies'].get(name)
        if row is None:
            continue
        label = f"{cell['agents']}x{cell['tasks']}"
        fitting = cell.get('best_fitting_peer')
        if fitting and fitting != name:
            diff, half = row['minus_best_fitting_peer'], row['minus_best_fitting_peer_ci95']
            if diff - half > 0:
                lines.append(f'  {label}: {diff:+.3f} ± {half:.3f} steps worse than the best '
                             f'fitting peer {fitting}')
            strict += cell['tasks'] >= 8 and diff + half < 0
        if cell['tasks'] >= 8:
            large += 1
            strict_any += row['minus_best_peer'] + row['minus_best_peer_ci95'] < 0
        if 'minus_ortools' in row:
            ortools_cells += 1
            ortools_ok += row['minus_ortools'] - row['minus_ortools_ci95'] <= 0
        if cell['tasks'] >= 4 and row.get('vs_greedy', -1.0) > -0.07:
            lines.append(f'  {label}: only {100 * row["vs_greedy"]:+.1f}% vs greedy')
        if row.get('gap_to_optimal', 0.0) > 0.05:
            lines.append(f'  {label}: {100 * row["gap_to_optimal"]:+.1f}% above the optimum')
        if not row['fits_bar']:
            lines.append(f"  {label}: decision p99 {row['decision_ms_p99']:.2f} ms over the "
                         f"{cell['decision_bar_ms']:.1f} ms bar")
    lines = lines or [f'  every cell: {name} no worse than the best fitting peer, >= 7% better '
                      'than greedy wherever m >= 4, within 5% of the optimum, within the bar']
    lines.append(f'  stretch: strictly better than the best fitting peer in {strict} of {large} '
                 f'cells with m >= 8, than the best peer (fitting or not) in {strict_any}')
    if ortools_cells:
        lines.append(f'  stretch: no worse than ortools (1 s solves) in {ortools_ok} of '
                     f'{ortools_cells} cells')
    return lines


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    grid = QUICK if '--quick' in argv else FULL
    argv = [a for a in argv if a != '--quick']
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        # The report goes where --json says (the last one counts), else to a temporary file.
        out = Path(argv[argv.index('--json') + 1]) if '--json' in argv else Path(tmp) / 'a.json'
        start = time.perf_counter()
        code = cli_main(['scale', *grid, '--seed', '2026', '--json', str(out), *argv])
        wall = time.perf_counter() - start
        if code:
            return code
        report = json.loads(out.read_text())
    print('\nchecks:')
    print('\n'.join(checks(report)))
    if 'fleet' in report['policies']:
        print('fleet (the default planner where no Q-table fits):')
        print('\n'.join(fleet_checks(report)))
    print(f'scale grid end to end: {wall:.1f} s (target <= 600 s on 2 cores); load average '
          f'{load_before:.2f} before, {os.getloadavg()[0]:.2f} after')
    return 0


if __name__ == '__main__':
    sys.exit(main())
