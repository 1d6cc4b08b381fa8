r"""ROS stack benchmarks: sim-to-ROS parity and odometry-to-allocation latency.

1. **Sim-to-ROS parity**: >= 20 seeded random 2 x 3 missions, each run through the whole ROS
   stack in one process (``mission_main.run_mission``) and in the abstract simulator
   (``MissionSim``, the same policy, the same mission, the wander averaged over several seeds);
   mean decision steps must agree within 15%. ROS steps are the planner's regular decisions
   while a task was open; ``seconds x decision_rate`` is reported beside them.
2. **Odometry-in to allocation-out latency across processes**: the planner runs in its own
   process (``python -m mission_planner.node.planner_node --executor E``); this process plays task
   server and agents. Per probe it publishes one odometry message and takes the time from just
   before that publish to the DDS source timestamp of the allocations message it causes (the
   moment the planner publishes it; same machine, same system clock), i.e. odometry leaving
   the agent's process to allocation leaving the planner's. The full round trip (until this
   process's callback has it) is reported beside it, and the same probe against a trivial
   echo node (odometry in, Int32MultiArray out, no work) gives the floor of this machine.
   Probes: an agent's odometry resuming after a dropout (an immediate decision in the default
   ``event_decisions:=urgent``) and, with ``event_decisions:=all``, an odometry message that
   moves a cost level (the decided allocation flips between two positions). Targets: median
   <= 1 ms, p99 <= 20 ms.

The odometry throughput of the planner (many agents, several sender processes) is
``bench_odom_throughput.py``.

Run (about 5 minutes on 2 cores at --scale 1)::

    PYTHONPATH=src/task_server:src/agent_sim:src/mission_planner \
        ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=92 python bench/bench_ros.py
"""

import argparse
import json
import math
from pathlib import Path
import sys

import bench_env  # noqa: F401 (first: source-tree packages, local DDS)
import numpy as np
from ros_probe import (
    distance_costs,
    echo_command,
    planner_command,
    probe,
    Session,
    summarize,
)

from mission_common.mission import random_mission
from mission_planner.core.planner_core import Options, PlannerCore
from mission_planner.learning.policy_file import (
    DEFAULT_ENCODING,
    load_policy,
    shipped_policy_path,
)
from mission_planner.learning.simulator import MissionSim
from mission_planner.node.mission_main import run_mission
from mission_planner.policy.greedy import GreedyPolicy

AGENTS = ('robot1', 'robot2')


def resolve_policy(policy_file):
    path = Path(policy_file) if policy_file else shipped_policy_path(2, 3, DEFAULT_ENCODING)
    if path is None:
        sys.exit(f'no shipped {DEFAULT_ENCODING} policy for 2 x 3; pass --policy-file')
    return path, load_policy(path)


# -- 1. parity --------------------------------------------------------------------------------

def scaled_args(scale):
    return ['-p', f'decision_rate:={2.0 * scale}', '-p', f'speed:={1.48 * scale}',
            '-p', f'odom_rate:={50.0 * scale}', '-p', f'cost_rate:={10.0 * scale}',
            '-p', f'wander_period:={0.5 / scale}', '-p', f'odom_timeout:={1.0 / scale}',
            '-p', f'goal_retry_s:={1.0 / scale}']


def parity(policy_name, policy, policy_args, missions, scale, sim_runs, log):
    rows = []
    for seed in range(missions):
        mission = random_mission(np.random.default_rng(seed), 2, 3, world_size=4.0,
                                 radius=0.05, speed=1.48 * scale, agent_names=list(AGENTS))
        sim = MissionSim(dt=0.5 / scale)
        sim_steps = [sim.run_episode(policy, mission, np.random.default_rng(1000 + k)).steps
                     for k in range(sim_runs)]
        result = run_mission(['--ros-args', *scaled_args(scale), *policy_args,
                              '-p', f'seed:={seed}'], timeout=60.0 / scale + 20.0, echo=None)
        if not result.complete:
            log(f'  mission {seed}: ROS run did not complete (exit {result.exit_code})')
        rows.append({'seed': seed, 'ros_steps': result.steps,
                     'ros_time_steps': result.seconds * result.decision_rate,
                     'sim_steps': float(np.mean(sim_steps)), 'complete': result.complete,
                     'fallbacks': result.greedy_fallbacks})
        log(f'  {policy_name} mission {seed:2d}: ROS {result.steps:2d} steps '
            f'({result.seconds * result.decision_rate:5.2f} by time), sim '
            f'{np.mean(sim_steps):5.2f}')
    ros = np.mean([r['ros_steps'] for r in rows])
    ros_t = np.mean([r['ros_time_steps'] for r in rows])
    sim = np.mean([r['sim_steps'] for r in rows])
    out = {'policy': policy_name, 'missions': missions, 'scale': scale,
           'ros_mean_steps': ros, 'ros_mean_time_steps': ros_t, 'sim_mean_steps': sim,
           'diff_pct': 100.0 * (ros - sim) / sim, 'diff_time_pct': 100.0 * (ros_t - sim) / sim,
           'complete': sum(r['complete'] for r in rows), 'rows': rows}
    out['pass'] = bool(abs(out['diff_pct']) <= 15.0 and out['complete'] == missions)
    return out


