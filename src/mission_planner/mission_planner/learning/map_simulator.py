# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Missions on an occupancy grid map: the decision step with robots that drive around walls.

The simulator's dynamics (docs/design.md, "A decision step") on a map: an allocated agent moves
``step`` along its route to the task (:meth:`~mission_common.path_costs.PathCosts.route`, the
grid's shortest path shortened where a straight segment is free, as the simulated ROS agent
drives it), an unallocated one wanders one step along a random heading unless a wall is in the
way (every step draws one heading per agent, so paired runs see the same random motion), then
progress is updated (:func:`mission_common.progress.update_progress`). What the policy believes
is the world's cost source: path lengths (``path_costs``) or straight lines on the same map,
unreachable pairs ``inf`` in both; the route planners get the same lengths as their legs.
Costs are divided by the world's cost scale, as the planner divides them.
"""

from dataclasses import dataclass
import math

import numpy as np

from mission_common.costs import cost_matrix, coupling_costs
from mission_common.map_gen import sample_free
from mission_common.maps import GridMap
from mission_common.mission import Mission, random_mission
from mission_common.path_costs import advance, PathCosts, PlanningGrid
from mission_common.progress import update_progress
from mission_common.world import WorldBounds
from mission_planner.learning.simulator import count_dual, EpisodeResult
from mission_planner.policy.protocol import DecisionInputs, Scene

#: The ROS defaults: 1.48 m/s at 2 decisions a second.
MAP_SPEED = 1.48
MAP_DT = 0.5
MAP_MAX_STEPS = 400


class MapWorld:
    """A map with its planning grid: what robots drive on and what a planner believes.

    :param path_costs: the planner's cost source: path lengths (True) or straight lines on the
        same map (unreachable pairs ``inf`` either way). Robots always drive paths.
    """

    def __init__(self, grid: GridMap, *, robot_radius: float = 0.2,
                 planning_resolution: float = 0.0, path_costs: bool = True,
                 planning: PlanningGrid | None = None, motion: PathCosts | None = None):
        self.map = grid
        self.planning = planning or PlanningGrid(grid, robot_radius, planning_resolution)
        self.motion = motion or PathCosts(self.planning)
        self.belief = self.motion if path_costs else PathCosts(self.planning, path_costs=False)
        self.bounds = WorldBounds(*grid.bounds)

    def with_path_costs(self, path_costs: bool) -> 'MapWorld':
        """Return the same map with the other cost source (sharing the grid and the routes)."""
        return MapWorld(self.map, path_costs=path_costs, planning=self.planning,
                        motion=self.motion)

    @property
    def cost_scale(self) -> float:
        return self.bounds.cost_scale

    def random_mission(self, rng: np.random.Generator, n_agents: int, n_tasks: int, *,
                       speed: float = MAP_SPEED, radius: float = 0.05) -> Mission:
        """Agents and tasks on free cells of the map's largest connected region."""
        return random_mission(rng, n_agents, n_tasks, speed=speed, radius=radius,
                              world_bounds=self.bounds.as_list(),
                              sample=lambda r, k: sample_free(r, self.planning, k))


@dataclass
class _Motion:
    """Each agent's remaining route and the task it leads to."""

    task: list
    route: list


def run_map_episode(policy, mission: Mission, world: MapWorld, rng: np.random.Generator, *,
                    dt: float = MAP_DT, max_steps: int = MAP_MAX_STEPS) -> EpisodeResult:
    """Run ``policy`` on ``mission`` on the map until every reachable task is done.

    A task no agent can reach is left out of the end condition (the ROS task server leaves it
    out of completion); an allocation of an unreachable pair counts as a dual allocation does,
    in ``dual_allocations`` (a masked policy makes none).
    """
    n, m = len(mission.agents), len(mission.tasks)
    tasks = mission.task_arrays()
    coupling = coupling_costs(mission)
    xy = mission.agent_xy()
    step = mission.agent_speeds() * dt
    done = np.zeros(m, dtype=bool)
    dwell = np.zeros(m)
    alloc = np.full(n, -1, dtype=np.int64)
    t = 0.0
    reachable = world.motion.reachable(xy, tasks.xy)
    goal_done = done | ~reachable.any(axis=0)
    motion = _Motion([-1] * n, [None] * n)
    scale = world.cost_scale
    trajectory, allocations = [xy.copy()], []
    completed_at = np.full(m, -1, dtype=np.int64)
    completed_by = np.full(m, -1, dtype=np.int64)
    bad = fallbacks = steps = 0
    between = world.belief.legs(tasks.xy)
    while not goal_done.all() and steps < max_steps:
        lengths = world.belief.lengths(xy, tasks.xy)
        costs = cost_matrix(xy, tasks, done, dwell_done=dwell, coupling=coupling,
                            lengths=lengths) / scale
        scene = Scene(xy, tasks.xy, step, tasks.radius, tasks.dwell - dwell, dt,
                      start_length=lengths, between_length=between)
        inputs = DecisionInputs(alloc, costs, done, None, scene)
        action = np.asarray(policy.decide(inputs), dtype=np.int64).reshape(n)
        fallbacks += policy.last.fallback
        allocations.append(action.copy())
        taken = action >= 0
        bad += int(count_dual(action)) + int(
            (taken & ~reachable[np.arange(n), np.maximum(action, 0)]).sum())
        xy, alloc = _move(world, motion, xy, action, done, tasks.xy, step, rng)
        t += dt
        done_b, dwell_b, by = update_progress(xy[None], alloc[None], tasks.xy[None], tasks,
                                              done[None], dwell[None], np.array([t]), dt)
        newly = done_b[0] & ~done
        done, dwell = done_b[0], dwell_b[0]
        alloc = np.where((alloc >= 0) & done[np.maximum(alloc, 0)], -1, alloc)
        steps += 1
        completed_at[newly] = steps
        completed_by[newly] = by[0][newly]
        goal_done = done | ~reachable.any(axis=0)
        trajectory.append(xy.copy())
    return EpisodeResult(
        steps=steps, livelock=not goal_done.all(), trajectory=np.array(trajectory),
        allocations=np.array(allocations, dtype=np.int64).reshape(-1, n),
        completed_at=completed_at, completed_by=completed_by, dual_allocations=bad,
        fallbacks=fallbacks, task_xy=tasks.xy.copy())


