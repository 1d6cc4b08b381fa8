# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The scale benchmark: every peer on a grid of fleet sizes x task counts, paired episodes.

Episode ``e`` of cell ``n x m`` is :func:`~.evaluation.episode_mission` ``(seed, e, n, m)`` with
the wander headings of :func:`~.evaluation.wander_rng` ``(seed, e)``, exactly as
:func:`~.evaluation.run_batch` draws them, so every policy meets the same missions and the same
random motion. :func:`run_cell` steps all episodes of a cell together through
:func:`~.simulator.decision_step` and asks one policy instance per episode (the route planners
remember their plan) for each decision, with the episode's :class:`~.protocol.Scene`,
timing every decision (CPU time of the deciding thread). :func:`run_grid` runs the cells (in
processes), :func:`cell_report` turns the runs of one cell into its statistics: mean steps with
95% CI, paired differences to greedy and to the best peer, the exact optimum where it fits (on
the first ``optimal_episodes`` episodes of a cell with m > 8), live-locks, decision time
p50/p99. Where the optional ``ortools`` package is installed, ``ortools_episodes`` adds the
``ortools`` column (1 s solves, never a fitting peer) on the first episodes of every cell, and
every policy's paired difference to it on those.
"""

from concurrent.futures import as_completed, ProcessPoolExecutor
from dataclasses import dataclass, field
import math
import time

import numpy as np

from mission_planner.experiments.evaluation import episode_mission, PolicyResult, run_paired_batch
from mission_planner.fleet.budget import decision_bar_s
from mission_planner.learning.simulator import count_dual, PAPER_SPEED
from mission_planner.peers.optimal import fits
from mission_planner.peers.registry import FAST_PEER_NAMES, make_peer
from mission_planner.policy.protocol import DecisionInputs, Scene

#: Step cap of a scale episode: one that reaches it is a live-lock.
SCALE_MAX_STEPS = 200
DEFAULT_AGENTS = (2, 3, 5, 8, 10)
DEFAULT_TASKS = (2, 4, 8, 16, 30)
#: Episodes of the ``optimal`` column in a cell with more than 8 tasks (the DP is slower there).
DEFAULT_OPTIMAL_EPISODES = 100


@dataclass
class CellRun:
    """One policy on one cell: steps per episode and the time of every decision."""

    policy: str
    agents: int
    tasks: int
    steps: np.ndarray
    livelock: np.ndarray
    decision_seconds: np.ndarray
    dual: int = 0
    wall_seconds: float = 0.0
    cpu_seconds: float = 0.0

    def result(self, count=None) -> PolicyResult:
        count = self.steps.size if count is None else count
        return PolicyResult(self.policy, self.steps[:count], self.livelock[:count])


def run_cell(policy, n_agents, n_tasks, episodes, seed, *, max_steps=SCALE_MAX_STEPS,
             speed=PAPER_SPEED) -> CellRun:
    """Run ``episodes`` paired episodes of one cell.

    :param policy: a peer name (:func:`~.registry.make_peer`) or a callable returning a fresh
        policy; one instance decides each episode.
    """
    start, cpu_start = time.perf_counter(), time.process_time()
    factory = (lambda: make_peer(policy)) if isinstance(policy, str) else policy
    policies = [factory() for _ in range(episodes)]
    name = policy if isinstance(policy, str) else policies[0].name
    tasks = episode_mission(seed, 0, n_agents, n_tasks, speed).task_arrays()
    step = np.full(n_agents, speed)
    seconds, dual = [], 0
    # CPU time of the deciding thread: on a shared machine wall time adds whatever else ran.
    clock = time.thread_time

    def decide(idx, alloc, costs, done, xy, task_xy, dwell):
        nonlocal dual
        action = np.empty((idx.size, n_agents), dtype=np.int64)
        for r, e in enumerate(idx.tolist()):
            scene = Scene(xy[e], task_xy[e], step, tasks.radius, tasks.dwell - dwell[e])
            before = clock()
            inputs = DecisionInputs(alloc[r], costs[r], done[r], None, scene)
            action[r] = policies[e].decide(inputs)
            seconds.append(clock() - before)
        dual += int(count_dual(action).sum())
        return action

    steps, active = run_paired_batch(decide, n_agents, n_tasks, episodes, seed, speed=speed,
                                     max_steps=max_steps)
    return CellRun(name, n_agents, n_tasks, steps, active, np.array(seconds), dual,
                   time.perf_counter() - start, time.process_time() - cpu_start)


def _paired(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Mean and 95% half width of the per-episode difference ``a - b``."""
    diff = a.astype(float) - b
    half = 1.96 * diff.std(ddof=1) / math.sqrt(diff.size) if diff.size > 1 else math.nan
    return float(diff.mean()), float(half)


