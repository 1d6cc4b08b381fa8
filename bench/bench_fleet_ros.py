r"""Fleet-size ROS benchmarks: sim-to-ROS parity at 5 x 10 and the default planner against greedy.

1. **Parity at 5 x 10**: seeded random 5-agent x 10-task missions run through the whole ROS
   stack in one process (``mission_main.run_mission``: the default planner, which for a fleet
   no Q-table policy covers is the learned ``fleet`` layer) and in the simulator
   (``MissionSim``, the same planner given the same scene, the wander averaged over several
   seeds); mean decision steps must agree within 15%.
2. **Outside robots, 5 x 16**: task server and planner nodes with five robots that are not this
   project's agents (:class:`outside_robot.OutsideRobot`: ``goal_pose`` in, map-frame ``odom``
   out, no wander), on the same seeded missions with the default planner and with
   ``policy:=greedy``. Mission time is from the first allocation to the last task done; the
   paired difference default - greedy is reported with its 95% half width, and every
   allocation message is checked for two agents on one task.

``--scale`` runs time that many times faster (speeds, rates and timeouts scaled together, the
step per decision unchanged); on the 2 shared cores already 2 overloads the one process (late
ticks and dropped-out robots), so the default is real time. Run (about 3 minutes)::

    ROS_DOMAIN_ID=71 .venv/bin/python bench/bench_fleet_ros.py
"""

import argparse
from dataclasses import replace
import json
import math
from pathlib import Path
import sys
import time

import bench_env  # noqa: F401 (first: source-tree packages, local DDS)
from bench_ros import scaled_args
import numpy as np
from outside_robot import OutsideRobot
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.logging import LoggingSeverity
from ros_mission import mission_seconds, record_allocations, tear_down

from mission_common.mission import random_mission
from mission_common.node_params import read_config
from mission_common.testing import overrides, spin_until
from mission_planner.learning.simulator import count_dual, MissionSim
from mission_planner.node.mission_main import run_mission
from mission_planner.node.planner_node import Planner
from mission_planner.peers.registry import make_peer
from mission_planner.policy.protocol import Scene
from mission_planner.policy.resolution import NO_POLICY_PEER
from task_server.task_server_node import build_mission, TaskServer, TaskServerConfig

WORLD, RADIUS, SPEED, RATE = 4.0, 0.05, 1.48, 2.0
DONE = 2


def names(n):
    return [f'robot{k}' for k in range(1, n + 1)]


def paired_ci(diff):
    """``(mean, 95% half width)`` of paired differences (normal approximation)."""
    diff = np.asarray(diff, dtype=float)
    half = 1.96 * diff.std(ddof=1) / math.sqrt(diff.size) if diff.size > 1 else math.inf
    return float(diff.mean()), float(half)


class SceneOf:
    """A route peer deciding on a :class:`MissionSim`'s geometry (what the planner gives it)."""

    def __init__(self, peer, sim: MissionSim):
        self.peer, self.sim = peer, sim
        self.name = peer.name

    @property
    def last(self):
        return self.peer.last

    def decide(self, inputs):
        s = self.sim
        scene = Scene(s.xy[0], s.task_xy[0], s.step_len[0], s.tasks.radius,
                      s.tasks.dwell - s.dwell_done[0], dt=s.dt)
        return self.peer.decide(replace(inputs, scene=scene))


# -- 1. parity ---------------------------------------------------------------------------------

def parity(n, m, missions, scale, sim_runs, seed0, log):
    rows = []
    for seed in range(seed0, seed0 + missions):
        mission = random_mission(np.random.default_rng(seed), n, m, world_size=WORLD,
                                 radius=RADIUS, speed=SPEED * scale, agent_names=names(n))
        sim = MissionSim(dt=1.0 / (RATE * scale))
        policy = SceneOf(make_peer(NO_POLICY_PEER), sim)
        sim_steps = [sim.run_episode(policy, mission, np.random.default_rng(1000 + k)).steps
                     for k in range(sim_runs)]
        result = run_mission(['--ros-args', *scaled_args(scale),
                              '-p', f'agents:=[{",".join(names(n))}]',
                              '-p', f'random_tasks:={m}', '-p', f'seed:={seed}'],
                             timeout=120.0 / scale + 20.0, echo=None)
        dual = sum(int(count_dual(np.asarray(a))) for a in result.allocations)
        rows.append({'seed': seed, 'ros_steps': result.steps,
                     'sim_steps': float(np.mean(sim_steps)), 'complete': result.complete,
                     'policy': result.policy, 'dual': dual})
        log(f'  mission {seed}: ROS {result.steps:2d} steps ({result.policy.split()[0]}), sim '
            f'{np.mean(sim_steps):5.2f}, dual {dual}')
    ros = float(np.mean([r['ros_steps'] for r in rows]))
    sim = float(np.mean([r['sim_steps'] for r in rows]))
    out = {'agents': n, 'tasks': m, 'missions': missions, 'ros_mean_steps': ros,
           'sim_mean_steps': sim, 'diff_pct': 100.0 * (ros - sim) / sim,
           'complete': sum(r['complete'] for r in rows), 'dual': sum(r['dual'] for r in rows),
           'rows': rows}
    out['pass'] = bool(abs(out['diff_pct']) <= 15.0 and out['complete'] == missions
                       and out['dual'] == 0)
    return out


