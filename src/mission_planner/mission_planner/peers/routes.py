# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The route model the route planners share: leg step counts, plans, plan keys, insertion.

A route is the ordered list of tasks one agent will do; the agent drives straight from task to
task, so a leg from a point at distance ``d`` of task ``j`` takes ``ceil((d - radius_j) / step)``
decision steps (at least one), plus the dwell steps past the arrival step. In the paper setting
(radius 0, no dwell) this is exactly the simulator's count. A plan is one route per agent; it is
judged by its **key**: the makespan (slowest route), then how many routes take that long, then
the total of all routes, smaller is better.

Everything here works on a :class:`RouteProblem`: the open tasks of one decision in local
indices ``0..k-1``. The planners' inner loops are plain Python over nested lists: the problems
are small (tens of tasks), where a numpy call costs more than the arithmetic it replaces.
"""

from dataclasses import dataclass
import math

import numpy as np

INF = math.inf
#: Tolerance of the ceil: a leg of exactly k steps in exact arithmetic is k steps.
_EPS = 1e-9
#: A regret larger than any step count: a task only one agent may do goes first.
_NO_SECOND = 2.0 ** 24
#: Scores of two step counts in one float (both below 2^24 steps: exact in float64).
_SCALE = 2.0 ** 24


@dataclass
class RouteProblem:
    """The open tasks of one decision, as the route planners see them.

    :ivar tasks: global task index of each local task (``k``).
    :ivar start: ``start[i][j]``: steps from agent ``i``'s position to task ``j`` (``inf``: agent
        ``i`` may not do ``j``: a forbidden pair, or ``i`` unavailable).
    :ivar between: ``between[i][l][j]``: steps from task ``l`` to task ``j`` for agent ``i``
        (agents of one step length share one table).
    :ivar into: ``into[i][j][l] = between[i][l][j]`` (the same object when symmetric).
    :ivar planning: agents that may take some task.
    :ivar task_xy: ``(m, 2)`` every task's position (the fingerprint of a remembered plan).
    :ivar start_array: ``(n, k)``; :ivar between_array: ``(n, k, k)`` the same, as arrays.
    """

    tasks: list
    start: list
    between: list
    into: list
    planning: list
    task_xy: np.ndarray
    start_array: np.ndarray
    between_array: np.ndarray

    @property
    def n_agents(self) -> int:
        return len(self.start)

    @property
    def n_tasks(self) -> int:
        return len(self.tasks)

    def legs(self) -> np.ndarray:
        """Return the legs as one ``(n, k + 1, k)`` array.

        Row 0 is from the agent, row ``1 + l`` from task ``l`` (inf: not allowed).
        """
        legs = np.concatenate([self.start_array[:, None, :], self.between_array], axis=1)
        return np.where(np.isfinite(self.start_array)[:, None, :], legs, np.inf)


def leg_steps(dist, step, radius=0.0, dwell_left=0.0, dt=1.0):
    """Count the steps of a leg: ``max(ceil((dist - radius) / step), 1)`` + later dwell steps."""
    travel = np.maximum(np.ceil((np.asarray(dist) - radius) / step - _EPS), 1.0)
    if np.any(dwell_left):
        travel = travel + np.maximum(np.ceil(np.asarray(dwell_left) / dt - _EPS) - 1.0, 0.0)
    return travel


def route_problem(costs, done, available, scene) -> RouteProblem:
    """Build the :class:`RouteProblem` of one decision from the policy inputs and its scene."""
    costs = np.asarray(costs, dtype=float)
    n, m = costs.shape
    open_tasks = np.flatnonzero(~np.asarray(done, dtype=bool))
    agent_xy = np.asarray(scene.agent_xy, dtype=float).reshape(n, 2)
    task_xy = np.asarray(scene.task_xy, dtype=float).reshape(m, 2)
    step = np.asarray(scene.step, dtype=float)
    shared_step = step.ndim == 0 or not n or bool(step.min() == step.max())
    radius = 0.0 if scene.radius is None else np.asarray(scene.radius, float)[open_tasks]
    dwell = 0.0 if scene.dwell_left is None else np.asarray(scene.dwell_left, float)[open_tasks]
    # All-zero radii or dwell act as none (the scalar skips their array arithmetic).
    has_radius = scene.radius is not None and bool(radius.any())
    radius = radius if has_radius else 0.0
    dwell = dwell if scene.dwell_left is not None and dwell.any() else 0.0
    if scene.start_length is not None:
        # A map's path lengths (the cost source's), agents' rows then tasks'.
        dist = np.concatenate([
            np.asarray(scene.start_length, dtype=float).reshape(n, m)[:, open_tasks],
            np.asarray(scene.between_length, dtype=float)[np.ix_(open_tasks, open_tasks)]])
    else:
        points = np.concatenate([agent_xy, task_xy[open_tasks]])
        # hypot of coordinate differences: a third of the time of the squared-sum form.
        dist = np.hypot(points[:, 0, None] - points[None, n:, 0],
                        points[:, 1, None] - points[None, n:, 1])   # (n + k, k)
    symmetric = True
    if scene.start_factor is not None or scene.between_factor is not None:
        # The part of a leg travelled (to the task's radius) takes factor x as long.
        factor, symmetric = _leg_factor(scene, n, open_tasks)
        dist = dist * factor if not has_radius else radius + (dist - radius) * factor
    allowed = np.isfinite(costs[:, open_tasks])
    if available is not None:
        allowed &= np.asarray(available, dtype=bool)[:, None]
    if shared_step:
        legs = leg_steps(dist, float(step.flat[0]) if n else 1.0, radius, dwell, scene.dt)
        start = np.where(allowed, legs[:n], np.inf)
        between = np.broadcast_to(legs[n:], (n,) + legs[n:].shape)
        shared = legs[n:].tolist()
        symmetric = symmetric and not has_radius and np.isscalar(dwell)
        into = shared if symmetric else legs[n:].T.tolist()
        between_l, into_l = [shared] * n, [into] * n
    else:
        start = np.stack([np.where(allowed[i], leg_steps(dist[i], step[i], radius, dwell,
                                                         scene.dt), np.inf) for i in range(n)])
        between = np.stack([leg_steps(dist[n:], step[i], radius, dwell, scene.dt)
                            for i in range(n)]).reshape(n, open_tasks.size, open_tasks.size)
        between_l = between.tolist()
        into_l = between.transpose(0, 2, 1).tolist()
    return RouteProblem(open_tasks.tolist(), start.reshape(n, -1).tolist(), between_l, into_l,
                        allowed.any(1).tolist(), task_xy, start.reshape(n, -1), between)


def _leg_factor(scene, n, open_tasks) -> tuple[np.ndarray, bool]:
    """Return the ``(n + k, k)`` multipliers of the legs' distances (agents', then tasks' rows).

    From the scene's ``start_factor`` ``(n, m)`` and ``between_factor`` ``(m, m)`` (None: 1);
    also whether the task-task factors are symmetric (the legs' table then is its transpose).
    """
    k = open_tasks.size
    factor = np.ones((n + k, k))
    if scene.start_factor is not None:
        start = np.asarray(scene.start_factor, dtype=float).reshape(n, -1)
        factor[:n] = start if start.shape[1] == k else start.take(open_tasks, 1)
    symmetric = True
    if scene.between_factor is not None:
        between = np.asarray(scene.between_factor, dtype=float)
        if len(between) != k:
            between = between.take(open_tasks, 0).take(open_tasks, 1)
        factor[n:] = between
        symmetric = bool(np.array_equal(between, between.T))
    return factor, symmetric


def route_time(problem, i, route) -> float:
    """Count the steps for agent ``i`` to do ``route`` (local task indices) in order."""
    if not route:
        return 0.0
    between = problem.between[i]
    total = problem.start[i][route[0]]
    for p in range(1, len(route)):
        total += between[route[p - 1]][route[p]]
    return float(total)


def route_times(problem, routes) -> list:
    return [route_time(problem, i, r) for i, r in enumerate(routes)]


def plan_key(times) -> tuple:
    """``(makespan, routes at the makespan, total)``: the order plans are compared in."""
    span = max(times, default=0.0)
    return float(span), (sum(1 for t in times if t == span) if span > 0 else 0), \
        float(sum(times))


def best_insertion(problem, i, route, c):
    """Find the cheapest insertion of task ``c`` into agent ``i``'s ``route``.

    :returns: ``(added steps, position)`` (``inf`` if ``i`` may not do ``c``; the earliest
        position on ties).
    """
    start = problem.start[i]
    if start[c] == INF:
        return INF, 0
    if not route:
        return start[c], 0
    between = problem.between[i]
    onward, arriving = between[c], problem.into[i][c]
    prev = route[0]
    best, where = start[c] + onward[prev] - start[prev], 0
    for p in range(1, len(route)):
        nxt = route[p]
        added = arriving[prev] + onward[nxt] - between[prev][nxt]
        if added < best:
            best, where = added, p
        prev = nxt
    if arriving[prev] < best:
        best, where = arriving[prev], len(route)
    return best, where


def _best_edge(problem, i, route, c):
    """Find :func:`best_insertion` as ``(added steps, node before, node after)``.

    -1 before is the agent's position, -1 after the end of the route.
    """
    added, where = best_insertion(problem, i, route, c)
    return (added, route[where - 1] if where else -1,
            route[where] if where < len(route) else -1)


def regret_insert(problem, routes, times, unassigned, order='regret') -> None:
    """Sequential single-item auction, makespan objective, regret order (in place).

    Every round, each planning agent bids on each unassigned task the time its route would take
    with the task inserted at the cheapest position; the task whose best bid is furthest below
    its second best (the largest regret: the one that hurts most if its best agent does not take
    it; the larger best bid first on ties, then the lower index) goes to its best bidder (fewer
    added steps first, then the lower index). ``order='cheapest'`` takes the task of the lowest
    best bid instead (the classic min-max auction: fewer added steps, then the lower index, on
    ties). Only the winner's bids change, and of its route
    only the edge the task went into: each remaining task's cheapest insertion there is updated
    from the two new edges (recomputed only if it was the replaced edge), and each task's two
    best bids from the winner's new bid.
    """
    agents = [i for i, ok in enumerate(problem.planning) if ok]
    alive = sorted(unassigned)
    if not alive or not agents:
        return
    k = problem.n_tasks
    # Per planning agent (its slot in ``agents``): the cheapest insertion of each task c into
    # its route, ``added[s][c]`` steps between the nodes ``before[s][c]`` and ``after[s][c]``
    # (-1: the agent's position, the end of the route). Flat lists: the loops below are the
    # hot path of every planner, and list indexing is the cheapest access Python has.
    added, before, after = [], [], []
    for i in agents:
        route = routes[i]
        if not route:
            added.append(list(problem.start[i]))
            before.append([-1] * k)
            after.append([-1] * k)
            continue
        a_i, b_i, f_i = [INF] * k, [-1] * k, [-1] * k
        for c in alive:
            a_i[c], b_i[c], f_i[c] = _best_edge(problem, i, route, c)
        added.append(a_i)
        before.append(b_i)
        after.append(f_i)
    slots = range(len(agents))
    span = [times[i] for i in agents]
    by_regret = order == 'regret'
    # Per task: best slot, best bid, its added steps, second slot, second bid; and its score
    # as one float: (regret, best bid) or (-best bid, -added), lexicographically (-inf: no
    # planning agent may do it).
    best_slot, best_bid, best_added = [-1] * k, [INF] * k, [INF] * k
    second_slot, second_bid, score = [-1] * k, [INF] * k, [-INF] * k

    def rerank(c):
        w = s = -1
        b1 = b2 = wa = INF
        for j in slots:
            a = added[j][c]
            bid = span[j] + a
            if bid < b1 or (bid == b1 and a < wa):
                s, b2, w, b1, wa = w, b1, j, bid, a
            elif bid < b2:
                s, b2 = j, bid
        best_slot[c], best_bid[c], best_added[c], second_slot[c], second_bid[c] = \
            w, b1, wa, s, b2

    def rescore(c):
        b1 = best_bid[c]
        if b1 == INF:
            score[c] = -INF
        elif by_regret:
            gap = second_bid[c] - b1
            score[c] = (gap if gap < _NO_SECOND else _NO_SECOND) * _SCALE + b1
        else:
            score[c] = -(b1 * _SCALE + best_added[c])

    for c in alive:
        rerank(c)
        rescore(c)
    while alive:
        # max() returns the first of the highest: the lower index on equal scores.
        choice = max(alive, key=score.__getitem__)
        if score[choice] == -INF:
            return            # what is left no planning agent may do
        sw = best_slot[choice]
        w = agents[sw]
        route = routes[w]
        add_w, before_w, after_w = added[sw], before[sw], after[sw]
        x, prev, nxt = choice, before_w[choice], after_w[choice]
        route.insert(0 if prev < 0 else route.index(prev) + 1, x)
        times[w] += add_w[x]
        span[sw] = t_w = times[w]
        alive.remove(x)
        start, between, into = problem.start[w], problem.between[w], problem.into[w]
        into_x = start[x] if prev < 0 else between[prev][x]
        x_next = between[x][nxt] if nxt >= 0 else 0.0
        # The two edges that replaced (prev, nxt), prev -> x and x -> nxt, as rows over c:
        # via prev -> c -> x -> nxt costs from_prev[c] + to_x[c] - into_x, via prev -> x -> c
        # -> nxt from_x[c] + (to_next[c] - x_next) (to_next 0 at the route's end).
        from_prev = start if prev < 0 else between[prev]
        to_x, from_x = into[x], between[x]
        to_next = into[nxt] if nxt >= 0 else [0.0] * k
        for c in alive:
            a = add_w[c]
            if a == INF:
                continue
            if before_w[c] == prev and after_w[c] == nxt:
                if nxt < 0 and prev < 0:
                    # x is the route's only task: its two edges are all there is (what
                    # best_insertion finds, the earlier on ties); most recomputations are these.
                    via_before = from_prev[c] + to_x[c] - into_x
                    via_after = from_x[c]
                    if via_after < via_before:
                        a, before_w[c], after_w[c] = via_after, x, -1
                    else:
                        a, before_w[c], after_w[c] = via_before, -1, x
                    add_w[c] = a
                else:
                    a, before_w[c], after_w[c] = _best_edge(problem, w, route, c)
                    add_w[c] = a
            else:
                via_before = from_prev[c] + to_x[c] - into_x
                via_after = from_x[c] + (to_next[c] - x_next)
                if via_before < a:
                    a = add_w[c] = via_before
                    before_w[c], after_w[c] = prev, x
                if via_after < a:
                    a = add_w[c] = via_after
                    before_w[c], after_w[c] = x, nxt
            if best_slot[c] == sw or second_slot[c] == sw:
                rerank(c)
            else:
                bid = t_w + a
                b1 = best_bid[c]
                if bid < b1 or (bid == b1 and a < best_added[c]):
                    second_slot[c], second_bid[c] = best_slot[c], b1
                    best_slot[c], best_bid[c], best_added[c] = sw, bid, a
                elif bid < second_bid[c]:
                    second_slot[c], second_bid[c] = sw, bid
                else:
                    continue
            rescore(c)


def auction_plan(problem, order='regret'):
    """Make a fresh plan: ``(routes, times)`` by :func:`regret_insert` from empty routes."""
    routes = [[] for _ in range(problem.n_agents)]
    times = [0.0] * problem.n_agents
    regret_insert(problem, routes, times, range(problem.n_tasks), order)
    return routes, times


def to_local(problem, global_routes):
    """Keep a remembered plan (global task indices) where it still holds, in local indices.

    Done tasks, tasks an agent may no longer do and the routes of agents that left are dropped;
    the tasks so freed (and new ones) are returned as unassigned: ``(routes, unassigned)``, or
    None when the plan is for another fleet size.
    """
    if global_routes is None or len(global_routes) != problem.n_agents:
        return None
    local = {g: j for j, g in enumerate(problem.tasks)}
    routes = [[] for _ in range(problem.n_agents)]
    for i, route in enumerate(global_routes):
        if not problem.planning[i]:
            continue
        start = problem.start[i]
        for g in route:
            j = local.get(g)
            if j is not None and start[j] != INF:
                routes[i].append(j)
    taken = {j for r in routes for j in r}
    return routes, [j for j in range(problem.n_tasks) if j not in taken]


def to_global(problem, routes):
    tasks = problem.tasks
    return tuple(tuple(tasks[j] for j in r) for r in routes)


def first_tasks(problem, routes) -> np.ndarray:
    """Return the allocation: every agent heads for the first task of its route (-1 for none)."""
    tasks = problem.tasks
    return np.array([tasks[r[0]] if r else -1 for r in routes], dtype=np.int64)
