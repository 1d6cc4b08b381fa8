# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""``mission-planner``: train, evaluate, reproduce Table III and the shipped policies.

Examples::

    mission-planner train --agents 2 --tasks 3 --encoding order --out order_2x3.npz
    mission-planner evaluate --policy order_2x3.npz --episodes 1000 --seed 0
    mission-planner table3 --episodes 1000 --seed 0 --json out/table3.json --plots out/plots
    mission-planner ship --out src/mission_planner/mission_planner/shipped_policies
    mission-planner scale --agents 2,5,8 --tasks 4,16 --episodes 200 --seed 7 --plots out
    mission-planner op cancel 3                  # an operator command to the running mission
    mission-planner scale --agents 2,3,5,8,10 --tasks 2,4,8,16,30 --episodes 500 --seed 1 \
        --json out/scale.json --plots out/plots
"""

import argparse
from concurrent.futures import as_completed, ProcessPoolExecutor
import json
import math
import os
from pathlib import Path
import sys
import time

import numpy as np
from tqdm import tqdm

from mission_planner.experiments.evaluation import episode_mission, table3, wander_rng
from mission_planner.learning.encoding import ENCODING_NAMES
from mission_planner.learning.policy_file import (
    DEFAULT_ENCODING,
    load_policy,
    PolicyFileError,
    save_policy,
    SHIPPED_ENCODINGS,
    shipped_filename,
    shipped_policy_path,
)
from mission_planner.learning.qlearning import recipe, train
from mission_planner.learning.simulator import MissionSim

TASK_COUNTS = (1, 2, 3, 4)
ROBUSTNESS_SPEED = 0.25
#: Training processes of table3 / ship: the runs are independent and each is one core's work.
DEFAULT_JOBS = min(2, os.cpu_count() or 1)


def _train(cfg, quiet, label=''):
    with tqdm(total=cfg.total_steps, unit='step', unit_scale=True, disable=quiet,
              desc=label or f'train {cfg.encoding} {cfg.n_agents}x{cfg.n_tasks}',
              leave=False) as bar:
        result = train(cfg, progress=bar.update)
    return result


def _train_many(cfgs, quiet, jobs):
    """Train every configuration, ``jobs`` processes at a time (longest first); in order.

    Each run is seeded by its configuration alone, so the results do not depend on ``jobs``.
    """
    if jobs <= 1 or len(cfgs) <= 1:
        return [_train(cfg, quiet) for cfg in cfgs]
    results = [None] * len(cfgs)
    longest_first = sorted(range(len(cfgs)), key=lambda k: -cfgs[k].total_steps)
    with tqdm(total=sum(cfg.total_steps for cfg in cfgs), unit='step', unit_scale=True,
              disable=quiet, desc=f'train ({jobs} processes)', leave=False) as bar, \
            ProcessPoolExecutor(jobs) as pool:
        running = {pool.submit(train, cfgs[k]): k for k in longest_first}
        for done in as_completed(running):
            k = running[done]
            results[k] = done.result()
            bar.update(cfgs[k].total_steps)
    return results


def training_meta(result) -> dict:
    """Summarise a training run for the policy file."""
    return {
        **result.config.to_dict(), 'env_steps': result.env_steps,
        'train_seconds': round(result.seconds, 3),
        'steps_per_second': round(result.steps_per_second),
        'episodes': int(result.episode_steps.size), 'truncated': result.truncated,
        'final_bellman_error': float(result.bellman[-1]) if result.bellman.size else None,
    }


def _policy_from(result):
    meta = {'training': training_meta(result)}
    return result.policy(meta)


def _fmt_row(r) -> str:
    return (f"{r['tasks']:>5} {r['encoding']:>9} {r['states']:>8} {r['actions']:>4} "
            f"{r.get('states_visited', 0):>8} "
            f"{r['learned_steps']:6.3f}±{r['learned_ci95']:.3f} "
            f"{r['greedy_steps']:6.3f}±{r['greedy_ci95']:.3f} {r['optimal_steps']:6.3f} "
            f"{100 * r['gap_to_optimal']:+6.1f}% {100 * r['gap_to_greedy']:+6.1f}% "
            f"{r['livelocks']:>4} {r['train_steps']:>10} {r['train_seconds']:7.1f}")


def print_rows(rows, out=None, title=''):
    out = out or sys.stdout
    if title:
        print(title, file=out)
    print(f"{'tasks':>5} {'encoding':>9} {'states':>8} {'act':>4} {'visited':>8} "
          f"{'learned':>12} {'greedy':>12} {'optimal':>6} {'vs opt':>7} {'vs grd':>7} "
          f"{'ll':>4} {'train_steps':>10} {'train_s':>7}", file=out)
    for r in rows:
        print(_fmt_row(r), file=out)


def cmd_train(args) -> int:
    cfg = recipe(args.encoding, args.agents, args.tasks, args.seed, faithful=args.faithful,
                 total_steps=args.steps)
    result = _train(cfg, args.quiet)
    policy = _policy_from(result)
    path = save_policy(args.out, policy)
    print(f'trained {cfg.encoding} {cfg.n_agents}x{cfg.n_tasks}: {result.env_steps} steps in '
          f'{result.seconds:.1f} s ({result.steps_per_second:,.0f} steps/s), '
          f'{policy.n_states_visited} states visited -> {path} '
          f'({path.stat().st_size / 1024:.0f} KiB)')
    if args.plots:
        # Deferred: matplotlib loads only when plots are asked for.
        from mission_planner.experiments import plots

        label = f'{cfg.encoding} {cfg.n_agents}x{cfg.n_tasks}'
        plots.plot_bellman({label: result}, Path(args.plots) / 'bellman.png')
        plots.plot_learning_curve({label: result}, Path(args.plots) / 'learning_curve.png')
    return 0


def cmd_evaluate(args) -> int:
    policies = [load_policy(p) for p in args.policy]
    if args.map:
        return _evaluate_on_map(args, policies)
    with tqdm(total=len(policies), desc='evaluate', disable=args.quiet, leave=False) as bar:
        rows = table3(policies, args.episodes, args.seed, speed=args.speed,
                      max_steps=args.max_steps, progress=lambda _: bar.update())
    for row, path in zip(rows, args.policy):
        row['policy'] = str(path)
    print_rows(rows, title=f'{args.episodes} paired episodes, seed {args.seed}, '
                           f'speed {args.speed}')
    if args.json:
        _write_json(args.json, {'rows': rows})
    return 0


def _evaluate_on_map(args, policies) -> int:
    """``evaluate --map``: each learned policy against greedy on its fleet shape, on the map."""
    from mission_planner.policy.greedy import GreedyPolicy

    status = 0
    for path, policy in zip(args.policy, policies):
        n, m = policy.enc.n_agents, policy.enc.n_tasks
        args.agents, args.tasks = (n,), (m,)
        status |= cmd_on_map(args, {'greedy': GreedyPolicy, Path(path).name: (
            lambda p=path: load_policy(p))})
    return status


def _write_json(path, data):
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=2, default=_json_default) + '\n')


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f'{type(value).__name__} is not JSON serialisable')


def cmd_table3(args) -> int:
    if args.map:
        args.policy = [shipped_policy_path(2, m, args.encodings[0] if args.encodings
                                           else DEFAULT_ENCODING) for m in TASK_COUNTS]
        return _evaluate_on_map(args, [load_policy(p) for p in args.policy])
    start = time.perf_counter()
    encodings = args.encodings or list(SHIPPED_ENCODINGS)
    policies, training, results_2x2 = [], {}, {}
    problems = [(m, enc) for m in TASK_COUNTS for enc in encodings]
    if args.shipped:
        for m, enc in problems:
            path = shipped_policy_path(2, m, enc)
            if path is None:
                print(f'no shipped policy for {enc} 2x{m}', file=sys.stderr)
                return 2
            policy = load_policy(path, 2, m, enc)
            meta = policy.meta.get('training', {})
            training[(enc, m)] = {'train_steps': meta.get('env_steps', 0),
                                  'train_seconds': meta.get('train_seconds', math.nan)}
            policies.append(policy)
    else:
        results = _train_many([recipe(enc, 2, m, args.seed) for m, enc in problems],
                              args.quiet, args.jobs)
        for (m, enc), result in zip(problems, results):
            policies.append(_policy_from(result))
            training[(enc, m)] = {'train_steps': result.env_steps,
                                  'train_seconds': result.seconds}
            if m == 2:
                results_2x2[enc] = result
    labels = [f'{p.encoding} 2x{p.n_tasks}' for p in policies]
    with tqdm(total=2 * len(policies), desc='evaluate', disable=args.quiet, leave=False) as bar:
        rows = table3(policies, args.episodes, args.seed, training=training,
                      progress=lambda _: bar.update())
        robustness = table3(policies, args.episodes, args.seed, speed=args.robustness_speed,
                            training=training, progress=lambda _: bar.update())
    wall = time.perf_counter() - start
    print_rows(rows, title=f'Table III: 2 agents, {args.episodes} paired episodes, seed '
                           f'{args.seed}, speed 0.185 (trained)')
    print()
    print_rows(robustness, title=f'Robustness: same policies, agent speed '
                                 f'{args.robustness_speed} (trained at 0.185)')
    print(f'\ntable3 wall time {wall:.1f} s')
    if args.json:
        _write_json(args.json, {'rows': rows, 'robustness': robustness,
                                'wall_seconds': wall, 'policies': labels,
                                'shipped': bool(args.shipped)})
    if args.plots:
        _table3_plots(Path(args.plots), rows, policies, results_2x2, args)
    return 0


def _table3_plots(out, rows, policies, results_2x2, args):
    # Deferred: matplotlib loads only when plots are asked for.
    from mission_planner.experiments import plots

    plots.plot_steps_by_tasks(rows, out / 'fig4_steps_by_tasks.png')
    best = next((p for p in policies if p.n_tasks == 2 and p.encoding == DEFAULT_ENCODING),
                next(p for p in policies if p.n_tasks == 2))
    episode = MissionSim().run_episode(best, episode_mission(args.seed, 0, 2, 2),
                                       wander_rng(args.seed, 0))
    plots.plot_trajectories(episode, out / 'fig3a_trajectories.png',
                            title=f'{best.encoding} policy, 2 agents x 2 tasks: '
                                  f'{episode.steps} steps')
    # The paper's Fig. 3 run (Table II taken literally) beside the tuned ones.
    curves = {'paper Table II (T=20k, global alpha)': train(recipe('paper', 2, 2, args.seed,
                                                                   faithful=True))}
    curves.update({f'{enc} tuned': res for enc, res in results_2x2.items()})
    plots.plot_bellman(curves, out / 'fig3b_bellman_error.png',
                       title='Bellman error (Eq. 4), 2 agents x 2 tasks')
    plots.plot_learning_curve(curves, out / 'fig3c_learning_curve.png',
                              title='Learning curve, 2 agents x 2 tasks')


def cmd_ship(args) -> int:
    out = Path(args.out)
    problems = [(m, enc) for m in TASK_COUNTS for enc in args.encodings or SHIPPED_ENCODINGS]
    results = _train_many([recipe(enc, 2, m, args.seed) for m, enc in problems], args.quiet,
                          args.jobs)
    for (m, enc), result in zip(problems, results):
        path = save_policy(out / shipped_filename(2, m, enc), _policy_from(result))
        print(f'{path}: {result.env_steps} steps, {result.seconds:.1f} s, '
              f'{result.policy().n_states_visited} states, '
              f'{path.stat().st_size / 1024:.0f} KiB')
    return 0


def cmd_on_map(args, policies) -> int:
    """``--map``: each policy on paired map episodes (path costs), and straight lines."""
    # Deferred: the maps and the peers (scipy) load only for a map run.
    from mission_planner.experiments.map_eval import (
        format_rows,
        map_worlds,
        paired_row,
        run_on_maps,
    )

    try:
        worlds = map_worlds(args.map)
    except ValueError as exc:     # MapError: the file, one line
        print(f'error: {exc}', file=sys.stderr)
        return 2
    report = {}
    for n in args.agents:
        for m in args.tasks:
            runs = {name: run_on_maps(make, worlds, n, m, args.episodes, args.seed)
                    for name, make in policies.items()}
            first = next(iter(policies))
            runs['straight'] = run_on_maps(policies[first], worlds, n, m, args.episodes,
                                           args.seed, path_costs=False)
            base = runs[first]
            rows = [paired_row(name if name != 'straight' else f'{first} path_costs:=false',
                               run, None if name == first else base)
                    for name, run in runs.items()]
            report[f'{n}x{m}'] = rows
            print(f'\n{n} agents x {m} tasks on {args.map}, {args.episodes} paired episodes, '
                  f'seed {args.seed}')
            print(format_rows(rows, first))
    if args.json:
        _write_json(args.json, report)
    return 0


def cmd_scale(args) -> int:
    # Deferred: the peers and the benchmark (scipy) load only for this command.
    from mission_planner.experiments import scale_report
    from mission_planner.experiments.scale import run_grid, ScaleConfig
    from mission_planner.peers.registry import FAST_PEER_NAMES, PEER_NAMES

    policies = tuple(args.policies or (*FAST_PEER_NAMES, 'fleet'))
    # 'fleet' (learned, on top of auction_ls) is a column of its own, never the best peer.
    allowed = (*FAST_PEER_NAMES, 'fleet')
    unknown = sorted(set(policies) - set(allowed))
    if unknown:
        print(f'error: unknown policies {unknown}: expected some of '
              f'{" ".join(allowed)}', file=sys.stderr)
        return 2
    if args.map:
        from mission_planner.peers.registry import make_peer
        return cmd_on_map(args, {name: (lambda name=name: make_peer(name))
                                 for name in policies})
    if args.ortools_episodes > 0 and 'ortools' not in PEER_NAMES:
        print('error: the ortools column needs the optional ortools package '
              '(pip install ortools)', file=sys.stderr)
        return 2
    config = ScaleConfig(agents=args.agents, tasks=args.tasks, episodes=args.episodes,
                         seed=args.seed, policies=policies,
                         optimal=args.optimal_episodes > 0,
                         optimal_episodes=args.optimal_episodes,
                         ortools_episodes=max(args.ortools_episodes, 0),
                         max_steps=args.max_steps)
    with tqdm(total=len(config.units()), desc='scale', unit='run', disable=args.quiet,
              leave=False) as bar:
        def advance(label):
            bar.set_postfix_str(label)
            bar.update()

        report = run_grid(config, jobs=args.jobs, progress=advance)
    print(f'{args.episodes} paired episodes per cell, seed {args.seed}, step cap '
          f'{args.max_steps}; optimal on {args.optimal_episodes} episodes where m > 8')
    print(scale_report.summary_table(report))
    print()
    print(scale_report.detail_table(report))
    if config.ortools_episodes:
        print(f'\nagainst ortools (1 s solves) on the first {config.ortools_episodes} episodes:')
        print(scale_report.ortools_table(report))
    print(f"\nscale wall time {report['wall_seconds']:.1f} s ({args.jobs} processes), "
          f"{report['cpu_seconds']:.1f} CPU seconds in the runs")
    if args.json:
        _write_json(args.json, report)
    if args.plots:
        heatmap = scale_report.plot_heatmap(report, Path(args.plots) / 'scale_heatmap.png')
        print(f'heatmap: {heatmap}')
    return 0


def cmd_mismatch(args) -> int:
    if args.map:
        # On a map the mismatch is the planner's belief: straight lines where robots drive
        # paths (the straight row), against path costs.
        from mission_planner.peers.registry import make_peer

        name = args.policy or 'fleet'
        args.agents, args.tasks = (args.agents,), (args.tasks,)
        return cmd_on_map(args, {name: lambda: make_peer(name)})
    # Deferred: the peers (scipy) load only for this command.
    from mission_planner.experiments.mismatch import MismatchSpec, parse_zones, run_paired, summary
    from mission_planner.peers.registry import make_peer, PEER_NAMES

    try:
        speeds = tuple(float(v) for v in args.speeds.split(',') if v.strip())
        spec = MismatchSpec(speeds, parse_zones(args.zones))
    except ValueError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    if args.policy in PEER_NAMES:
        def factory():
            return make_peer(args.policy)
    else:
        path = args.policy or shipped_policy_path(args.agents, args.tasks, DEFAULT_ENCODING)
        policy = load_policy(path)

        def factory():
            return policy
    runs = run_paired(factory, args.agents, args.tasks, args.episodes, args.seed, spec,
                      max_steps=args.max_steps, name=args.policy or 'learned', warm=args.warm)
    row = summary(runs)
    print(f'{args.episodes} paired episodes, seed {args.seed}, {args.agents}x{args.tasks}, '
          f'policy {args.policy or "shipped learned"}, true speeds {speeds}, '
          f'{len(spec.zones)} detour zones{", warm observer" if args.warm else ""}')
    print(f"correction off {row['off']:.3f} steps, on {row['on']:.3f} steps, on - off "
          f"{row['diff']:+.3f} +- {row['ci95']:.3f} (95%), {row['gain_pct']:+.1f}% fewer steps; "
          f"live-locks off {row['livelocks_off']}, on {row['livelocks_on']}")
    factors = np.nanmean(runs['speed_factor'], axis=0)
    print('estimated speed factors (episode end, mean): ' +
          ' '.join(f'{f:.3f}' for f in factors))
    if args.json:
        _write_json(args.json, {'summary': row, 'speed_factor': factors.tolist()})
    return 0


def _int_list(text):
    try:
        values = tuple(int(v) for v in text.split(',') if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected comma separated integers, got {text!r}') \
            from None
    if not values or min(values) < 1:
        raise argparse.ArgumentTypeError(f'expected positive integers, got {text!r}')
    return values


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='mission-planner',
        description='Q-learning mission planner (2-agent paper experiments): train, evaluate, '
                    'reproduce Table III, rebuild the shipped policies, benchmark the peer '
                    'planners at scale.')
    sub = parser.add_subparsers(dest='command', required=True)

    p = sub.add_parser('train', help='train one policy and save it')
    p.add_argument('--agents', type=int, required=True)
    p.add_argument('--tasks', type=int, required=True)
    p.add_argument('--steps', type=int, default=None,
                   help='training steps T (default: the tuned recipe; 20000 with --faithful)')
    p.add_argument('--encoding', default='order', choices=ENCODING_NAMES)
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--out', required=True, help='policy file (.npz) to write')
    p.add_argument('--faithful', action='store_true',
                   help="the paper's Table II literally (global-time alpha, T=20000)")
    p.add_argument('--plots', default=None, help='directory for Bellman / learning plots')
    p.add_argument('--quiet', action='store_true', help='no progress bar')
    p.set_defaults(func=cmd_train)

    p = sub.add_parser('evaluate', help='paired evaluation against greedy and the optimum')
    p.add_argument('--policy', nargs='+', required=True, help='policy file(s)')
    p.add_argument('--episodes', type=int, default=1000)
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--speed', type=float, default=0.185, help='agent speed (robustness runs)')
    p.add_argument('--max-steps', type=int, default=100, help='step cap (live-lock)')
    p.add_argument('--json', default=None)
    p.add_argument('--quiet', action='store_true')
    _map_option(p)
    p.set_defaults(func=cmd_evaluate)

    p = sub.add_parser('table3', help='train and evaluate 2 agents x 1..4 tasks (Table III)')
    p.add_argument('--episodes', type=int, default=1000)
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--json', default=None)
    p.add_argument('--plots', default=None, help='directory for the PNG figures')
    p.add_argument('--shipped', action='store_true', help='use the shipped policies')
    p.add_argument('--encodings', nargs='+', default=None, choices=ENCODING_NAMES)
    p.add_argument('--robustness-speed', type=float, default=ROBUSTNESS_SPEED)
    p.add_argument('--jobs', type=int, default=DEFAULT_JOBS,
                   help='training processes (results do not depend on it)')
    p.add_argument('--quiet', action='store_true')
    _map_option(p)
    p.set_defaults(func=cmd_table3)

    p = sub.add_parser('ship', help='retrain every shipped policy into DIR')
    p.add_argument('--out', required=True)
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--encodings', nargs='+', default=None, choices=ENCODING_NAMES)
    p.add_argument('--jobs', type=int, default=DEFAULT_JOBS,
                   help='training processes (results do not depend on it)')
    p.add_argument('--quiet', action='store_true')
    p.set_defaults(func=cmd_ship)

    p = sub.add_parser('scale', help='every peer planner on a grid of fleet x task counts')
    p.add_argument('--agents', type=_int_list, default=(2, 3, 5, 8, 10), help='e.g. 2,3,5,8,10')
    p.add_argument('--tasks', type=_int_list, default=(2, 4, 8, 16, 30), help='e.g. 2,4,8,16,30')
    p.add_argument('--episodes', type=int, default=500, help='paired episodes per cell')
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--policies', nargs='+', default=None,
                   help='peers to run: greedy hungarian auction auction_ls, and fleet '
                        '(default: all five)')
    p.add_argument('--optimal-episodes', type=int, default=100,
                   help='episodes of the exact optimum in cells with m > 8 (all episodes for '
                        'm <= 8; 0: no optimum)')
    p.add_argument('--ortools-episodes', type=int, default=0,
                   help='episodes of the ortools column per cell (1 s solves; 0: none; needs '
                        'the optional ortools package)')
    p.add_argument('--max-steps', type=int, default=200, help='step cap (live-lock)')
    p.add_argument('--json', default=None)
    p.add_argument('--plots', default=None, help='directory for scale_heatmap.png')
    p.add_argument('--jobs', type=int, default=DEFAULT_JOBS,
                   help='processes (results do not depend on it)')
    p.add_argument('--quiet', action='store_true', help='no progress bar')
    _map_option(p)
    p.set_defaults(func=cmd_scale)
    p = sub.add_parser('mismatch', help='observer correction on vs off when the true speeds '
                       'and paths differ from the model (paired)')
    p.add_argument('--agents', type=int, default=2)
    p.add_argument('--tasks', type=int, default=3)
    p.add_argument('--speeds', default='1.5,0.5',
                   help='true speed / modelled speed per agent, cycled over the fleet')
    p.add_argument('--zones', default='',
                   help="detour zones 'x0,y0,x1,y1,factor;...' in the unit square")
    p.add_argument('--policy', default='',
                   help='a peer name or a policy file (default: the shipped learned policy)')
    p.add_argument('--episodes', type=int, default=500)
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--max-steps', type=int, default=200, help='step cap (live-lock)')
    p.add_argument('--warm', action='store_true',
                   help="the on arm's observer goes on from one episode to the next (a running "
                   'planner in one world, or one with model_file)')
    p.add_argument('--json', default=None)
    _map_option(p)
    p.set_defaults(func=cmd_mismatch)
    sub.add_parser('op', help='send an operator command to the running task server '
                              '(cancel, assign, release, forbid, allow, priority, state, '
                              'save-policy; '
                              'mission-planner op --help; run by mission_planner.cli.console)')
    return parser


def _map_option(p) -> None:
    p.add_argument('--map', default='',
                   help='run on a map: a map_server YAML (a shipped name: warehouse.yaml, '
                        "office.yaml, cave.yaml) or 'family' (generated maps); paired map "
                        'episodes with path costs, and the first policy with straight lines')


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except PolicyFileError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 1


if __name__ == '__main__':
    sys.exit(main())
