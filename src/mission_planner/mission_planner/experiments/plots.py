# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Figures of the paper (PNG, matplotlib Agg backend): Fig. 3a-c and Fig. 4."""

from pathlib import Path

import matplotlib
import matplotlib.pyplot as plt
import numpy as np

# Files only, never a window: use() switches pyplot's backend even after the import above.
matplotlib.use('Agg')

_COLORS = ('tab:blue', 'tab:orange', 'tab:green', 'tab:red', 'tab:purple')


def _save(fig, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, bbox_inches='tight')
    plt.close(fig)
    return path


def plot_trajectories(result, path, title='', world_size=1.0) -> Path:
    """Fig. 3a: one episode (a :class:`~mission_planner.learning.simulator.EpisodeResult`).

    Agent paths are solid while allocated and dotted while wandering; each task is drawn in the
    colour of the agent that did it, with the step it was done at.
    """
    fig, ax = plt.subplots(figsize=(5, 5))
    traj = result.trajectory
    n = traj.shape[1]
    for i in range(n):
        color = _COLORS[i % len(_COLORS)]
        for k in range(len(result.allocations)):
            allocated = result.allocations[k, i] >= 0
            ax.plot(traj[k:k + 2, i, 0], traj[k:k + 2, i, 1], color=color,
                    linestyle='-' if allocated else ':', linewidth=2 if allocated else 1)
        # Named as the stack names its robots (agents parameter default: robot1, robot2).
        ax.plot(*traj[0, i], 'o', color=color, markersize=9, label=f'robot{i + 1} start')
    for j, (x, y) in enumerate(result.task_xy):
        by = int(result.completed_by[j])
        color = _COLORS[by % len(_COLORS)] if by >= 0 else 'black'
        ax.plot(x, y, 's', color=color, markersize=10, markerfacecolor='none', markeredgewidth=2)
        ax.annotate(f'T{j} @{int(result.completed_at[j])}', (x, y), textcoords='offset points',
                    xytext=(6, 6))
    ax.set_xlim(0, world_size)
    ax.set_ylim(0, world_size)
    ax.set_aspect('equal')
    ax.set_title(title or f'episode: {result.steps} steps'
                 + (' (live-lock)' if result.livelock else ''))
    # Right of the axes: the legend never covers a path or a task.
    ax.legend(loc='upper left', bbox_to_anchor=(1.02, 1.0), fontsize=8, borderaxespad=0.0)
    ax.set_xlabel('x (world units)')
    ax.set_ylabel('y (world units)')
    return _save(fig, path)


def _log_time_axis(ax, curves):
    """Use a log time axis when the runs' horizons differ by more than 10x.

    E.g. the paper's 20k-step run beside tuned multi-million-step ones.
    """
    horizons = [res.env_steps for res in curves.values() if res.env_steps > 0]
    if horizons and max(horizons) > 10 * min(horizons):
        ax.set_xscale('log')


def plot_bellman(curves, path, title='Bellman error (Eq. 4)') -> Path:
    """Fig. 3b: ``curves`` = ``{label: TrainResult}``; max |Q' - Q| per batch vs env steps."""
    fig, ax = plt.subplots(figsize=(6, 4))
    for label, res in curves.items():
        err = np.maximum(res.bellman, 1e-12)
        ax.semilogy(res.bellman_t, err, label=label, linewidth=1)
    _log_time_axis(ax, curves)
    ax.set_xlabel('training steps t')
    ax.set_ylabel("e = max |Q'(s,a) - Q(s,a)|")
    ax.set_title(title)
    ax.legend()
    return _save(fig, path)


def plot_learning_curve(curves, path, title='Learning curve', bins=40) -> Path:
    """Fig. 3c: mean steps of the training episodes begun in each window of training time.

    Only windows whose every episode has ended are drawn (:meth:`.TrainResult.learning_curve`),
    so the curve stops ``max_episode_steps`` iterations before the end of training.
    """
    fig, ax = plt.subplots(figsize=(6, 4))
    for label, res in curves.items():
        t, steps = res.learning_curve(bins)
        ax.plot(t, steps, marker='.', label=label)
    _log_time_axis(ax, curves)
    ax.set_xlabel('training steps t')
    ax.set_ylabel('steps per episode')
    ax.set_title(title)
    ax.legend()
    return _save(fig, path)


def plot_steps_by_tasks(rows, path, title='Steps to completion (Fig. 4)') -> Path:
    """Fig. 4: mean steps (95% CI) by task count for every encoding, greedy and the optimum."""
    tasks = sorted({r['tasks'] for r in rows})
    encodings = list(dict.fromkeys(r['encoding'] for r in rows))
    series = [(f'learned ({e})', e) for e in encodings] + [('greedy', None), ('optimal', None)]
    width = 0.8 / len(series)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for k, (label, enc) in enumerate(series):
        means, errs = [], []
        for m in tasks:
            if enc is not None:
                r = next((r for r in rows if r['tasks'] == m and r['encoding'] == enc), None)
                means.append(r['learned_steps'] if r else np.nan)
                errs.append(r['learned_ci95'] if r else 0.0)
            else:
                r = next(r for r in rows if r['tasks'] == m)
                means.append(r[f'{label}_steps'])
                errs.append(r.get(f'{label}_ci95', 0.0))
        x = np.arange(len(tasks)) + (k - (len(series) - 1) / 2) * width
        ax.bar(x, means, width, yerr=errs, capsize=3, label=label,
               color=_COLORS[k % len(_COLORS)])
    ax.set_xticks(np.arange(len(tasks)), [str(m) for m in tasks])
    ax.set_xlabel('tasks (2 agents)')
    ax.set_ylabel('mean steps to completion')
    ax.set_title(title)
    ax.legend(fontsize=8)
    return _save(fig, path)