def _ci95(steps) -> float:
    return float(1.96 * steps.std(ddof=1) / math.sqrt(steps.size)) if steps.size > 1 else math.nan


def _p99_ms(run) -> float:
    seconds = run.decision_seconds if run.decision_seconds.size else np.zeros(1)
    return float(1e3 * np.percentile(seconds, 99))


def cell_report(runs: dict, peers=FAST_PEER_NAMES) -> dict:
    """Compute the statistics of one cell from its runs ``{policy: CellRun}``.

    The best peer is the one of ``peers`` with the fewest mean steps; the best fitting peer the
    one of those whose decision time p99 is within the cell's decision bar
    (:func:`~.budget.decision_bar_s`; None if none is); ``optimal`` (when run) covers
    the first ``k`` episodes and every policy's gap to it is taken on those.
    """
    first = next(iter(runs.values()))
    bar_ms = 1e3 * decision_bar_s(first.tasks)
    p99 = {name: _p99_ms(run) for name, run in runs.items()}
    candidates = [p for p in peers if p in runs]
    fitting = [p for p in candidates if p99[p] <= bar_ms]
    best = min(candidates, key=lambda p: runs[p].steps.mean()) if candidates else None
    best_fitting = min(fitting, key=lambda p: runs[p].steps.mean()) if fitting else None
    greedy = runs.get('greedy')
    optimal = runs.get('optimal')
    ortools = runs.get('ortools')
    cell = {'agents': first.agents, 'tasks': first.tasks, 'best_peer': best,
            'best_fitting_peer': best_fitting, 'decision_bar_ms': bar_ms, 'policies': {}}
    for name, run in runs.items():
        s = run.steps
        ms = 1e3 * run.decision_seconds if run.decision_seconds.size else np.zeros(1)
        row = {'episodes': int(s.size), 'mean': float(s.mean()), 'ci95': _ci95(s),
               'livelocks': int(run.livelock.sum()), 'dual_allocations': run.dual,
               'decision_ms_p50': float(np.percentile(ms, 50)),
               'decision_ms_p99': p99[name], 'fits_bar': p99[name] <= bar_ms,
               'decisions': int(run.decision_seconds.size),
               'wall_seconds': round(run.wall_seconds, 3),
               'cpu_seconds': round(run.cpu_seconds, 3)}
        for label, ref in (('greedy', greedy), ('best_peer', runs.get(best)),
                           ('best_fitting_peer', runs.get(best_fitting))):
            if ref is not None and name != 'optimal':
                # ortools runs the first episodes only: paired on those.
                paired = ref.steps[:s.size]
                diff, half = _paired(s, paired)
                row[f'minus_{label}'], row[f'minus_{label}_ci95'] = diff, half
                row[f'vs_{label}'] = float(s.mean() / paired.mean() - 1.0)
        if ortools is not None and name not in ('optimal', 'ortools'):
            k = ortools.steps.size
            diff, half = _paired(s[:k], ortools.steps)
            row['minus_ortools'], row['minus_ortools_ci95'] = diff, half
        if optimal is not None:
            k = optimal.steps.size
            opt_mean = float(optimal.steps.mean())
            row['mean_on_optimal_episodes'] = float(s[:k].mean())
            row['gap_to_optimal'] = float(s[:k].mean() / opt_mean - 1.0)
        cell['policies'][name] = row
    if optimal is not None:
        cell['optimal'] = {'episodes': int(optimal.steps.size),
                           'mean': float(optimal.steps.mean()), 'ci95': _ci95(optimal.steps)}
    return cell


