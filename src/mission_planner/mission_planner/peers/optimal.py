# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The exact optimum by dynamic programming over task subsets, where it fits.

A Held-Karp table (run backwards: paths from each task, shared by the agents of one step
length) gives each agent's fewest steps to do each subset of the open tasks (any order, ending
anywhere: open routes, legs of :func:`~.routes.leg_steps`); a second DP splits the task
set among the agents so that the slowest agent is fastest. That is the minimum
makespan over every plan and, since a task is only done by an agent standing on it and no step
moves an agent farther than its step length, no policy can finish sooner (radius 0, no dwell:
the simulator's count exactly; :func:`optimal_plan`, the exhaustive search of small
missions, agrees).

It fits (:func:`fits`) up to :data:`MAX_TASKS_TWO_AGENTS` open tasks for one or two planning
agents (Held-Karp, ``2^k k^2``) and :data:`MAX_TASKS` for more (the split is ``3^k`` per
agent): in the scale grid every cell with m <= 8, and 2 x 16. :class:`OptimalPolicy` plans
once and follows its routes, re-planning only when they no longer hold (tasks added, an agent
gone); beyond the limits it decides as ``auction_ls``.
"""

from dataclasses import dataclass
import functools
import itertools
import math

import numpy as np

from mission_common.costs import coupling_costs
from mission_planner.peers.auction import AuctionPolicy, same_tasks
from mission_planner.peers.routes import first_tasks, route_problem, to_global, to_local
from mission_planner.policy.protocol import DecisionInputs, NO_TRACE, PolicyBase, Scene

#: Open tasks the DP takes with one or two planning agents; with more agents.
MAX_TASKS_TWO_AGENTS = 16
MAX_TASKS = 12


def fits(n_planning: int, n_tasks: int) -> bool:
    """Whether the exact DP is run for this many planning agents and open tasks."""
    return n_tasks <= (MAX_TASKS_TWO_AGENTS if n_planning <= 2 else MAX_TASKS)


@functools.lru_cache(maxsize=None)
def _layers(k):
    """Every subset of ``k`` tasks (bit masks), grouped by size."""
    masks = np.arange(1 << k, dtype=np.int64)
    size = np.zeros(masks.size, dtype=np.int64)
    for b in range(k):
        size += (masks >> b) & 1
    return [masks[size == c] for c in range(k + 1)]


@functools.lru_cache(maxsize=None)
def _subset_pairs(k):
    """Return all ``(S, T)``, ``T`` a subset of ``S``, sorted by ``S``; where each ``S`` starts."""
    codes = np.arange(3 ** k, dtype=np.int64)
    s = np.zeros_like(codes)
    t = np.zeros_like(codes)
    for b in range(k):
        codes, digit = np.divmod(codes, 3)
        s |= (digit >= 1).astype(np.int64) << b
        t |= (digit == 2).astype(np.int64) << b
    order = np.argsort(s, kind='stable')
    s, t = s[order], t[order]
    return s, t, np.searchsorted(s, np.arange(1 << k))


def _int_table(values):
    """Step counts as the smallest integer type that holds sums of ``k`` of them.

    Step counts are small integers: int16 halves the memory the big ``(M, k, k)`` layer sums
    stream through. ``inf`` becomes a sentinel that every layer clips back to, so nothing
    overflows. Returns ``(values, sentinel)``.
    """
    finite = values[np.isfinite(values)]
    longest = float(finite.max(initial=0.0)) * values.shape[-1]
    dtype, never = (np.int16, 8000) if longest < 4000 else (np.int32, 1 << 29)
    if longest >= 1 << 28:
        dtype, never = np.float64, np.inf
    return np.where(np.isfinite(values), values, never).astype(dtype), never


def paths_from(between) -> np.ndarray:
    """``(2^k, k)``: fewest steps of a path through each subset of tasks from each of them.

    ``table[S, j]`` is the cheapest order of the tasks of ``S`` that starts at ``j`` (ends
    anywhere): the same for every agent of one step length, so an agent's best route through
    ``S`` is ``min_j start[j] + table[S, j]`` (Held-Karp run backwards, once for all agents).
    """
    k = between.shape[0]
    legs, never = _int_table(between)
    bits = 1 << np.arange(k, dtype=np.int64)
    table = np.full((1 << k, k), never, dtype=legs.dtype)
    table[bits, np.arange(k)] = 0
    for masks in _layers(k)[1:k]:
        # New first task j before a path through ``masks`` that starts at l.
        ahead = (table[masks][:, None, :] + legs[None, :, :]).min(2)      # (M, k) by j
        np.minimum(ahead, never, out=ahead)
        rows, first = np.nonzero((masks[:, None] & bits[None, :]) == 0)
        table[masks[rows] | bits[first], first] = ahead[rows, first]
    out = table.astype(np.float64)
    out[table >= never] = np.inf
    return out


def subset_costs(table, start) -> np.ndarray:
    """``(2^k,)``: one agent's fewest steps through each subset (inf with a forbidden task).

    :param table: :func:`paths_from` of the agent's step length; :param start: ``(k,)`` its
        legs to each task (inf: forbidden).
    """
    best = (table + start[None, :]).min(1)
    best[0] = 0.0
    banned = 0
    for j in np.flatnonzero(~np.isfinite(start)):
        banned |= 1 << int(j)
    if banned:
        best[(np.arange(best.size) & banned) != 0] = np.inf
    return best


def _order(table, between, start, mask):
    """Return the task order of the best route through ``mask`` (backtracking)."""
    route = [int((table[mask] + start).argmin())]
    while True:
        mask ^= 1 << route[-1]
        if not mask:
            return route
        route.append(int((between[route[-1]] + table[mask]).argmin()))


def optimal_routes(problem):
    """``(makespan, routes)`` of a minimum makespan plan (local indices), None if it doesn't fit.

    Tasks no planning agent may do are left out (as every planner leaves them).
    """
    agents = np.flatnonzero(problem.planning)
    routes = [[] for _ in range(problem.n_agents)]
    doable = np.flatnonzero(np.isfinite(problem.start_array[agents]).any(0))
    k = doable.size
    if not k:
        return 0.0, routes
    if not fits(agents.size, k):
        return None
    start = problem.start_array[np.ix_(agents, doable)]
    between = problem.between_array[np.ix_(agents, doable, doable)]
    tables, best = {}, []
    for c in range(agents.size):
        # Agents of one step length share a table (between is the same object's rows).
        key = between[c].tobytes()
        if key not in tables:
            tables[key] = paths_from(between[c])
        best.append(subset_costs(tables[key], start[c]))
    full = (1 << k) - 1
    # split[c][S]: the best makespan of agents 0..c doing exactly S.
    split = [best[0]]
    if len(best) > 2:
        s, t, starts = _subset_pairs(k)
        for g in best[1:-1]:
            split.append(np.minimum.reduceat(np.maximum(split[-1][s ^ t], g[t]), starts))
    masks = np.arange(1 << k, dtype=np.int64)
    remaining, share = full, [0] * len(best)
    for c in range(len(best) - 1, 0, -1):
        subsets = masks[(masks & remaining) == masks]
        spans = np.maximum(split[c - 1][remaining ^ subsets], best[c][subsets])
        share[c] = int(subsets[spans.argmin()])
        if c == len(best) - 1:
            makespan = float(spans.min())
        remaining ^= share[c]
    share[0] = remaining
    if len(best) == 1:
        makespan = float(best[0][full])
    for c, i in enumerate(agents):
        if share[c]:
            table = tables[between[c].tobytes()]
            order = _order(table, between[c], start[c], share[c])
            routes[i] = [int(doable[j]) for j in order]
    return makespan, routes


def mission_scene(mission, dt: float = 1.0) -> Scene:
    """Return the :class:`~mission_planner.policy.protocol.Scene` of a mission at its start."""
    tasks = mission.task_arrays()
    return Scene(mission.agent_xy(), tasks.xy, mission.agent_speeds() * dt, tasks.radius,
                 tasks.dwell, dt)


def optimal_steps_dp(mission, dt: float = 1.0) -> int:
    """Minimum steps to finish ``mission`` (the lower bound of every policy).

    A mission with a completion radius, dwell or time windows, where the leg model is not the
    simulator's count, goes to the exhaustive :func:`optimal_plan` (simulated
    exactly; n <= 3, m <= 5).
    :raises ValueError: when it fits neither.
    """
    tasks = mission.task_arrays()
    if (tasks.radius.any() or tasks.dwell.any() or tasks.window_open.any()) \
            and len(mission.agents) <= 3 and len(mission.tasks) <= 5:
        return optimal_plan(mission, dt).steps
    n, m = len(mission.agents), len(mission.tasks)
    problem = route_problem(coupling_costs(mission), np.zeros(m, dtype=bool), None,
                            mission_scene(mission, dt))
    found = optimal_routes(problem)
    if found is None:
        raise ValueError(f'the exact DP does not fit {n} agents x {m} tasks')
    return int(found[0])


class OptimalPolicy(PolicyBase):
    """Plan the exact optimum once and follow it (see the module docstring)."""

    name = 'optimal'
    encoding = 'none'
    plans_routes = True

    def __init__(self):
        self.last = NO_TRACE
        self.decisions = 0
        self.fallbacks = 0
        self.beyond = AuctionPolicy(local_search=True)
        self.reset()

    def reset(self) -> None:
        self.plan = None
        #: The makespan of the last exact plan (steps from that decision), None if none.
        self.makespan = None
        #: Whether the last decision followed an exact plan (False: decided as auction_ls).
        self.exact = False
        self._task_xy = None
        self.beyond.reset()

    def _kept(self, problem):
        """Return the exact plan's routes on ``problem`` if it still holds, else None."""
        if self.plan is None or not self.exact or not same_tasks(self._task_xy, problem.task_xy):
            return None
        kept = to_local(problem, self.plan)
        doable = np.isfinite(problem.start_array[problem.planning]).any(0)
        if kept is None or any(doable[j] for j in kept[1]):
            return None
        return kept[0]

    def decide(self, inputs: DecisionInputs) -> np.ndarray:
        self.decisions += 1
        if inputs.scene is None:
            self.reset()
            return self.beyond.decide(inputs)
        problem = route_problem(inputs.costs, inputs.done, inputs.available, inputs.scene)
        kept = self._kept(problem)
        if kept is not None:
            return first_tasks(problem, kept)
        found = optimal_routes(problem)
        if found is None:
            self.exact = False
            self.fallbacks += 1
            return self.beyond.decide(inputs)
        self.exact = True
        self.makespan, routes = found
        self.plan = to_global(problem, routes)
        self._task_xy = problem.task_xy.copy()
        return first_tasks(problem, routes)

    def preview(self, inputs: DecisionInputs) -> np.ndarray:
        """Return the exact plan's next tasks while it holds, else what ``auction_ls`` would."""
        if inputs.scene is not None:
            problem = route_problem(inputs.costs, inputs.done, inputs.available, inputs.scene)
            kept = self._kept(problem)
            if kept is not None:
                return first_tasks(problem, kept)
        return self.beyond.preview(inputs)

    def alternatives(self, inputs: DecisionInputs, alloc) -> tuple:
        """Return ``auction_ls``'s plans where it decided (the exact plan has no rivals)."""
        return (None, []) if self.exact else self.beyond.alternatives(inputs, alloc)


