# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

r"""Through ROS on a map: the default planner with path costs against ``path_costs:=false``.

Four robots that are not this project's agents (``tests/map_robots.PathRobot``: goal_pose in,
odom out, each planning its own path on the map it reads from ``map``), the map published by a
node of its own, twelve seeded tasks on free cells of a 16 m x 10 m map with a wall (negative
coordinates), the task server and the planner at their defaults but for the map and the speed.
Each seed runs twice, with path costs and with straight lines on the same map; mission time is
from the first allocation to the last task done; the paired difference is reported with its 95%
half width, and every allocation message is checked for two agents on one task.

``--parity N``: sim-to-ROS parity on the shipped warehouse map: N seeded 2 x 6 missions through
the one-process ``mission`` (task server, agent_sim agents driving the grid's paths, the
default planner) and in the map simulator (the same mission, the same planner, the wander
averaged over 5 seeds); mean decision steps. Run::

    ROS_DOMAIN_ID=72 .venv/bin/python bench/bench_maps_ros.py --missions 20 --seed 3100
    ROS_DOMAIN_ID=72 .venv/bin/python bench/bench_maps_ros.py --missions 0 --parity 10
"""

import argparse
from dataclasses import replace
import json
import math
import os
from pathlib import Path
import tempfile
import time

import bench_env  # noqa: F401 (first: source-tree packages, local DDS)
import numpy as np
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.logging import LoggingSeverity
from ros_mission import mission_seconds, record_allocations, tear_down

from map_robots import AGENTS, BOUNDS, MapPublisher, PathRobot, SPEED, wall_map, wall_mission
from mission_common.maps import load_map
from mission_common.testing import overrides, spin_until
from mission_planner.experiments.map_eval import shipped_map
from mission_planner.learning.map_simulator import MAP_SPEED, MapWorld, run_map_episode
from mission_planner.learning.simulator import count_dual
from mission_planner.node.mission_main import run_mission
from mission_planner.node.planner_node import Planner
from mission_planner.peers.registry import make_peer
from mission_planner.policy.resolution import NO_POLICY_PEER
from task_server.task_server_node import build_mission, TaskServer, TaskServerConfig


def one_mission(seed: int, path_costs: bool, folder: Path, timeout: float,
                wall_top: float = 3.0):
    """Run one mission; return ``(seconds or nan, dual allocations, blocked visits, label)``."""
    mission_file = folder / f'wall_{seed}.yaml'
    context = Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    nodes = []
    try:
        nodes.append(MapPublisher(wall_map(wall_top), context=context))
        mission = wall_mission(seed, mission_file, wall_top)
        robots = [PathRobot(a.name, (a.x, a.y), speed=SPEED, context=context)
                  for a in mission.agents]
        nodes += robots
        shared = dict(agents=AGENTS, world_bounds=BOUNDS, path_costs=path_costs)
        server = TaskServer(context=context, parameter_overrides=overrides(
            mission_file=str(mission_file), task_radius=0.1, **shared))
        nodes.append(server)
        probe = rclpy.create_node('map_probe', context=context)
        nodes.append(probe)
        allocs = record_allocations(probe)
        planner = Planner(context=context, parameter_overrides=overrides(
            agent_speed=SPEED, task_radius=0.1, **shared))
        nodes.append(planner)
        for node in nodes:
            node.get_logger().set_level(LoggingSeverity.WARN)
            executor.add_node(node)
        complete = spin_until(executor, lambda: server.board.complete, timeout, 0.01)
        end = time.monotonic()
        seconds, dual = mission_seconds(allocs, complete, end)
        return seconds, dual, sum(r.blocked_visits for r in robots), \
            planner.policy_description()
    finally:
        tear_down(executor, nodes, context)


