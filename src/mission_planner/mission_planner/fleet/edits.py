# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Plan edits for the learned fleet layer: ruin-and-recreate, cross-exchange, segment moves.

Each edit takes a plan ``(routes, times)`` of a :class:`~.routes.RouteProblem` (local
task indices) and a :class:`numpy.random.Generator`, and returns a **new** plan ``(routes,
times)`` (the input is never changed), or None when it has nothing to propose. The routes an
edit changed are 2-opted (:func:`~.local_search.two_opt`) before they are returned;
whether the proposal is taken is the caller's business (:mod:`~.fleet.policy`: only if its
:func:`~mission_planner.peers.routes.plan_key` is strictly smaller).

The edits start from a route at the makespan (a critical route), because only a change there
can lower the makespan: the ruins remove its tail, a neighbourhood of one of its tasks, or it and
its nearest route, and recreate by the regret auction
(:func:`~.routes.regret_insert`) or the cheapest-first one; the cross-exchange swaps the
tails of the critical route and a near route at the best pair of cut points; the widest ruin
empties the critical route and its two nearest routes. These are moves the relocate / swap
local search of ``auction_ls`` cannot make in one step.
"""

from mission_planner.peers.local_search import two_opt
from mission_planner.peers.routes import INF, plan_key, regret_insert, route_time


def critical_routes(times, agents):
    span = max(times[i] for i in agents)
    return [i for i in agents if times[i] == span and span > 0]


def _copy(routes, times):
    return [list(r) for r in routes], list(times)


def _agents(problem):
    return [i for i, ok in enumerate(problem.planning) if ok]


def pick(rng, options):
    """Return one of the sequence ``options``, uniformly (``rng``: a numpy Generator)."""
    return options[int(rng.integers(len(options)))]


def _pick_critical(problem, routes, times, rng):
    agents = _agents(problem)
    if len(agents) < 2:
        return agents, None
    critical = [i for i in critical_routes(times, agents) if routes[i]]
    return agents, (pick(rng, critical) if critical else None)


def _near_routes(problem, routes, a, agents):
    """List the other planning agents, nearest first (shortest leg from a's tasks)."""
    between = problem.between[a]
    scores = []
    for b in agents:
        if b == a:
            continue
        if not routes[b]:
            near = min(problem.start[b][t] for t in routes[a])
        else:
            near = min(between[t][u] for t in routes[a] for u in routes[b])
        scores.append((near, b))
    scores.sort()
    return [b for _, b in scores]


def _recreate(problem, routes, times, removed, order, changed):
    """Re-insert ``removed`` by the auction; 2-opt what changed; None if a task is left out."""
    before = [list(r) for r in routes]
    regret_insert(problem, routes, times, removed, order)
    if sum(len(r) for r in routes) != sum(len(r) for r in before) + len(removed):
        return None
    for i, (old, new) in enumerate(zip(before, routes)):
        if old != new or i in changed:
            times[i] = two_opt(problem, i, routes[i], route_time(problem, i, routes[i]))
    return routes, times


def _ruin(problem, routes, times, victims, order):
    routes, times = _copy(routes, times)
    changed = set()
    gone = set(victims)
    for i, r in enumerate(routes):
        kept = [t for t in r if t not in gone]
        if len(kept) != len(r):
            routes[i] = kept
            times[i] = route_time(problem, i, kept)
            changed.add(i)
    return _recreate(problem, routes, times, sorted(gone), order, changed)


def ruin_tail(problem, routes, times, rng, order='regret'):
    """Remove the last 1-3 tasks of a critical route (and the task nearest each); recreate."""
    agents, a = _pick_critical(problem, routes, times, rng)
    if a is None:
        return None
    route = routes[a]
    size = min(len(route), int(rng.integers(1, 4)))
    victims = set(route[-size:])
    between = problem.between[a]
    owner = {t: i for i in agents for t in routes[i]}
    for t in list(victims):
        others = [u for u in owner if owner[u] != a and u not in victims]
        if others:
            victims.add(min(others, key=lambda u: between[t][u]))
    return _ruin(problem, routes, times, victims, order)


def ruin_near(problem, routes, times, rng, order='regret'):
    """Remove a task of a critical route and its 2-5 nearest tasks (any route); recreate."""
    agents, a = _pick_critical(problem, routes, times, rng)
    if a is None:
        return None
    seed = pick(rng, routes[a])
    row = problem.between[a][seed]
    pool = [t for i in agents for t in routes[i] if t != seed]
    pool.sort(key=lambda u: row[u])
    victims = [seed] + pool[:int(rng.integers(2, 6))]
    return _ruin(problem, routes, times, victims, order)


def ruin_near_cheapest(problem, routes, times, rng):
    """:func:`ruin_near`, recreated by the cheapest-first auction."""
    return ruin_near(problem, routes, times, rng, order='cheapest')


def ruin_pair(problem, routes, times, rng):
    """Empty a critical route and one of its two nearest routes; recreate both by regret."""
    agents, a = _pick_critical(problem, routes, times, rng)
    if a is None:
        return None
    near = _near_routes(problem, routes, a, agents)[:2]
    b = pick(rng, near)
    return _ruin(problem, routes, times, routes[a] + routes[b], 'regret')


def _prefix_times(problem, i, route) -> list:
    """``out[p]``: steps for agent ``i`` to do ``route[:p]`` (``p`` in ``0..len(route)``)."""
    out, total, start, between = [0.0], 0.0, problem.start[i], problem.between[i]
    for p, t in enumerate(route):
        total += start[t] if p == 0 else between[route[p - 1]][t]
        out.append(total)
    return out


def _suffix_legs(problem, i, route) -> list:
    """``out[q]``: steps for agent ``i`` along ``route[q:]`` from its first task (no approach)."""
    out, between = [0.0] * (len(route) + 1), problem.between[i]
    for q in range(len(route) - 2, -1, -1):
        out[q] = out[q + 1] + between[route[q]][route[q + 1]]
    return out


def _allowed_suffix(start, route) -> list:
    """``out[q]``: whether the agent of ``start`` may do every task of ``route[q:]``."""
    out = [True] * (len(route) + 1)
    for q in range(len(route) - 1, -1, -1):
        out[q] = out[q + 1] and start[route[q]] != INF
    return out


def _joined(start, between, last, prefix, tail, q, suffix):
    """Return the steps of a head taking ``prefix`` steps, ending at ``last``, + ``tail[q:]``.

    ``last`` -1: the head is empty (the tail starts from the agent); ``suffix``: the tail's legs.
    """
    if q == len(tail):
        return prefix
    link = start[tail[q]] if last < 0 else between[last][tail[q]]
    return prefix + link + suffix[q]


def cross_exchange(problem, routes, times, rng):
    """Swap the tails of a critical route and a near route at the best pair of cut points.

    Every pair of cuts is judged from prefix times and suffix legs of both routes for both
    agents (legs are whole steps: the sums are exact), so the search is quadratic in the
    route length.
    """
    agents, a = _pick_critical(problem, routes, times, rng)
    if a is None:
        return None
    b = pick(rng, _near_routes(problem, routes, a, agents)[:2])
    ra, rb = routes[a], routes[b]
    start_a, start_b = problem.start[a], problem.start[b]
    between_a, between_b = problem.between[a], problem.between[b]
    pre_a, pre_b = _prefix_times(problem, a, ra), _prefix_times(problem, b, rb)
    tail_a, tail_b = _suffix_legs(problem, a, rb), _suffix_legs(problem, b, ra)
    b_may, a_may = _allowed_suffix(start_b, ra), _allowed_suffix(start_a, rb)
    best_key, best = None, None
    others = [times[i] for i in agents if i not in (a, b)]
    for p in range(len(ra)):
        if not b_may[p]:
            continue
        last_a = ra[p - 1] if p else -1
        for q in range(len(rb) + 1):
            if p == 0 and q == 0 or not a_may[q]:
                continue
            time_a = _joined(start_a, between_a, last_a, pre_a[p], rb, q, tail_a)
            time_b = _joined(start_b, between_b, rb[q - 1] if q else -1, pre_b[q], ra, p,
                             tail_b)
            key = plan_key(others + [time_a, time_b])
            if best_key is None or key < best_key:
                best_key, best = key, (ra[:p] + rb[q:], rb[:q] + ra[p:])
    if best is None:
        return None
    routes, times = _copy(routes, times)
    for i, r in zip((a, b), best):
        routes[i] = r
        times[i] = two_opt(problem, i, r, route_time(problem, i, r))
    return routes, times


def ruin_three(problem, routes, times, rng):
    """Empty a critical route and its two nearest routes; recreate the three by regret."""
    agents, a = _pick_critical(problem, routes, times, rng)
    if a is None:
        return None
    victims = list(routes[a])
    for b in _near_routes(problem, routes, a, agents)[:2]:
        victims += routes[b]
    return _ruin(problem, routes, times, victims, pick(rng, ('regret', 'cheapest')))


#: The edits, in the order of the guidance table's actions.
EDITS = (ruin_tail, ruin_near, ruin_near_cheapest, ruin_pair, cross_exchange, ruin_three)
EDIT_NAMES = tuple(op.__name__ for op in EDITS)