# -- 2. the planner in another process ---------------------------------------------------------

TASKS = np.array([[1.0, 1.0], [3.0, 3.0], [3.0, 1.0]])
ROBOT2 = (2.0, 3.6)


def find_flip(policy):
    """Find two positions of robot1 whose decided allocations differ (robot2 fixed).

    The decisions are the planner's, from one cost matrix advanced by odometry.
    """
    grid = [(x, y) for x in np.linspace(0.3, 3.7, 12) for y in np.linspace(0.3, 3.7, 12)]
    base = grid[0]

    def decide(xy):
        core = PlannerCore(AGENTS, options=Options(events='none'))
        core.set_policy(3, policy)
        core.set_odom(0, base, 0.0)
        core.set_odom(1, ROBOT2, 0.0)
        core.set_tasks(TASKS)
        core.set_costs(distance_costs([base, ROBOT2], TASKS))
        core.set_status([0, 0, 0])
        core.set_odom(0, xy, 0.0)
        return tuple(core.decide(0.0, 'probe').alloc.tolist())

    first = decide(base)
    for xy in grid[1:]:
        other = decide(xy)
        if other != first:
            return base, first, tuple(float(v) for v in xy), other
    raise RuntimeError('no two positions of robot1 lead to different allocations')


def latency_cost_probes(session, flip, probes, spacing, background=None):
    """Alternate robot1 between the two flip positions; time odometry -> allocation."""
    p, alloc_p, q, alloc_q = flip
    player = session.player
    state = {'xy': p}

    def keep_alive():
        player.odom(0, state['xy'])
        player.odom(1, ROBOT2)
        if background is not None:
            background()

    samples, missed = [], 0
    target = {p: alloc_p, q: alloc_q}
    for k in range(probes):
        xy = q if state['xy'] == p else p
        session.spin_for(spacing, keep_alive)
        state['xy'] = xy
        sample = probe(session, lambda: player.odom(0, xy), lambda a: a == target[xy],
                       keep_alive)
        if sample is None:
            missed += 1
        else:
            samples.append(sample)
    return samples, missed


def setup_session(executor_kind, params, policy_path, workdir, flip, log, own_odom=True):
    session = Session(planner_command(executor_kind, {'policy_file': policy_path, **params}),
                      workdir / f'planner_{executor_kind}_{params["event_decisions"]}.log',
                      AGENTS, TASKS, own_odom=own_odom)
    p = flip[0]
    session.player.publish_tasks([p, ROBOT2])

    def alive():
        session.player.odom(0, p)
        session.player.odom(1, ROBOT2)

    if not session.wait(lambda: session.player.alloc == flip[1], 30.0, alive):
        session.close()
        raise RuntimeError(f'planner ({executor_kind}) never published {flip[1]}; see '
                           f'{workdir}')
    return session


def inside(session):
    """Return the planner's own odometry-callback to allocations-publish time."""
    d = session.player.diag
    return {k.replace('input_to_allocation_ms_', 'inside_'): float(v) for k, v in d.items()
            if k.startswith('input_to_allocation_ms_')}


def echo_floor(executor_kind, probes, workdir):
    """Run the same probe against a node that only answers odometry with an Int32MultiArray."""
    session = Session(echo_command(executor_kind), workdir / f'echo_{executor_kind}.log',
                      AGENTS, TASKS)
    player = session.player
    try:
        if not session.wait(lambda: player.alloc is not None, 30.0,
                            lambda: player.odom(0, (0.0, 0.0))):
            raise RuntimeError('the echo node never answered')
        samples, missed = [], 0
        for _ in range(probes):
            session.spin_for(0.05)
            sample = probe(session, lambda: player.odom(0, (0.0, 0.0)), lambda a: True)
            if sample is None:
                missed += 1
            else:
                samples.append(sample)
        return {**summarize(samples), 'missed': missed}
    finally:
        session.close()


