"""Run ``mission-planner scale``: every peer planner on the fleet x task grid; the table.

Run (from the repository root)::

    PYTHONPATH=src/mission_common:src/mission_planner python bench/bench_scale.py [--quick]

The full grid is 2,3,5,8,10 agents x 2,4,8,16,30 tasks, 500 paired episodes per cell (the exact
optimum on 100 where m > 8), seed 2026 (never used for tuning), two processes; ``--quick`` runs
2,3,5 x 2,4,8 with 100 episodes. Other arguments go to ``scale`` (e.g. ``--seed 7``, ``--jobs
1``, ``--plots DIR``). Prints the tables, the checks below, the wall time against the 10 minute
target and the load average before and after (the two cores are shared).
"""

import json
import os
from pathlib import Path
import sys
import tempfile
import time

from mission_planner.cli import main as cli_main

QUICK = ['--agents', '2,3,5', '--tasks', '2,4,8', '--episodes', '100']
FULL = ['--agents', '2,3,5,8,10', '--tasks', '2,4,8,16,30', '--episodes', '500']


def checks(report) -> list:
    """List what the issue's bars say about the peers, one line each."""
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
    print(f'scale grid end to end: {wall:.1f} s (target <= 600 s on 2 cores); load average '
          f'{load_before:.2f} before, {os.getloadavg()[0]:.2f} after')
    return 0


if __name__ == '__main__':
    sys.exit(main())
