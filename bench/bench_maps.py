# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Maps: cost-field speed and memory on a large map, path costs against straight lines.

``--speed``: a generated 4000 x 4000-cell map (rooms with doors), 10 agents, 30 tasks: the
planning grid and the full cost matrix with the task-to-task legs after the map arrives, one new
task's costs, a route planner's decision from cached costs, and the process's peak resident
memory. ``--quality``: on each shipped map and on the generated family (map seeds from
``--family-seed`` on, never the ones the generator was built with), the default planner of the
fleet shape with path costs against ``path_costs:=false`` (straight lines on the same map,
robots driving the same paths) on paired missions (``mission_planner.learning.map_simulator``).
Run with ``--episodes 300`` for the figures in docs/results.md.

    python bench/bench_maps.py --speed
    python bench/bench_maps.py --quality --episodes 300 --cells 3x8,5x16 --seed 4242
"""

import argparse
import json
import os
import resource
import time

import numpy as np

from mission_common import map_gen
from mission_common.maps import GridMap, load_map
from mission_common.mission import TaskSpec
from mission_common.path_costs import PathCosts, PlanningGrid
from mission_common.world import WorldBounds
from mission_planner.learning.map_simulator import (
    map_episode_mission,
    MapWorld,
    run_map_episode,
    wander_rng,
)
from mission_planner.peers.registry import make_peer
from mission_planner.policy.protocol import DecisionInputs, Scene

MAPS = os.path.join(os.path.dirname(__file__), '..', 'src', 'mission_planner', 'maps')
SHIPPED = ('warehouse', 'office', 'cave')
#: A pose in the office's doorless room.
OFFICE_CLOSED_ROOM = (21.0, 13.0)


def big_map(seed: int, cells: int = 4000, resolution: float = 0.05) -> GridMap:
    """Build a ``cells`` x ``cells`` map of rooms with doors (the family builder, scaled up)."""
    side = cells * resolution
    small = map_gen.family_map(np.random.default_rng(seed), side=side, resolution=1.0,
                               door=3.0)
    # Each 1 m cell of the builder's map becomes a block of fine cells: walls 1 m thick.
    factor = int(round(1.0 / resolution))
    return GridMap(np.kron(small.data, np.ones((factor, factor), dtype=np.int8)), resolution)


def speed(args) -> dict:
    grid = big_map(args.seed)
    rng = np.random.default_rng(args.seed)
    start, cpu = time.perf_counter(), time.thread_time()
    planning = PlanningGrid(grid, robot_radius=0.3)
    grid_s, grid_cpu = time.perf_counter() - start, time.thread_time() - cpu
    agents = map_gen.sample_free(rng, planning, 10)
    tasks = map_gen.sample_free(rng, planning, 30)
    paths = PathCosts(planning)
    start, cpu = time.perf_counter(), time.thread_time()
    lengths = paths.lengths(agents, tasks)
    legs = paths.legs(tasks)
    costs_s, costs_cpu = time.perf_counter() - start, time.thread_time() - cpu
    new_task = map_gen.sample_free(rng, planning, 1)
    start, cpu = time.perf_counter(), time.thread_time()
    paths.lengths(agents, np.vstack([tasks, new_task]))
    new_task_s, new_task_cpu = time.perf_counter() - start, time.thread_time() - cpu
    moved = agents + rng.uniform(-0.2, 0.2, agents.shape)
    start = time.perf_counter()
    for _ in range(20):
        paths.lengths(moved, tasks)
    lookup_s = (time.perf_counter() - start) / 20
    scale = WorldBounds(*grid.bounds).cost_scale
    decide = {}
    for name in ('auction_ls', 'fleet'):
        policy = make_peer(name)
        scene = Scene(moved, tasks, 0.74, np.full(30, 0.05), start_length=lengths,
                      between_length=legs)
        samples = []
        for _ in range(10):
            t0 = time.thread_time()
            policy.decide(DecisionInputs(np.full(10, -1), lengths / scale, np.zeros(30, bool),
                                         None, scene))
            samples.append(time.thread_time() - t0)
        decide[name] = {'p50_ms': 1e3 * float(np.median(samples)),
                        'max_ms': 1e3 * float(np.max(samples))}
    return {'cells': f'{grid.width}x{grid.height}', 'resolution_m': grid.resolution,
            'planning_cells': f'{planning.shape[1]}x{planning.shape[0]}',
            'planning_resolution_m': planning.resolution,
            'unreachable_pairs': int(np.isinf(lengths).sum()),
            'grid_s': grid_s, 'cost_matrix_and_legs_s': costs_s,
            'after_map_total_s': grid_s + costs_s, 'new_task_s': new_task_s,
            'after_map_total_cpu_s': grid_cpu + costs_cpu, 'new_task_cpu_s': new_task_cpu,
            'agent_move_lookup_s': lookup_s, 'decision_from_cached_costs': decide,
            'peak_rss_mb': resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0}


def memory(args) -> dict:
    """Peak resident memory of the one-process ``mission`` on the big map, 10 x 30."""
    # Deferred: ROS only for this part (the rest of the benchmark is pure).
    import tempfile

    from mission_common.maps import save_map
    from mission_planner.node.mission_main import run_mission

    with tempfile.TemporaryDirectory() as folder:
        path = save_map(big_map(args.seed), os.path.join(folder, 'big.yaml'))
        before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
        agents = ','.join(f'robot{k}' for k in range(1, 11))
        start = time.perf_counter()
        result = run_mission(['--ros-args', '-p', f'map_file:={path}', '-p',
                              f'agents:=[{agents}]', '-p', 'random_tasks:=30'],
                             timeout=args.memory_seconds, echo=None)
    return {'peak_rss_mb': resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
            'rss_before_mb': before, 'seconds': time.perf_counter() - start,
            'decisions': result.decisions, 'tasks_done': len(result.completed),
            'error': result.error}


def paired(world_for_episode, n, m, episodes, seed, policy, optimal_episodes=0,
           closed_room=None) -> dict:
    """Paired episodes, path costs vs straight lines, on ``world_for_episode(e)``.

    The exact optimum (``optimal``, on path costs) on the first ``optimal_episodes``;
    ``closed_room`` ``(x, y)``: every mission's last task is there instead (unreachable).
    """
    steps = {True: [], False: []}
    optimum = []
    bad = livelocks = 0
    for e in range(episodes):
        world = world_for_episode(e)
        mission = map_episode_mission(world, seed, e, n, m)
        if closed_room is not None:
            mission = mission.with_tasks(mission.tasks[:-1] + (
                TaskSpec('closed_room', *closed_room, radius=0.05),))
        for arm in (True, False):
            result = run_map_episode(make_peer(policy), mission, world.with_path_costs(arm),
                                     wander_rng(seed, e))
            steps[arm].append(result.steps)
            bad += result.dual_allocations
            livelocks += int(result.livelock)
        if e < optimal_episodes:
            optimum.append(run_map_episode(make_peer('optimal'), mission, world,
                                           wander_rng(seed, e)).steps)
        world.motion.forget()
    path, straight = np.array(steps[True], float), np.array(steps[False], float)
    gap = {}
    if optimum:
        k = len(optimum)
        opt = np.array(optimum, float)
        gap = {'optimal_episodes': k, 'optimal_steps': float(opt.mean()),
               'path_over_optimal_pct': 100 * float(path[:k].mean() / opt.mean() - 1),
               'straight_over_optimal_pct': 100 * float(straight[:k].mean() / opt.mean() - 1)}
    diff = path - straight
    half = 1.96 * diff.std(ddof=1) / np.sqrt(diff.size)
    return {'episodes': episodes, 'path_steps': path.mean(), 'straight_steps': straight.mean(),
            'path_ci95': 1.96 * path.std(ddof=1) / np.sqrt(path.size),
            'straight_ci95': 1.96 * straight.std(ddof=1) / np.sqrt(straight.size),
            'diff': diff.mean(), 'diff_ci95': half,
            'change_pct': 100 * diff.mean() / straight.mean(),
            'change_ci95_pct': 100 * half / straight.mean(),
            'path_median': float(np.median(path)), 'straight_median': float(np.median(straight)),
            'unreachable_or_dual_allocations': bad, 'livelocks': livelocks,
            'path_per_episode': path.tolist(), 'straight_per_episode': straight.tolist(), **gap}


def quality(args) -> dict:
    cells = [tuple(int(v) for v in c.split('x')) for c in args.cells.split(',')]
    worlds = {name: MapWorld(load_map(os.path.join(MAPS, f'{name}.yaml'))) for name in SHIPPED}
    family = [MapWorld(map_gen.family_map(np.random.default_rng(args.family_seed + k)))
              for k in range(args.family_maps)]
    out = {}
    for n, m in cells:
        for name, world in worlds.items():
            out[f'{name} {n}x{m}'] = paired(lambda e, w=world: w, n, m, args.episodes,
                                             args.seed, args.policy, args.optimal_episodes)
            print(name, n, m, _row(out[f'{name} {n}x{m}']), flush=True)
        out[f'office closed room {n}x{m}'] = paired(
            lambda e: worlds['office'], n, m, args.closed_room_episodes, args.seed, args.policy,
            closed_room=OFFICE_CLOSED_ROOM)
        print('office closed room', n, m, _row(out[f'office closed room {n}x{m}']), flush=True)
        out[f'family {n}x{m}'] = paired(lambda e: family[e % len(family)], n, m,
                                        args.episodes, args.seed, args.policy,
                                        args.optimal_episodes)
        print('family', n, m, _row(out[f'family {n}x{m}']), flush=True)
    return out


def _row(r) -> str:
    return (f"path {r['path_steps']:.2f} ± {r['path_ci95']:.2f}, straight "
            f"{r['straight_steps']:.2f} ± {r['straight_ci95']:.2f}, paired "
            f"{r['diff']:+.2f} ± {r['diff_ci95']:.2f} ({r['change_pct']:+.1f}% ± "
            f"{r['change_ci95_pct']:.1f}%), medians {r['path_median']:g} / "
            f"{r['straight_median']:g}, bad allocations {r['unreachable_or_dual_allocations']}, "
            f"live-locks {r['livelocks']}"
            + (f", optimum {r['optimal_steps']:.2f} on {r['optimal_episodes']} (path "
               f"+{r['path_over_optimal_pct']:.1f}%, straight "
               f"+{r['straight_over_optimal_pct']:.1f}%)" if 'optimal_steps' in r else ''))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--speed', action='store_true')
    parser.add_argument('--quality', action='store_true')
    parser.add_argument('--memory', action='store_true',
                        help='peak RSS of the one-process mission on the big map, 10 x 30')
    parser.add_argument('--memory-seconds', type=float, default=30.0)
    parser.add_argument('--episodes', type=int, default=20)
    parser.add_argument('--cells', default='3x8,5x16')
    parser.add_argument('--policy', default='fleet')
    parser.add_argument('--seed', type=int, default=4242)
    parser.add_argument('--family-seed', type=int, default=9000)
    parser.add_argument('--family-maps', type=int, default=10)
    parser.add_argument('--closed-room-episodes', type=int, default=20,
                        help='office missions with one task in the doorless room')
    parser.add_argument('--optimal-episodes', type=int, default=0,
                        help='the exact optimum (path costs) on the first episodes of a cell')
    parser.add_argument('--json', default='')
    args = parser.parse_args()
    if not (args.speed or args.quality or args.memory):
        args.speed = True
    print(f'load average {os.getloadavg()[0]:.2f}, {time.strftime("%Y-%m-%d %H:%M")}',
          flush=True)
    results = {}
    if args.speed:
        results['speed'] = speed(args)
        print(json.dumps(results['speed'], indent=1), flush=True)
    if args.memory:
        results['memory'] = memory(args)
        print(json.dumps(results['memory'], indent=1), flush=True)
    if args.quality:
        results['quality'] = quality(args)
    print(f'load average {os.getloadavg()[0]:.2f}', flush=True)
    if args.json:
        with open(args.json, 'w') as f:
            json.dump(results, f, indent=1)


if __name__ == '__main__':
    main()
