# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Paired evaluation of allocation policies (paper Table III, Fig. 3-4).

Episode ``e`` of an evaluation seeded ``s`` draws its mission from ``default_rng([s, e, 0])``
(:func:`mission_common.mission.random_mission`) and its wander headings from
``default_rng([s, e, 1])``, so every policy meets the same start positions and the same random
motion (paired comparison). :func:`run_sequential` runs any policy one episode at a time through
:class:`~.simulator.MissionSim`; :func:`run_batch` runs all episodes at once through the same
:func:`~.simulator.decision_step`, replaying each episode's heading stream, and gives the same
numbers (tested) much faster for a :class:`~.protocol.BatchPolicy` (greedy, learned).
"""

from dataclasses import dataclass, field
import functools
import math

import numpy as np

from mission_common.costs import cost_matrix
from mission_common.mission import random_mission
from mission_planner.learning.simulator import (
    decision_step,
    DEFAULT_MAX_STEPS,
    MissionSim,
    PAPER_SPEED,
)
from mission_planner.peers.optimal import optimal_steps
from mission_planner.policy.greedy import GreedyPolicy
from mission_planner.policy.protocol import BatchPolicy


def mission_rng(seed: int, episode: int) -> np.random.Generator:
    return np.random.default_rng([seed, episode, 0])


def wander_rng(seed: int, episode: int) -> np.random.Generator:
    return np.random.default_rng([seed, episode, 1])


@functools.lru_cache(maxsize=20_000)
def episode_mission(seed, episode, n_agents, n_tasks, speed=PAPER_SPEED):
    """Draw the mission of one evaluation episode (unit square, radius 0: the paper setting).

    Cached (a :class:`~mission_common.mission.Mission` is immutable): table3 evaluates every
    policy, greedy and the optimum on the same episodes, at two speeds.
    """
    return random_mission(mission_rng(seed, episode), n_agents, n_tasks, speed=speed)


@dataclass
class PolicyResult:
    """Steps to completion of one policy over paired episodes.

    :ivar steps: ``(E,)`` steps per episode (the step cap for a live-lock: kept, never dropped).
    :ivar livelock: ``(E,)`` bool, the episode hit the step cap.
    """

    name: str
    steps: np.ndarray
    livelock: np.ndarray
    fallbacks: int = 0
    decisions: int = 0
    extra: dict = field(default_factory=dict)

    @property
    def mean(self) -> float:
        return float(self.steps.mean())

    @property
    def ci95(self) -> float:
        """Half width of the 95% confidence interval of the mean (normal approximation)."""
        n = self.steps.size
        return float(1.96 * self.steps.std(ddof=1) / math.sqrt(n)) if n > 1 else math.nan

    @property
    def livelocks(self) -> int:
        return int(self.livelock.sum())


def run_sequential(policy, n_agents, n_tasks, episodes, seed=0, *, speed=PAPER_SPEED,
                   max_steps=DEFAULT_MAX_STEPS, name=None) -> PolicyResult:
    """Every episode through :meth:`MissionSim.run_episode` (any policy)."""
    sim = MissionSim()
    steps = np.zeros(episodes, dtype=np.int64)
    livelock = np.zeros(episodes, dtype=bool)
    fallbacks = 0
    for e in range(episodes):
        mission = episode_mission(seed, e, n_agents, n_tasks, speed)
        res = sim.run_episode(policy, mission, wander_rng(seed, e), max_steps=max_steps)
        steps[e], livelock[e] = res.steps, res.livelock
        fallbacks += res.fallbacks
    return PolicyResult(name or policy.name, steps, livelock, fallbacks, int(steps.sum()))


def run_paired_batch(decide, n_agents, n_tasks, episodes, seed=0, *, speed=PAPER_SPEED,
                     max_steps=DEFAULT_MAX_STEPS):
    """Run every episode of ``seed`` at once, deciding with ``decide``; return ``(steps, active)``.

    ``decide(idx, alloc, costs, done, xy, task_xy, dwell)`` gets the still-running episodes
    ``idx`` and their state (``(B, ...)`` arrays, ``xy`` / ``task_xy`` / ``dwell`` indexed by
    episode, the others by row) and returns their ``(B, n)`` joint actions. The missions are
    drawn as :func:`run_sequential` draws them, each episode's headings up front from its own
    stream (the numbers ``wander`` would draw step by step), and the dynamics are
    :func:`decision_step`: every caller decides on the same paired episodes.
    ``active`` marks the episodes still running at ``max_steps`` (live-locks).
    """
    n, m = n_agents, n_tasks
    missions = [episode_mission(seed, e, n, m, speed) for e in range(episodes)]
    xy = np.stack([mis.agent_xy() for mis in missions]).reshape(episodes, n, 2)
    tasks = missions[0].task_arrays()
    task_xy = np.stack([mis.task_arrays().xy for mis in missions]).reshape(episodes, m, 2)
    headings = np.stack([wander_rng(seed, e).uniform(0.0, 2.0 * np.pi, size=(max_steps, n))
                         for e in range(episodes)]).reshape(episodes, max_steps, n)
    done = np.zeros((episodes, m), dtype=bool)
    dwell = np.zeros((episodes, m))
    alloc = np.full((episodes, n), -1, dtype=np.int64)
    t = np.zeros(episodes)
    steps = np.zeros(episodes, dtype=np.int64)
    active = ~done.all(-1)
    for k in range(max_steps):
        idx = np.flatnonzero(active)
        if not idx.size:
            break
        costs = cost_matrix(xy[idx], tasks, done[idx], t=t[idx], dwell_done=dwell[idx],
                            task_xy=task_xy[idx])
        action = decide(idx, alloc[idx], costs, done[idx], xy, task_xy, dwell)
        out = decision_step(xy[idx], task_xy[idx], tasks, done[idx], dwell[idx], t[idx],
                            action, speed, 1.0, 1.0, None, heading=headings[idx, k])
        xy[idx], done[idx], dwell[idx], alloc[idx], t[idx], _ = out
        steps[idx] += 1
        active = ~done.all(-1)
    return steps, active


def run_batch(policy, n_agents, n_tasks, episodes, seed=0, *, speed=PAPER_SPEED,
              max_steps=DEFAULT_MAX_STEPS, name=None) -> PolicyResult:
    """All episodes at once through ``policy.decide_batch`` (a :class:`BatchPolicy`).

    Identical to :func:`run_sequential` (see :func:`run_paired_batch`).
    """
    fallbacks = 0

    def decide(idx, alloc, costs, done, xy, task_xy, dwell):
        nonlocal fallbacks
        action, fell_back = policy.decide_batch(alloc, costs, done)
        fallbacks += int(np.sum(fell_back))
        return action

    steps, active = run_paired_batch(decide, n_agents, n_tasks, episodes, seed, speed=speed,
                                     max_steps=max_steps)
    return PolicyResult(name or policy.name, steps, active, fallbacks, int(steps.sum()))


def optimal_result(n_agents, n_tasks, episodes, seed=0, *, speed=PAPER_SPEED) -> PolicyResult:
    """Exact optimum of every episode (the lower bound)."""
    steps = np.array([optimal_steps(episode_mission(seed, e, n_agents, n_tasks, speed))
                      for e in range(episodes)], dtype=np.int64)
    return PolicyResult('optimal', steps, np.zeros(episodes, dtype=bool))


def paired_diff_ci95(a: PolicyResult, b: PolicyResult) -> tuple[float, float]:
    """Mean and 95% half width of the per-episode difference ``a - b`` (paired episodes)."""
    diff = a.steps.astype(float) - b.steps
    n = diff.size
    half = 1.96 * diff.std(ddof=1) / math.sqrt(n) if n > 1 else math.nan
    return float(diff.mean()), float(half)


def evaluate_policy(policy, n_agents, n_tasks, episodes, seed=0, *, speed=PAPER_SPEED,
                    max_steps=DEFAULT_MAX_STEPS) -> PolicyResult:
    """Batched when the policy supports it, else one episode at a time (same numbers)."""
    runner = run_batch if isinstance(policy, BatchPolicy) else run_sequential
    return runner(policy, n_agents, n_tasks, episodes, seed, speed=speed, max_steps=max_steps)


def _row_stats(learned: PolicyResult, greedy: PolicyResult, optimal: PolicyResult) -> dict:
    diff, diff_ci = paired_diff_ci95(learned, greedy)
    return {
        'learned_steps': learned.mean, 'greedy_steps': greedy.mean,
        'optimal_steps': optimal.mean, 'learned_ci95': learned.ci95,
        'greedy_ci95': greedy.ci95, 'optimal_ci95': optimal.ci95,
        'livelocks': learned.livelocks, 'greedy_livelocks': greedy.livelocks,
        'gap_to_optimal': learned.mean / optimal.mean - 1.0,
        'gap_to_greedy': learned.mean / greedy.mean - 1.0,
        'greedy_gap_to_optimal': greedy.mean / optimal.mean - 1.0,
        'learned_minus_greedy': diff, 'learned_minus_greedy_ci95': diff_ci,
        'fallbacks': learned.fallbacks, 'decisions': learned.decisions,
    }


def table3(policies, episodes=1000, seed=0, *, speed=PAPER_SPEED, max_steps=DEFAULT_MAX_STEPS,
           training=None, progress=None) -> list[dict]:
    """Rows of the paper's Table III for ``policies`` (a list of LearnedPolicy).

    Greedy and the optimum are computed once per task count and shared by the rows (paired).

    :param training: optional ``{(encoding, n_tasks): {'train_steps', 'train_seconds'}}``.
    :param progress: optional callable ``(label)`` called after every evaluated row.
    """
    training = training or {}
    rows, cache = [], {}
    for policy in policies:
        n, m = policy.n_agents, policy.n_tasks
        if (n, m) not in cache:
            cache[(n, m)] = (
                evaluate_policy(GreedyPolicy(), n, m, episodes, seed, speed=speed,
                                max_steps=max_steps),
                optimal_result(n, m, episodes, seed, speed=speed))
        greedy, optimal = cache[(n, m)]
        learned = evaluate_policy(policy, n, m, episodes, seed, speed=speed, max_steps=max_steps)
        info = training.get((policy.encoding, m), {})
        rows.append({
            'agents': n, 'tasks': m, 'encoding': policy.encoding,
            'states': int(policy.enc.n_states), 'actions': policy.space.size,
            'states_visited': policy.n_states_visited,
            'train_steps': int(info.get('train_steps', policy.meta.get('training', {}).get(
                'total_steps', 0))),
            'train_seconds': float(info.get('train_seconds', policy.meta.get(
                'training', {}).get('train_seconds', math.nan))),
            'speed': speed, 'episodes': episodes, 'seed': seed,
            **_row_stats(learned, greedy, optimal)})
        if progress is not None:
            progress(f'{policy.encoding} {n}x{m}')
    return rows