def parity(missions: int, seed0: int) -> dict:
    """Sim-to-ROS parity on the warehouse map (see the module docstring)."""
    world = MapWorld(load_map(shipped_map('warehouse.yaml')))
    rows = []
    for seed in range(seed0, seed0 + missions):
        config = TaskServerConfig(random_tasks=6, seed=seed, map_file='warehouse.yaml')
        built = build_mission(config, world.motion)
        # The ROS agents drive at their speed parameter (1.48 m/s), not the mission's.
        mission = replace(built, agents=tuple(replace(a, speed=MAP_SPEED) for a in built.agents))
        sim = [run_map_episode(make_peer(NO_POLICY_PEER), mission, world,
                               np.random.default_rng(1000 + k)).steps for k in range(5)]
        result = run_mission(['--ros-args', '-p', 'map_file:=warehouse.yaml',
                              '-p', 'random_tasks:=6', '-p', f'seed:={seed}'],
                             timeout=120.0, echo=None)
        dual = sum(int(count_dual(np.asarray(a))) for a in result.allocations)
        rows.append({'seed': seed, 'ros_steps': result.steps, 'sim_steps': float(np.mean(sim)),
                     'complete': result.complete, 'dual': dual, 'policy': result.policy})
        print(f'  parity mission {seed}: ROS {result.steps} steps, sim {np.mean(sim):.2f}',
              flush=True)
    ros = float(np.mean([r['ros_steps'] for r in rows]))
    sim = float(np.mean([r['sim_steps'] for r in rows]))
    return {'missions': missions, 'ros_mean_steps': ros, 'sim_mean_steps': sim,
            'diff_pct': 100.0 * (ros - sim) / sim,
            'complete': sum(r['complete'] for r in rows), 'dual': sum(r['dual'] for r in rows),
            'rows': rows}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--missions', type=int, default=20)
    parser.add_argument('--seed', type=int, default=3100)
    parser.add_argument('--timeout', type=float, default=90.0)
    parser.add_argument('--parity', type=int, default=0)
    parser.add_argument('--wall-top', type=float, default=3.0,
                        help='the wall runs from the bottom (y = -5) up to here (the top: 5)')
    parser.add_argument('--json', default='')
    args = parser.parse_args()
    print(f'load average {os.getloadavg()[0]:.2f}, {time.strftime("%Y-%m-%d %H:%M")}',
          flush=True)
    if args.parity:
        out = parity(args.parity, args.seed)
        print(json.dumps({k: v for k, v in out.items() if k != 'rows'}, indent=1), flush=True)
        if args.json:
            Path(args.json).write_text(json.dumps(out, indent=1))
    if not args.missions:
        return
    times = {True: [], False: []}
    dual = blocked = 0
    label = ''
    with tempfile.TemporaryDirectory() as folder:
        for seed in range(args.seed, args.seed + args.missions):
            for arm in (True, False):
                seconds, d, b, label = one_mission(seed, arm, Path(folder), args.timeout,
                                                   args.wall_top)
                times[arm].append(seconds)
                dual += d
                blocked += b
            print(f'  mission {seed}: path costs {times[True][-1]:6.2f} s, straight '
                  f'{times[False][-1]:6.2f} s', flush=True)
    path, straight = np.array(times[True]), np.array(times[False])
    diff = path - straight
    ok = np.isfinite(diff)
    half = 1.96 * diff[ok].std(ddof=1) / math.sqrt(ok.sum()) if ok.sum() > 1 else math.nan
    out = {'missions': args.missions, 'policy': label, 'wall_top': args.wall_top,
           'complete': {'path': int(np.isfinite(path).sum()),
                        'straight': int(np.isfinite(straight).sum())},
           'mean_seconds': {'path': float(np.nanmean(path)),
                            'straight': float(np.nanmean(straight))},
           'diff_seconds': float(diff[ok].mean()), 'diff_half_width': float(half),
           'change_pct': 100.0 * float(diff[ok].mean()) / float(np.nanmean(straight)),
           'dual_allocations': dual, 'robot_visits_to_blocked_cells': blocked}
    print(json.dumps(out, indent=1))
    print(f'load average {os.getloadavg()[0]:.2f}', flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1))


if __name__ == '__main__':
    main()