def _move(world: MapWorld, motion: _Motion, xy, action, done, task_xy, step, rng):
    """Move every agent one decision step; return the positions and the allocation kept."""
    n = len(xy)
    heading = rng.uniform(0.0, 2.0 * math.pi, size=n)
    out = xy.copy()
    alloc = np.where((action >= 0) & ~done[np.maximum(action, 0)], action, -1)
    for i in range(n):
        j = int(alloc[i])
        if j < 0:
            motion.task[i], motion.route[i] = -1, None
            target = world.bounds.clip(xy[i] + step[i] * np.array(
                [math.cos(heading[i]), math.sin(heading[i])]))
            if world.planning.line_free(xy[i], target):
                out[i] = target
            continue
        if motion.task[i] != j or motion.route[i] is None:
            motion.task[i], motion.route[i] = j, world.motion.route(xy[i], task_xy[j])
        if motion.route[i] is not None and len(motion.route[i]):
            out[i], motion.route[i] = advance(motion.route[i], xy[i], step[i])
    return out, alloc


def map_episode_mission(world: MapWorld, seed: int, episode: int, n_agents: int,
                        n_tasks: int) -> Mission:
    """Return episode ``episode``'s mission of a seeded run (the same in every paired arm)."""
    rng = np.random.default_rng([seed, episode, n_agents, n_tasks])
    return world.random_mission(rng, n_agents, n_tasks)


def wander_rng(seed: int, episode: int) -> np.random.Generator:
    return np.random.default_rng([seed, episode, 7])


@dataclass
class PairedRun:
    """Steps per episode of one policy with path costs and with straight lines, paired."""

    path_steps: np.ndarray
    straight_steps: np.ndarray
    path_bad: int
    straight_bad: int
    livelocks: int

    def summary(self) -> dict:
        diff = self.path_steps.astype(float) - self.straight_steps
        half = 1.96 * diff.std(ddof=1) / math.sqrt(diff.size) if diff.size > 1 else math.nan
        base = float(self.straight_steps.mean())
        return {'episodes': int(diff.size), 'path_steps': float(self.path_steps.mean()),
                'straight_steps': base, 'diff': float(diff.mean()), 'diff_ci95': float(half),
                'change_pct': 100.0 * float(diff.mean()) / base,
                'change_ci95_pct': 100.0 * float(half) / base,
                'unreachable_or_dual_allocations': self.path_bad + self.straight_bad,
                'livelocks': self.livelocks}


def paired_path_costs(make_policy, world: MapWorld, n_agents: int, n_tasks: int,
                      episodes: int, seed: int) -> PairedRun:
    """Run ``episodes`` missions on ``world`` with path costs and with straight lines, paired.

    :param make_policy: returns a fresh policy (one per episode and arm: route planners keep
        their plan).
    """
    arms = {True: world.with_path_costs(True), False: world.with_path_costs(False)}
    steps = {True: [], False: []}
    bad = {True: 0, False: 0}
    livelocks = 0
    for e in range(episodes):
        mission = map_episode_mission(world, seed, e, n_agents, n_tasks)
        for arm, arm_world in arms.items():
            result = run_map_episode(make_policy(), mission, arm_world, wander_rng(seed, e))
            steps[arm].append(result.steps)
            bad[arm] += result.dual_allocations
            livelocks += int(result.livelock)
        for arm_world in arms.values():
            arm_world.motion.forget()
            arm_world.belief.forget()
    return PairedRun(np.array(steps[True]), np.array(steps[False]), bad[True], bad[False],
                     livelocks)
