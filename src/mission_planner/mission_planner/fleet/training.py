# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Train the fleet layer's edit table in the batched simulator over random fleet shapes.

Every round draws a fleet shape (``n`` agents in ``agents``, ``m`` tasks in ``tasks``, uniform)
and runs ``episodes`` paired episodes of it through
:func:`~.evaluation.run_paired_batch` (seed ``seed_base + round``: the training seeds, far from
the benchmark's), every episode decided by a :class:`~.policy.FleetPolicy` whose
edit choice and updates go through one shared :class:`~.policy.GuidanceLearner`
(epsilon-greedy, epsilon decaying linearly to ``epsilon_end``). The table is the learner's Q;
:func:`main` writes it as the shipped policy file::

    python -m mission_planner.fleet.training --out \
        src/mission_planner/mission_planner/shipped_policies/fleet_guidance.npz
"""

import argparse
from dataclasses import asdict, dataclass
import sys
import time

import numpy as np

from mission_planner.experiments.evaluation import episode_mission, run_paired_batch
from mission_planner.fleet.edits import EDIT_NAMES
from mission_planner.fleet.policy import (
    DEFAULT_EDITS,
    FleetPolicy,
    GuidanceLearner,
    save_guidance,
)
from mission_planner.learning.simulator import PAPER_SPEED
from mission_planner.policy.protocol import DecisionInputs, Scene

#: Step cap of a training episode (the plans finish far below it).
_MAX_STEPS = 120


@dataclass
class FleetTrainingConfig:
    """What :func:`train_guidance` does (recorded in the policy file)."""

    rounds: int = 400
    episodes: int = 8
    agents: tuple = (2, 10)
    tasks: tuple = (4, 30)
    edits: int = DEFAULT_EDITS
    alpha: float = 0.002
    gamma: float = 0.3
    epsilon: float = 1.0
    epsilon_end: float = 0.3
    seed: int = 0
    #: Round r trains on evaluation seed ``seed_base + r`` (never a benchmark seed).
    seed_base: int = 100_000


def _run_round(learner, n, m, episodes, seed, edits):
    tasks = episode_mission(seed, 0, n, m, PAPER_SPEED).task_arrays()
    step = np.full(n, PAPER_SPEED)
    policies = [FleetPolicy(None, edits=edits, learner=learner, seed=seed * 1000 + e)
                for e in range(episodes)]

    def decide(idx, alloc, costs, done, xy, task_xy, dwell):
        action = np.empty((idx.size, n), dtype=np.int64)
        for r, e in enumerate(idx.tolist()):
            scene = Scene(xy[e], task_xy[e], step, tasks.radius, tasks.dwell - dwell[e])
            inputs = DecisionInputs(alloc[r], costs[r], done[r], None, scene)
            action[r] = policies[e].decide(inputs)
        return action

    steps, _ = run_paired_batch(decide, n, m, episodes, seed, max_steps=_MAX_STEPS)
    return steps, sum(p.taken for p in policies)


def train_guidance(config: FleetTrainingConfig, progress=None):
    """Learn the edit table; return ``(q, training metadata)``."""
    start = time.perf_counter()
    shapes = np.random.default_rng(config.seed)
    learner = GuidanceLearner(alpha=config.alpha, gamma=config.gamma,
                              epsilon=config.epsilon, seed=config.seed)
    taken = episodes = 0
    for r in range(config.rounds):
        frac = r / max(config.rounds - 1, 1)
        learner.epsilon = config.epsilon + frac * (config.epsilon_end - config.epsilon)
        n = int(shapes.integers(config.agents[0], config.agents[1] + 1))
        m = int(shapes.integers(max(config.tasks[0], n), config.tasks[1] + 1))
        _, took = _run_round(learner, n, m, config.episodes, config.seed_base + r,
                             config.edits)
        taken += took
        episodes += config.episodes
        if progress is not None:
            progress(r, n, m)
    seconds = time.perf_counter() - start
    training = {**asdict(config), 'updates': learner.updates, 'edits_taken': taken,
                'episodes_total': episodes, 'train_seconds': round(seconds, 1),
                'visits': learner.visits.sum(0).tolist(),
                'states_visited': int((learner.visits.sum(1) > 0).sum())}
    return learner.q, training


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog='python -m mission_planner.fleet.training',
        description="train the fleet layer's edit table (one policy file for 2-10 agents "
                    'x 1-30 tasks)')
    parser.add_argument('--out', required=True, help='policy file to write (.npz)')
    parser.add_argument('--rounds', type=int, default=FleetTrainingConfig.rounds)
    parser.add_argument('--episodes', type=int, default=FleetTrainingConfig.episodes,
                        help='paired episodes per round (one fleet shape per round)')
    parser.add_argument('--edits', type=int, default=DEFAULT_EDITS)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--quiet', action='store_true')
    args = parser.parse_args(argv)
    config = FleetTrainingConfig(rounds=args.rounds, episodes=args.episodes, edits=args.edits,
                                 seed=args.seed)

    def progress(r, n, m):
        if not args.quiet:
            print(f'round {r + 1}/{config.rounds}: {n} agents x {m} tasks', flush=True)

    q, training = train_guidance(config, progress)
    path = save_guidance(args.out, q, training)
    best = np.bincount(np.argmax(q, 1), minlength=len(EDIT_NAMES))
    print(f'{path}: {training["updates"]} updates, {training["edits_taken"]} edits taken, '
          f'{training["states_visited"]} states visited, {training["train_seconds"]} s; '
          'states preferring each edit: '
          + ', '.join(f'{name} {c}' for name, c in zip(EDIT_NAMES, best)))
    return 0


if __name__ == '__main__':
    sys.exit(main())
