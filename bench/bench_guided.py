"""Human-guided reward benchmark: a simulated operator with a hidden preference teaches the policy.

For each hidden preference (``north``: robot2 is never sent to the north half; ``type``: robot1
does the type-A tasks, each task type A or B at random; ``corner``: robot2 is never sent to the
north-east quarter, the cheap one: its exact optimum is 6% above the unconstrained optimum,
where the other two cost 21% and 26%) a simulated operator
(:mod:`~.simulated_operator`) watches repeated 2 x 3 missions of the simulator run by
the shipped learned policy and overrides it with a pin whenever its allocation breaks the
preference; every override teaches the planner's
:class:`~mission_planner.guided.reward.GuidedAdapter` (preference term on the coupling cost,
human-reward Q updates). After each new override count the adapted policy is frozen and run,
without the operator, on held-out missions: agreement (share of the planner's new assignments
the preference allows) and mean steps, against the unconstrained shipped policy on the same
missions. For scale: the shipped policy with the preference imposed exactly (as forbidden
pairs), and the exact optimum without and with the preference (what the preference itself
costs).

Seeds 9101 (operator missions and the operator's generator) and 9102 (evaluation) are used by
nothing else (the policies were trained with seed 0, the tests use 4241/4242; ``corner`` was
picked among cheap candidates by its exact optimum on seed 9201, and first run on 9201/9202).
Run (about a minute on a shared core)::

    .venv/bin/python bench/bench_guided.py --out out/guided.png
"""

import argparse
from dataclasses import replace
import json
import math
from pathlib import Path
import time

import bench_env  # noqa: F401 (first: source-tree packages)
import matplotlib
import matplotlib.pyplot as plt
import numpy as np

from mission_common.mission import Coupling, random_mission
from mission_planner.experiments.simulated_operator import (
    episode_rngs,
    evaluate,
    guided_curve,
    HiddenPreference,
    mission_tags,
    PREFERENCE_KINDS,
)
from mission_planner.guided.reward import GuidedParams
from mission_planner.learning.policy_file import DEFAULT_ENCODING, load_policy, shipped_policy_path
from mission_planner.peers.optimal import optimal_steps

matplotlib.use('Agg')
PREFERENCES = {'north': HiddenPreference('north', agent=1),
               'type': HiddenPreference('type', agent=0),
               'corner': HiddenPreference('corner', agent=1)}


def optimum(preference, n, m, episodes, seed, constrained):
    """Mean optimal steps of the evaluation missions, with the preference as forbids or not."""
    steps = []
    for e in range(episodes):
        mission_rng, _, tag_rng = episode_rngs(seed, e)
        mission = random_mission(mission_rng, n, m)
        tags = mission_tags(tag_rng, m, preference)
        if constrained:
            xy = mission.task_arrays().xy
            names = [a.name for a in mission.agents]
            tasks = tuple(replace(t, coupling=Coupling(forbidden=tuple(
                names[i] for i in range(n)
                if not preference.allows(i, j, xy, mission.world_size, tags))))
                for j, t in enumerate(mission.tasks))
            mission = replace(mission, tasks=tasks)
        steps.append(optimal_steps(mission))
    return float(np.mean(steps))


