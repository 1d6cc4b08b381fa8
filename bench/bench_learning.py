"""Training throughput and live decision latency (a benchmark, not a timed test).

* Throughput: env steps per second of the batched trainer (``qlearning.train``) against the
  plain one-step-at-a-time Python Q-learning loop (``qlearning_reference.train_reference``) on
  the same problem (same encoding, masks, rewards, schedule), measured in this run; the ratio
  is printed.
* Latency: one live ``LearnedPolicy.decide`` (encode + lookup + relabel) on the shipped
  policies, over the decisions of 200 real episodes in order, median and 99th percentile.

Run (from the repository root)::

    PYTHONPATH=src/mission_common:src/mission_planner python bench/bench_learning.py
"""

import argparse
import json
import time

import numpy as np

from mission_planner.evaluation import episode_mission, wander_rng
from mission_planner.policies import GreedyPolicy
from mission_planner.policy_file import load_policy, SHIPPED_ENCODINGS, shipped_policy_path
from mission_planner.qlearning import recipe, train
from mission_planner.qlearning_reference import train_reference
from mission_planner.simulator import MissionSim


def throughput(encoding, n_tasks, batched_steps, reference_steps):
    cfg = recipe(encoding, 2, n_tasks, seed=0, total_steps=batched_steps)
    batched = train(cfg)
    ref_cfg = recipe(encoding, 2, n_tasks, seed=0, total_steps=reference_steps)
    ref = train_reference(ref_cfg)
    ref_rate = ref['env_steps'] / ref['seconds']
    return {'encoding': encoding, 'tasks': n_tasks,
            'batched_steps_per_s': batched.steps_per_second,
            'reference_steps_per_s': ref_rate, 'ratio': batched.steps_per_second / ref_rate,
            'batched_steps': batched.env_steps, 'reference_steps': ref['env_steps'],
            'num_envs': cfg.num_envs}


def live_states(n_tasks, episodes=200):
    """(alloc, costs, done) of every decision of greedy episodes: realistic live inputs."""
    states = []

    class Recorder(GreedyPolicy):
        def decide(self, alloc, costs, done, available=None):
            states.append((alloc.copy(), costs.copy(), done.copy()))
            return super().decide(alloc, costs, done, available)

    sim = MissionSim()
    for e in range(episodes):
        sim.run_episode(Recorder(), episode_mission(9, e, 2, n_tasks), wander_rng(9, e))
    return states


def latency(path, states, passes=5):
    """Time ``decide`` per call over the states in episode order, as a live planner sees them.

    A freshly loaded policy (its answer cache starts empty); best of ``passes`` passes per
    state, minus the timer's own overhead.
    """
    timer = time.perf_counter_ns
    overhead = min(-timer() + timer() for _ in range(1000))
    policy = load_policy(path)
    best = np.full(len(states), np.inf)
    first = np.zeros(len(states))
    for p in range(passes):
        for k, (alloc, costs, done) in enumerate(states):
            start = timer()
            policy.decide(alloc, costs, done)
            elapsed = (timer() - start - overhead) / 1000.0
            best[k] = min(best[k], elapsed)
            if p == 0:
                first[k] = elapsed
    return {'median_us': float(np.median(best)), 'p99_us': float(np.percentile(best, 99)),
            'first_pass_median_us': float(np.median(first)),
            'fallback_rate': policy.fallbacks / max(policy.decisions, 1)}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--steps', type=int, default=10_000_000, help='batched trainer steps')
    parser.add_argument('--reference-steps', type=int, default=100_000)
    parser.add_argument('--json', default=None)
    args = parser.parse_args(argv)
    report = {'throughput': [], 'latency': []}
    print('training throughput (env steps/s), same problem, measured in this run')
    for encoding, m in (('paper', 2), ('paper', 4), ('order', 4)):
        row = throughput(encoding, m, args.steps, args.reference_steps)
        report['throughput'].append(row)
        print(f"  {encoding:>6} 2x{m}: batched {row['batched_steps_per_s']:>12,.0f}  "
              f"plain loop {row['reference_steps_per_s']:>9,.0f}  ratio {row['ratio']:7.1f}x")
    print('live decision latency (LearnedPolicy.decide, shipped policies)')
    for m in (1, 2, 3, 4):
        states = live_states(m)
        for encoding in SHIPPED_ENCODINGS:
            path = shipped_policy_path(2, m, encoding)
            if path is None:
                continue
            row = {'encoding': encoding, 'tasks': m, **latency(path, states)}
            report['latency'].append(row)
            print(f"  {encoding:>6} 2x{m}: median {row['median_us']:5.2f} us  "
                  f"(first pass {row['first_pass_median_us']:5.2f} us)  "
                  f"p99 {row['p99_us']:5.2f} us  fallback {100 * row['fallback_rate']:.2f}%")
    if args.json:
        with open(args.json, 'w') as f:
            json.dump(report, f, indent=2)


if __name__ == '__main__':
    main()