# -- 2. outside robots -------------------------------------------------------------------------

def outside_mission(n, m, seed, policy, scale, timeout):
    """Run one mission with outside robots; return ``(seconds or nan, dual, policy label)``."""
    context = Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    nodes = []
    try:
        shared = dict(agents=names(n), odom_timeout=1.0 / scale)
        server = TaskServer(context=context, parameter_overrides=overrides(
            seed=seed, random_tasks=m, cost_rate=10.0 * scale, **shared))
        nodes.append(server)
        mission = build_mission(read_config(server, TaskServerConfig))
        for name, xy in zip(names(n), mission.agent_xy()):
            nodes.append(OutsideRobot(name, xy, speed=SPEED * scale, rate=25.0 * scale,
                                      context=context))
        probe = rclpy.create_node('fleet_probe', context=context)
        nodes.append(probe)
        allocs = record_allocations(probe)
        planner = Planner(context=context, parameter_overrides=overrides(
            policy=policy, decision_rate=RATE * scale, goal_retry_s=1.0 / scale,
            agent_speed=SPEED * scale, **shared))
        nodes.append(planner)
        for node in nodes:
            # Per-decision INFO lines of five robots cost this one process more than the bench.
            node.get_logger().set_level(LoggingSeverity.WARN)
            executor.add_node(node)
        complete = spin_until(executor, lambda: bool((server.task_status == DONE).all()),
                              timeout, 0.01)
        end = time.monotonic()
        seconds, dual = mission_seconds(allocs, complete, end)
        return seconds, dual, planner.policy_description()
    finally:
        tear_down(executor, nodes, context)


def outside(n, m, missions, scale, seed0, log, policies=('learned', 'greedy')):
    times = {p: [] for p in policies}
    dual = {p: 0 for p in policies}
    labels = {}
    for seed in range(seed0, seed0 + missions):
        line = []
        for p in policies:
            seconds, d, label = outside_mission(n, m, seed, p, scale, 120.0 / scale + 20.0)
            times[p].append(seconds * scale)  # in real (unscaled) seconds
            dual[p] += d
            labels[p] = label
            line.append(f'{p} {seconds * scale:6.2f} s')
        log(f'  mission {seed}: ' + ', '.join(line))
    a, b = policies
    diff = np.array(times[a]) - np.array(times[b])
    mean, half = paired_ci(diff[np.isfinite(diff)])
    out = {'agents': n, 'tasks': m, 'missions': missions, 'labels': labels,
           'mean_seconds': {p: float(np.nanmean(t)) for p, t in times.items()},
           'complete': {p: int(np.isfinite(t).sum()) for p, t in times.items()},
           'dual': dual, 'diff_seconds': mean, 'diff_half_width': half,
           'gain_pct': 100.0 * -mean / float(np.nanmean(times[b]))}
    out['pass'] = bool(mean + half < 0 and not any(dual.values())
                       and all(c == missions for c in out['complete'].values()))
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--parity-missions', type=int, default=10)
    parser.add_argument('--outside-missions', type=int, default=10)
    parser.add_argument('--sim-runs', type=int, default=5)
    parser.add_argument('--scale', type=float, default=1.0)
    parser.add_argument('--seed', type=int, default=500,
                        help='first mission seed (nothing was tuned on 500 and up)')
    parser.add_argument('--skip', nargs='*', default=(), choices=('parity', 'outside'))
    parser.add_argument('--json', default='')
    args = parser.parse_args(argv)

    def log(line):
        print(line, flush=True)

    report = {}
    if 'parity' not in args.skip:
        log(f'== parity 5 x 10: {args.parity_missions} missions, time x{args.scale}')
        res = report['parity'] = parity(5, 10, args.parity_missions, args.scale, args.sim_runs,
                                        args.seed, log)
        log(f'parity 5x10: ROS {res["ros_mean_steps"]:.2f} steps, sim '
            f'{res["sim_mean_steps"]:.2f}: {res["diff_pct"]:+.1f}%, '
            f'{res["complete"]}/{res["missions"]} complete, {res["dual"]} dual -> '
            f'{"PASS" if res["pass"] else "FAIL"} (<= 15%)')
    if 'outside' not in args.skip:
        log(f'== outside robots 5 x 16: {args.outside_missions} missions, default vs greedy')
        res = report['outside'] = outside(5, 16, args.outside_missions, args.scale, args.seed,
                                          log)
        secs = res['mean_seconds']
        log(f'outside 5x16: default ({res["labels"]["learned"]}) {secs["learned"]:.2f} s, '
            f'greedy {secs["greedy"]:.2f} s; paired difference {res["diff_seconds"]:+.2f} '
            f'+- {res["diff_half_width"]:.2f} s ({res["gain_pct"]:.1f}% shorter), complete '
            f'{res["complete"]}, dual {res["dual"]} -> {"PASS" if res["pass"] else "FAIL"}')
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2, default=float))
    return 0


if __name__ == '__main__':
    sys.exit(main())