@dataclass
class ScaleConfig:
    """What :func:`run_grid` runs."""

    agents: tuple = DEFAULT_AGENTS
    tasks: tuple = DEFAULT_TASKS
    episodes: int = 500
    seed: int = 0
    policies: tuple = FAST_PEER_NAMES
    #: Run the exact optimum where :func:`~.optimal.fits` (all episodes for m <= 8).
    optimal: bool = True
    optimal_episodes: int = DEFAULT_OPTIMAL_EPISODES
    #: Episodes of the ``ortools`` column per cell (0: none; it needs the optional package).
    ortools_episodes: int = 0
    max_steps: int = SCALE_MAX_STEPS
    extra: dict = field(default_factory=dict)

    def __post_init__(self):
        # ``optimal`` is a column of its own: run only where it fits (never as auction_ls).
        if 'optimal' in self.policies:
            self.policies = tuple(p for p in self.policies if p != 'optimal')
            self.optimal = True

    def units(self):
        """``(policy, n, m, episodes)`` of every run, the most expensive first."""
        units = []
        for n in self.agents:
            for m in self.tasks:
                for p in self.policies:
                    units.append((p, n, m, self.episodes))
                if self.optimal and fits(n, m):
                    count = self.episodes if m <= 8 else min(self.episodes,
                                                             self.optimal_episodes)
                    units.append(('optimal', n, m, count))
                if self.ortools_episodes:
                    units.append(('ortools', n, m, min(self.episodes, self.ortools_episodes)))
        # ortools: a 1 s solve an episode, the longest units of any grid.
        weight = {'fleet': 7.0, 'auction_ls': 6.0, 'auction': 2.0, 'optimal': 4.0,
                  'ortools': 1e4}
        return sorted(units, key=lambda u: -weight.get(u[0], 0.3) * u[3] * u[2] ** 1.5
                      * (8.0 if u[0] == 'optimal' and u[2] > 8 else 1.0))


def _run_unit(unit, seed, max_steps):
    policy, n, m, episodes = unit
    return run_cell(policy, n, m, episodes, seed, max_steps=max_steps)


def run_grid(config: ScaleConfig, *, jobs=1, progress=None) -> dict:
    """Run every cell of ``config``; the report (JSON-ready), cells in grid order.

    :param jobs: processes (the results do not depend on it).
    :param progress: optional callable ``(label)`` called after each (cell, policy) run.
    """
    start = time.perf_counter()
    units = config.units()
    runs = {}
    if jobs <= 1 or len(units) <= 1:
        for unit in units:
            runs[unit[:3]] = _run_unit(unit, config.seed, config.max_steps)
            if progress is not None:
                progress(f'{unit[0]} {unit[1]}x{unit[2]}')
    else:
        with ProcessPoolExecutor(jobs) as pool:
            pending = {pool.submit(_run_unit, u, config.seed, config.max_steps): u
                       for u in units}
            for fut in as_completed(pending):
                unit = pending[fut]
                runs[unit[:3]] = fut.result()
                if progress is not None:
                    progress(f'{unit[0]} {unit[1]}x{unit[2]}')
    cells = []
    names = list(config.policies) + (['optimal'] if config.optimal else []) \
        + (['ortools'] if config.ortools_episodes else [])
    for n in config.agents:
        for m in config.tasks:
            cell_runs = {p: runs[(p, n, m)] for p in names if (p, n, m) in runs}
            cells.append(cell_report(cell_runs))
    cpu = sum(run.cpu_seconds for run in runs.values())
    return {'seed': config.seed, 'episodes': config.episodes, 'max_steps': config.max_steps,
            'agents': list(config.agents), 'tasks': list(config.tasks),
            'policies': names, 'optimal_episodes': config.optimal_episodes,
            'ortools_episodes': config.ortools_episodes,
            'cells': cells, 'wall_seconds': time.perf_counter() - start, 'jobs': jobs,
            'decision_clock': 'thread CPU time', 'cpu_seconds': cpu,
            **config.extra}