def latency(executor_kind, policy_path, flip, probes, workdir, log):
    out = {'echo_floor': echo_floor(executor_kind, probes, workdir)}
    # (a) event_decisions:=all, odometry moving a cost level.
    params = {'decision_rate': 10.0, 'event_decisions': 'all', 'livelock_steps': 0,
              'odom_timeout': 1.0}
    session = setup_session(executor_kind, params, policy_path, workdir, flip, log)
    try:
        samples, missed = latency_cost_probes(session, flip, probes, 0.15)
        session.spin_for(0.3)
        out['cost_level'] = {**summarize(samples), 'missed': missed, **inside(session)}
    finally:
        session.close()
    # (b) default event_decisions:=urgent, robot2's odometry resuming after a dropout.
    params = {'decision_rate': 10.0, 'event_decisions': 'urgent', 'livelock_steps': 0,
              'odom_timeout': 0.15}
    session = setup_session(executor_kind, params, policy_path, workdir, flip, log)
    player = session.player
    try:
        samples, missed = [], 0
        for _ in range(max(20, probes // 4)):
            session.spin_for(0.05, lambda: (player.odom(0, flip[0]), player.odom(1, ROBOT2)))
            # robot2 falls silent: the planner takes it out (seen on robot1's odometry).
            if not session.wait(lambda: player.alloc is not None and player.alloc[1] == -1, 2.0,
                                lambda: player.odom(0, flip[0])):
                missed += 1
                continue
            session.spin_for(0.02, lambda: player.odom(0, flip[0]))
            sample = probe(session, lambda: player.odom(1, ROBOT2), lambda a: a[1] != -1)
            if sample is None:
                missed += 1
            else:
                samples.append(sample)
        session.spin_for(0.3)
        out['rejoin'] = {**summarize(samples), 'missed': missed, **inside(session)}
    finally:
        session.close()
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--missions', type=int, default=20)
    parser.add_argument('--sim-runs', type=int, default=20,
                        help='simulator runs (wander seeds) per mission')
    parser.add_argument('--scale', type=float, default=1.0,
                        help='time scale of the parity runs (1 = the real defaults)')
    parser.add_argument('--probes', type=int, default=200)
    parser.add_argument('--policy-file', default='')
    parser.add_argument('--skip', nargs='*', default=(),
                        choices=('parity', 'greedy', 'latency'))
    parser.add_argument('--json', default='')
    parser.add_argument('--workdir', default='/tmp/bench_ros')
    args = parser.parse_args(argv)
    workdir = Path(args.workdir)
    workdir.mkdir(parents=True, exist_ok=True)

    def log(line):
        print(line, flush=True)

    policy_path, policy = resolve_policy(args.policy_file)
    report = {'policy_file': str(policy_path)}
    log(f'policy {policy_path}')
    if 'parity' not in args.skip:
        log(f'== parity: {args.missions} missions, time scale {args.scale}')
        runs = [('learned', policy, ['-p', f'policy_file:={policy_path}'])]
        if 'greedy' not in args.skip:
            runs.append(('greedy', GreedyPolicy(), ['-p', 'policy:=greedy']))
        report['parity'] = []
        for name, pol, extra in runs:
            res = parity(name, pol, extra, args.missions, args.scale, args.sim_runs, log)
            report['parity'].append(res)
            log(f'parity {name}: ROS {res["ros_mean_steps"]:.2f} steps '
                f'({res["ros_mean_time_steps"]:.2f} by time), sim {res["sim_mean_steps"]:.2f}: '
                f'{res["diff_pct"]:+.1f}% ({res["diff_time_pct"]:+.1f}% by time), '
                f'{res["complete"]}/{res["missions"]} complete -> '
                f'{"PASS" if res["pass"] else "FAIL"} (<= 15%)')
    flip = find_flip(policy)
    log(f'flip: robot1 at {flip[0]} -> {flip[1]}, at {tuple(round(v, 2) for v in flip[2])} '
        f'-> {flip[3]}')
    if 'latency' not in args.skip:
        report['latency'] = {}
        for kind in ('events', 'single'):
            res = latency(kind, policy_path, flip, args.probes, workdir, log)
            report['latency'][kind] = res
            for name, s in res.items():
                ok = s.get('n') and s['median_ms'] <= 1.0 and s['p99_ms'] <= 20.0
                log(f'latency executor={kind:6s} {name:10s}: n={s.get("n", 0)} odom-in to '
                    f'allocation-out median {s.get("median_ms", math.nan):.3f} ms, p99 '
                    f'{s.get("p99_ms", math.nan):.3f} ms, max {s.get("max_ms", math.nan):.2f} '
                    f'ms (round trip median {s.get("rtt_median_ms", math.nan):.3f} ms, p99 '
                    f'{s.get("rtt_p99_ms", math.nan):.3f} ms), missed {s["missed"]}'
                    + (f'; inside the planner median {s["inside_median"]:.3f} ms, p99 '
                       f'{s["inside_p99"]:.3f} ms' if 'inside_median' in s else '')
                    + ('' if name == 'echo_floor' else f' -> {"PASS" if ok else "FAIL"}'))
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2, default=float))
    return 0


if __name__ == '__main__':
    sys.exit(main())