# --- the exhaustive search of small missions (dwell, windows and radius simulated) ---------

def _route_leg(state, speed_step, goal, radius, dwell, window_open, dt):
    """Drive one agent from ``state`` = ``(x, y, t, steps)`` onto one task until it is done.

    The arithmetic is the scalar twin of ``mission_common.motion.step_toward`` and
    ``mission_common.progress.update_progress`` (same operations in the same order), so the count
    is the simulator's, including the last partial step of the leg.
    """
    x, y, t, k = state
    gx, gy = goal
    dwell_done = 0.0
    while True:
        dx, dy = gx - x, gy - y
        dist = math.sqrt(dx * dx + dy * dy)
        scale = speed_step / dist if dist > speed_step else 1.0
        x, y = x + dx * scale, y + dy * scale
        t += dt
        k += 1
        ex, ey = x - gx, y - gy
        if math.sqrt(ex * ex + ey * ey) <= radius + 1e-9 and t >= window_open:
            dwell_done += dt
            if dwell_done >= dwell - 1e-9:
                return x, y, t, k


def _route_steps(start, speed_step, order, task_xy, radius, dwell, window_open, dt):
    """Count the steps for one agent to do ``order`` alone, simulated like ``decision_step``."""
    state = (*start, 0.0, 0)
    for j in order:
        state = _route_leg(state, speed_step, task_xy[j], radius[j], dwell[j], window_open[j],
                           dt)
    return state[3]