def run(kind, args):
    base = load_policy(shipped_policy_path(2, args.tasks, DEFAULT_ENCODING))
    pref = PREFERENCES[kind]
    n, m, e, seed = 2, args.tasks, args.eval_episodes, args.eval_seed
    free = evaluate(base, pref, n, m, e, seed)
    imposed = evaluate(base, pref, n, m, e, seed, as_forbids=True)
    opt_free = optimum(pref, n, m, e, seed, False)
    opt_pref = optimum(pref, n, m, e, seed, True)
    start = time.perf_counter()
    points, adapter = guided_curve(base, pref, train_seed=args.train_seed, eval_seed=seed,
                                   eval_episodes=e, max_missions=args.max_missions,
                                   params=GuidedParams(q_step=args.q_step))
    seconds = time.perf_counter() - start
    print(f'\n== {kind}: {pref.describe(["robot1", "robot2"])} (2 x {m}, shipped '
          f'{DEFAULT_ENCODING} policy, {e} evaluation missions of seed {seed}) ==')
    print(f'unconstrained policy: agreement {free.agreement:.1%}, {free.steps:.3f} steps')
    print(f'preference imposed as forbids: agreement {imposed.agreement:.1%}, '
          f'{imposed.steps:.3f} steps ({imposed.steps / free.steps - 1:+.1%})')
    print(f'optimum: {opt_free:.3f} steps unconstrained, {opt_pref:.3f} with the preference '
          f'({opt_pref / opt_free - 1:+.1%})')
    print('overrides | missions | agreement | steps | vs unconstrained | q updates | online')
    for p in points:
        online = '-' if math.isnan(p.online_agreement) else f'{p.online_agreement:.1%}'
        print(f'{p.overrides:9d} | {p.missions:8d} | {p.agreement:9.1%} | {p.steps:5.3f} | '
              f'{p.steps / free.steps - 1:+16.1%} | {p.q_updates:9d} | {online}')
    reached = next((p for p in points if p.agreement >= 0.9), None)
    last = points[-1]
    print(f'>= 90% agreement: {"after %d overrides" % reached.overrides if reached else "never"}'
          f' (bar: within 50); final {last.agreement:.1%} after {last.overrides} overrides, '
          f'{last.missions} operator missions, {seconds:.1f} s')
    print(f'final steps {last.steps:.3f}: {last.steps / free.steps - 1:+.1%} vs the '
          f'unconstrained policy (bar: within 10%), {last.steps / imposed.steps - 1:+.1%} vs '
          'the preference imposed as forbids')
    weights = {f: [round(float(v), 3) for v in w]
               for f, w in adapter.preference.effective().items()}
    print(f'learned preference term (robot1, robot2): {weights}')
    return {'kind': kind, 'preference': pref.describe(['robot1', 'robot2']),
            'unconstrained': {'agreement': free.agreement, 'steps': free.steps},
            'imposed': {'agreement': imposed.agreement, 'steps': imposed.steps},
            'optimum': {'unconstrained': opt_free, 'preference': opt_pref},
            'points': [vars(p) for p in points], 'weights': weights}


def plot(results, path):
    fig, (ax_a, ax_s) = plt.subplots(1, 2, figsize=(11, 4))
    for res, color in zip(results, ('tab:blue', 'tab:orange', 'tab:green', 'tab:red')):
        pts = res['points']
        x = [p['overrides'] for p in pts]
        ax_a.step(x, [p['agreement'] for p in pts], where='post', color=color, marker='o',
                  label=res['preference'])
        ax_a.axhline(res['unconstrained']['agreement'], color=color, ls=':', lw=1)
        ax_s.step(x, [p['steps'] for p in pts], where='post', color=color, marker='o',
                  label=res['preference'])
        ax_s.axhline(res['imposed']['steps'], color=color, ls='--', lw=1,
                     label=f'{res["kind"]}: preference imposed as forbids')
        ax_s.axhline(res['optimum']['preference'], color=color, ls='-.', lw=1,
                     label=f'{res["kind"]}: optimum with the preference')
    ax_a.axhline(0.9, color='grey', ls='--', lw=1, label='90%')
    free = results[0]['unconstrained']['steps']
    ax_s.axhline(free, color='black', ls=':', lw=1, label='unconstrained policy')
    ax_s.axhline(1.1 * free, color='grey', ls='--', lw=1, label='+10%')
    ax_a.set(xlabel='overrides learned from', ylabel='agreement with the hidden preference',
             ylim=(0.5, 1.02), title='Agreement (held-out missions, frozen policy)')
    ax_s.set(xlabel='overrides learned from', ylabel='mean mission steps',
             title='Mission steps (same missions)')
    ax_a.legend(fontsize=7, loc='lower right')
    ax_s.legend(fontsize=7, loc='upper left', bbox_to_anchor=(1.01, 1.0))   # off the curves
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, bbox_inches='tight')
    plt.close(fig)
    return path


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--preferences', default=','.join(PREFERENCE_KINDS))
    parser.add_argument('--tasks', type=int, default=3)
    parser.add_argument('--train-seed', type=int, default=9101)
    parser.add_argument('--eval-seed', type=int, default=9102)
    parser.add_argument('--eval-episodes', type=int, default=300)
    parser.add_argument('--max-missions', type=int, default=400)
    parser.add_argument('--q-step', type=float, default=GuidedParams().q_step,
                        help='step of the human-reward Q update (1e-9: the preference term only)')
    parser.add_argument('--out', default='out/guided.png')
    parser.add_argument('--json', default='')
    args = parser.parse_args()
    results = [run(kind, args) for kind in args.preferences.split(',')]
    print(f'\nplot: {plot(results, args.out)}')
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(results, indent=1))


if __name__ == '__main__':
    main()
