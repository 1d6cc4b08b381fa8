"""Training throughput and live decision latency (a benchmark, not a timed test).

* Throughput: env steps per second of the batched trainer (``qlearning.train``) against the
  plain-Python tabular Q-learning loop (``qlearning_reference.train_plain``: floats, lists and
  dicts, the scalar encoder) on the same problem (encoding, masks, rewards, schedule, n-step
  returns), measured in this run; the ratio is against that loop. The numpy loop on a batch of
  one (``train_reference``) is printed beside it for reference only. Every rate is the median
  of ``--repeats`` runs (the machine is shared: the load average is printed too).
* Latency: one live ``LearnedPolicy.decide`` (encode + lookup + relabel) on the shipped
  policies, over the decisions of 200 real episodes in order, ``--passes`` passes: median and
  99th percentile over all timed calls.

Run (from the repository root)::

    PYTHONPATH=src/mission_common:src/mission_planner python bench/bench_learning.py

The machine is shared and its speed swings within minutes: compare two versions only in runs
interleaved with each other (e.g. alternate ``PYTHONPATH`` between two trees), short ones via
``--problems order:4 --latency-tasks 4 --plain-steps 0``.
"""

import argparse
import json
import os
import time

import numpy as np

from mission_planner.experiments.evaluation import episode_mission, wander_rng
from mission_planner.experiments.reference_loop import train_plain, train_reference
from mission_planner.learning.policy_file import (
    load_policy,
    SHIPPED_ENCODINGS,
    shipped_policy_path,
)
from mission_planner.learning.qlearning import recipe, train
from mission_planner.learning.simulator import MissionSim
from mission_planner.policy.greedy import GreedyPolicy
from mission_planner.policy.protocol import DecisionInputs


def throughput(encoding, n_tasks, batched_steps, plain_steps, numpy_steps, repeats):
    """Median env steps/s of the batched trainer, the plain loop and the numpy loop.

    ``plain_steps`` 0 skips both one-env loops (no ratio). Every batched run is listed too
    (``batched_runs``): its range shows how much the machine swung.
    """
    cfg = recipe(encoding, 2, n_tasks, seed=0, total_steps=batched_steps)
    runs = [train(cfg).steps_per_second for _ in range(repeats)]
    batched = float(np.median(runs))
    row = {'encoding': encoding, 'tasks': n_tasks, 'batched_steps_per_s': batched,
           'batched_runs': runs, 'batched_steps': cfg.total_steps, 'num_envs': cfg.num_envs,
           'repeats': repeats, 'plain_steps': plain_steps, 'plain_steps_per_s': None,
           'ratio': None, 'numpy_loop_steps_per_s': None}
    if plain_steps:
        plain_cfg = recipe(encoding, 2, n_tasks, seed=0, total_steps=plain_steps)
        plain_runs = [train_plain(plain_cfg) for _ in range(repeats)]
        plain = float(np.median([r['env_steps'] / r['seconds'] for r in plain_runs]))
        numpy_loop = train_reference(recipe(encoding, 2, n_tasks, seed=0,
                                            total_steps=numpy_steps))
        row.update(plain_steps_per_s=plain, ratio=batched / plain,
                   numpy_loop_steps_per_s=numpy_loop['env_steps'] / numpy_loop['seconds'])
    return row


def _problems(text):
    """``'paper:2,order:4'`` -> ``[('paper', 2), ('order', 4)]``."""
    return [(enc, int(m)) for enc, m in (item.split(':') for item in text.split(',') if item)]


def live_states(n_tasks, episodes=200):
    """(alloc, costs, done) of every decision of greedy episodes: realistic live inputs."""
    states = []

    class Recorder(GreedyPolicy):
        def decide(self, inputs):
            states.append((inputs.alloc.copy(), inputs.costs.copy(), inputs.done.copy()))
            return super().decide(inputs)

    sim = MissionSim()
    for e in range(episodes):
        sim.run_episode(Recorder(), episode_mission(9, e, 2, n_tasks), wander_rng(9, e))
    return states