def _best_by_subset(start, speed_step, tasks, allowed, dt):
    """Fewest steps for one agent to do each subset of tasks (bitmask -> steps), any order.

    Depth first over task orders, each route extended by one leg from its prefix's end state
    (the same arithmetic as simulating the whole route again).
    """
    xy = [tuple(p) for p in tasks.xy.tolist()]
    radius, dwell, w_open = tasks.radius.tolist(), tasks.dwell.tolist(), tasks.window_open.tolist()
    m = len(xy)
    best = {0: 0}

    def visit(state, mask):
        for j in range(m):
            if mask >> j & 1 or not allowed[j]:
                continue
            after = _route_leg(state, speed_step, xy[j], radius[j], dwell[j], w_open[j], dt)
            new_mask = mask | 1 << j
            if after[3] < best.get(new_mask, math.inf):
                best[new_mask] = after[3]
            visit(after, new_mask)

    visit((*start, 0.0, 0), 0)
    return best


@dataclass(frozen=True)
class OptimalPlan:
    """Minimum steps to finish every task and the routes (task order per agent) achieving it."""

    steps: int
    routes: tuple[tuple[int, ...], ...]


def optimal_plan(mission, dt: float = 1.0, speeds=None) -> OptimalPlan:
    """Exact optimum by exhaustive search over assignments and task orders (n <= 3, m <= 5).

    Each agent drives its route straight from task to task; the steps of a route are simulated
    exactly as the simulator moves an allocated agent, and the makespan is the slowest route. No
    policy can finish sooner: a task is only done by an agent standing on it, and no step moves
    an agent farther than its step length, so this is the lower bound for every policy.

    :param speeds: optional ``(n,)`` speeds overriding the mission's (robustness runs).
    :raises ValueError: when the problem is too big or some task cannot be done at all.
    """
    n, m = len(mission.agents), len(mission.tasks)
    if n > 3 or m > 5:
        raise ValueError(f'exhaustive optimum is limited to 3 agents x 5 tasks, got {n} x {m}')
    tasks = mission.task_arrays()
    allowed = np.isfinite(coupling_costs(mission))
    speeds = mission.agent_speeds() if speeds is None else np.asarray(speeds, dtype=float)
    starts = [tuple(p) for p in mission.agent_xy().tolist()]
    best = [_best_by_subset(starts[i], float(speeds[i]) * dt, tasks, allowed[i].tolist(), dt)
            for i in range(n)]
    result = (math.inf, None)
    # Every assignment of tasks to agents: mixed radix over agents, one digit per task.
    for code in range(n ** m):
        masks = [0] * n
        c = code
        for j in range(m):
            masks[c % n] |= 1 << j
            c //= n
        span = max(best[i].get(masks[i], math.inf) for i in range(n))
        if span < result[0]:
            result = (span, tuple(masks))
    if not math.isfinite(result[0]):
        raise ValueError('some task cannot be done by any allowed agent')
    routes = []
    for i, mask in enumerate(result[1]):
        routes.append(_best_order(starts[i], float(speeds[i]) * dt, mask, tasks, dt))
    return OptimalPlan(int(result[0]), tuple(routes))


def _best_order(start, speed_step, mask, tasks, dt):
    xy = [tuple(p) for p in tasks.xy.tolist()]
    members = [j for j in range(len(xy)) if mask >> j & 1]
    radius, dwell, w_open = tasks.radius.tolist(), tasks.dwell.tolist(), tasks.window_open.tolist()
    return min(itertools.permutations(members),
               key=lambda o: _route_steps(start, speed_step, o, xy, radius, dwell, w_open, dt))


def optimal_steps(mission, dt: float = 1.0, speeds=None) -> int:
    """Return the minimum number of decision steps for ``mission`` (:func:`optimal_plan`)."""
    return optimal_plan(mission, dt, speeds).steps
