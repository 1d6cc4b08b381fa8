"""Run ``mission-planner table3`` end to end (training included): rows, gaps, wall time.

Run (from the repository root)::

    PYTHONPATH=src/mission_common:src/mission_planner python bench/bench_table3.py

(extra arguments go to ``table3``, e.g. ``--shipped``, ``--episodes 200`` or ``--jobs 1``; the
training runs go to two processes by default). The load average before and after is printed: the
two cores are shared.
"""

import json
import os
from pathlib import Path
import sys
import tempfile
import time

from mission_planner.cli.commands import main as cli_main


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / 'table3.json'
        start = time.perf_counter()
        code = cli_main(['table3', '--episodes', '1000', '--seed', '0', '--json', str(out),
                         '--plots', str(Path(tmp) / 'plots'), '--quiet', *argv])
        wall = time.perf_counter() - start
        if code:
            return code
        rows = json.loads(out.read_text())['rows']
    print('\ngaps (learned vs optimal / vs greedy, paired learned - greedy with 95% CI):')
    for r in rows:
        print(f"  {r['encoding']:>6} 2x{r['tasks']}: {100 * r['gap_to_optimal']:+5.1f}% / "
              f"{100 * r['gap_to_greedy']:+5.1f}%   diff {r['learned_minus_greedy']:+.3f} "
              f"± {r['learned_minus_greedy_ci95']:.3f} steps, live-locks {r['livelocks']}")
    print(f'table3 end to end (incl. plots): {wall:.1f} s (target <= 120 s on 2 cores); '
          f'load average {load_before:.2f} before, {os.getloadavg()[0]:.2f} after')
    return 0


if __name__ == '__main__':
    sys.exit(main())
