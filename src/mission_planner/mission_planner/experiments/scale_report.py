# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Tables and the heatmap of a :func:`~mission_planner.experiments.scale.run_grid` report.

The heatmap shows, per cell, best learned policy (``fleet``, or a policy outside
:data:`~.registry.PEER_NAMES`) / best peer. A report without one shows best peer / greedy, and its
title says so.
"""

import math
from pathlib import Path

import numpy as np

from mission_planner.peers.registry import PEER_NAMES


def summary_table(report) -> str:
    """One line per cell: every policy's mean steps, the best peer and its gain over greedy."""
    names = list(report['policies'])
    head = f"{'cell':>6} " + ' '.join(f'{p:>10}' for p in names) + \
        f" {'best peer':>10} {'vs greedy':>9} {'vs opt':>7} {'ll':>3} {'bar ms':>6} " \
        f"{'best fitting':>12}"
    lines = [head]
    for cell in report['cells']:
        pol = cell['policies']
        cols = ' '.join(f"{pol[p]['mean']:>10.3f}" if p in pol else f"{'-':>10}" for p in names)
        best = cell['best_peer']
        row = pol.get(best, {})
        gain = row.get('vs_greedy')
        gap = row.get('gap_to_optimal')
        ll = sum(r['livelocks'] for r in pol.values())
        lines.append(f"{cell['agents']:>2}x{cell['tasks']:<3} {cols} {best or '-':>10} "
                     + (f'{100 * gain:>+8.1f}%' if gain is not None else f"{'-':>9}")
                     + (f' {100 * gap:>+6.1f}%' if gap is not None else f" {'-':>7}")
                     + f" {ll:>3} {cell.get('decision_bar_ms', math.nan):>6.1f} "
                     + f"{cell.get('best_fitting_peer') or '-':>12}")
    return '\n'.join(lines)


def detail_table(report) -> str:
    """One line per cell and policy: CI, paired differences, live-locks, decision times."""
    lines = [f"{'cell':>6} {'policy':>10} {'steps':>7} {'ci95':>6} {'-greedy':>8} {'ci':>6} "
             f"{'-best':>7} {'ci':>6} {'-fitting':>8} {'ci':>6} {'vs opt':>7} {'ll':>3} "
             f"{'p50 ms':>7} {'p99 ms':>7} fits"]
    for cell in report['cells']:
        for name, r in cell['policies'].items():
            def num(key, fmt):
                return format(r[key], fmt) if key in r else '-'
            gap = f"{100 * r['gap_to_optimal']:+.1f}%" if 'gap_to_optimal' in r else '-'
            lines.append(
                f"{cell['agents']:>2}x{cell['tasks']:<3} {name:>10} {r['mean']:>7.3f} "
                f"{r['ci95']:>6.3f} {num('minus_greedy', '+.3f'):>8} "
                f"{num('minus_greedy_ci95', '.3f'):>6} {num('minus_best_peer', '+.3f'):>7} "
                f"{num('minus_best_peer_ci95', '.3f'):>6} "
                f"{num('minus_best_fitting_peer', '+.3f'):>8} "
                f"{num('minus_best_fitting_peer_ci95', '.3f'):>6} {gap:>7} {r['livelocks']:>3} "
                f"{r['decision_ms_p50']:>7.3f} {r['decision_ms_p99']:>7.3f} "
                f"{'yes' if r.get('fits_bar') else 'no'}")
    return '\n'.join(lines)


def ortools_table(report) -> str:
    """One line per cell: each policy minus ``ortools`` on its episodes ('' without the column)."""
    if 'ortools' not in report['policies']:
        return ''
    names = [p for p in report['policies'] if p not in ('ortools', 'optimal')]
    lines = [f"{'cell':>6} {'ortools':>7} {'n':>3} "
             + ' '.join(f"{f'{p} - ortools':>22}" for p in names)]
    for cell in report['cells']:
        pol = cell['policies']
        if 'ortools' not in pol:
            continue
        diffs = ' '.join(
            f"{pol[p]['minus_ortools']:>+14.3f} ± {pol[p]['minus_ortools_ci95']:.3f}"
            if 'minus_ortools' in pol.get(p, {}) else f"{'-':>22}" for p in names)
        lines.append(f"{cell['agents']:>2}x{cell['tasks']:<3} {pol['ortools']['mean']:>7.3f} "
                     f"{pol['ortools']['episodes']:>3} {diffs}")
    return '\n'.join(lines)


def heatmap_values(report):
    """``(ratio (agents, tasks), numerator label, denominator label)`` of the heatmap."""
    # The fleet layer is a peer by name (the planner's policy parameter) but learned; ortools is
    # a peer even where a report made elsewhere is read without the package.
    learned = [p for p in report['policies']
               if p == 'fleet' or p not in PEER_NAMES and p != 'ortools']
    agents, tasks = report['agents'], report['tasks']
    ratio = np.full((len(agents), len(tasks)), np.nan)
    for cell in report['cells']:
        pol = cell['policies']
        best = pol.get(cell['best_peer'])
        if best is None:
            continue
        if learned:
            num = min(pol[p]['mean'] for p in learned if p in pol)
            den = best['mean']
        elif 'greedy' in pol:
            num, den = best['mean'], pol['greedy']['mean']
        else:
            continue
        ratio[agents.index(cell['agents']), tasks.index(cell['tasks'])] = num / den
    if learned:
        return ratio, 'best learned', 'best peer'
    return ratio, 'best peer', 'greedy'


def heatmap_norm(ratio):
    """Return the heat map's colour scale: centred on 1.0 (as good as the reference).

    Below 1 (fewer steps, better) one side of the colour map, above it the other, the limits
    at least 0.8 and 1.05 (so a grid of near-1 cells is not all saturated).
    """
    # Deferred: matplotlib loads only when a plot is asked for.
    from matplotlib.colors import TwoSlopeNorm

    low = min(0.8, float(np.nanmin(ratio, initial=1.0)))
    high = max(1.05, float(np.nanmax(ratio, initial=1.0)))
    return TwoSlopeNorm(vcenter=1.0, vmin=low, vmax=high)


def plot_heatmap(report, path) -> Path:
    """Write the heatmap PNG of :func:`heatmap_values` to ``path``."""
    # Deferred: matplotlib loads only when a plot is asked for.
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    ratio, num, den = heatmap_values(report)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(1.2 * len(report['tasks']) + 2.5,
                                    0.8 * len(report['agents']) + 2.0))
    image = ax.imshow(ratio, cmap='RdYlGn_r', norm=heatmap_norm(ratio), origin='lower')
    ax.set_xticks(range(len(report['tasks'])), [str(m) for m in report['tasks']])
    ax.set_yticks(range(len(report['agents'])), [str(n) for n in report['agents']])
    ax.set_xlabel('tasks')
    ax.set_ylabel('agents')
    for (i, j), value in np.ndenumerate(ratio):
        if np.isfinite(value):
            ax.text(j, i, f'{value:.3f}', ha='center', va='center', fontsize=8)
    note = '' if num == 'best learned' else ' (no learned fleet policy yet)'
    ax.set_title(f'mean steps, {num} / {den}{note}\n{report["episodes"]} paired episodes, '
                 f'seed {report["seed"]}', fontsize=9)
    bar = fig.colorbar(image, ax=ax, shrink=0.8)
    bar.set_label(f'{num} / {den} (< 1: fewer steps)')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