def latency(path, states, passes=5):
    """Time ``decide`` per call over the states in episode order, as a live planner sees them.

    A freshly loaded policy (its answer cache starts empty), ``passes`` passes over the states;
    median and p99 over every timed call of every pass (the first pass, cold cache, on its own
    too), minus the timer's own overhead.
    """
    timer = time.perf_counter_ns
    overhead = min(-timer() + timer() for _ in range(1000))
    policy = load_policy(path)
    elapsed = np.zeros((passes, len(states)))
    for p in range(passes):
        for k, (alloc, costs, done) in enumerate(states):
            start = timer()
            policy.decide(DecisionInputs(alloc, costs, done))
            elapsed[p, k] = (timer() - start - overhead) / 1000.0
    return {'median_us': float(np.median(elapsed)), 'p99_us': float(np.percentile(elapsed, 99)),
            'first_pass_median_us': float(np.median(elapsed[0])), 'calls': elapsed.size,
            'fallback_rate': policy.fallbacks / max(policy.decisions, 1)}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--steps', type=int, default=10_000_000, help='batched trainer steps')
    parser.add_argument('--plain-steps', type=int, default=200_000, help='plain loop steps')
    parser.add_argument('--numpy-steps', type=int, default=20_000,
                        help='steps of the numpy batch-of-one loop (printed for reference)')
    parser.add_argument('--repeats', type=int, default=3, help='runs per rate (median)')
    parser.add_argument('--passes', type=int, default=5, help='latency passes over the states')
    parser.add_argument('--problems', type=_problems, default='paper:2,paper:4,order:4',
                        help='throughput problems, encoding:tasks (2 agents); empty: none')
    parser.add_argument('--latency-tasks', default='1,2,3,4',
                        help='task counts of the latency part (shipped policies); empty: none')
    parser.add_argument('--json', default=None)
    args = parser.parse_args(argv)
    report = {'throughput': [], 'latency': [], 'load_before': os.getloadavg()}
    print(f'load average {report["load_before"][0]:.2f} (2 shared cores)')
    print(f'training throughput (env steps/s, median of {args.repeats}), same problem')
    for encoding, m in args.problems:
        row = throughput(encoding, m, args.steps, args.plain_steps, args.numpy_steps,
                         args.repeats)
        report['throughput'].append(row)
        runs = ', '.join(f'{r / 1e6:.2f}' for r in row['batched_runs'])
        line = f"  {encoding:>6} 2x{m}: batched {row['batched_steps_per_s']:>12,.0f} ({runs} M)"
        if row['ratio'] is not None:
            line += (f"  plain Python loop {row['plain_steps_per_s']:>9,.0f}  ratio "
                     f"{row['ratio']:6.1f}x  (numpy batch-of-one loop "
                     f"{row['numpy_loop_steps_per_s']:,.0f})")
        print(line)
    print(f'live decision latency (LearnedPolicy.decide, shipped policies, all calls of '
          f'{args.passes} passes)')
    for m in (int(x) for x in args.latency_tasks.split(',') if x):
        states = live_states(m)
        for encoding in SHIPPED_ENCODINGS:
            path = shipped_policy_path(2, m, encoding)
            if path is None:
                continue
            row = {'encoding': encoding, 'tasks': m, **latency(path, states, args.passes)}
            report['latency'].append(row)
            print(f"  {encoding:>6} 2x{m}: median {row['median_us']:5.2f} us  "
                  f"(first pass {row['first_pass_median_us']:5.2f} us)  "
                  f"p99 {row['p99_us']:5.2f} us  fallback {100 * row['fallback_rate']:.2f}%")
    report['load_after'] = os.getloadavg()
    print(f'load average {report["load_after"][0]:.2f} at the end')
    if args.json:
        with open(args.json, 'w') as f:
            json.dump(report, f, indent=2)


if __name__ == '__main__':
    main()
