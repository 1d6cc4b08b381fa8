# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Local search on a plan: relocate and swap tasks between routes, 2-opt within a route.

A move is taken only when the plan's key (:func:`~.peers_routes.plan_key`: makespan, routes at
the makespan, total) strictly drops, so the search ends. The moves that can lower the makespan
or the number of routes at it start from a route at the makespan (a critical route): every
round tries moving each of its tasks to the cheapest place of another route (relocate) and
exchanging it with each task of another route (swap), and takes the best. A 2-opt move (a
segment of one route reversed) changes one route only, so it helps exactly when it shortens
that route: every route is 2-opted to a local optimum at the start and whenever it changed.
"""

from mission_planner.peers_routes import best_insertion, INF, route_time


def two_opt(problem, i, route, steps) -> float:
    """Reverse segments of agent ``i``'s route while that shortens it (in place); new time."""
    start, between = problem.start[i], problem.between[i]
    while len(route) >= 2:
        size = len(route)
        fwd, bwd = [0.0], [0.0]
        for p in range(size - 1):
            fwd.append(fwd[-1] + between[route[p]][route[p + 1]])
            bwd.append(bwd[-1] + between[route[p + 1]][route[p]])
        best, move = 0.0, None
        for p in range(size - 1):
            head = start if p == 0 else between[route[p - 1]]
            first = route[p]
            cut = head[first]
            from_first = between[first]
            for q in range(p + 1, size):
                last = route[q]
                change = head[last] - cut + (bwd[q] - bwd[p]) - (fwd[q] - fwd[p])
                if q < size - 1:
                    after = route[q + 1]
                    change += from_first[after] - between[last][after]
                if change < best:
                    best, move = change, (p, q)
        if move is None:
            break
        p, q = move
        route[p:q + 1] = route[p:q + 1][::-1]
        steps += best
    return steps


def _context(problem, i, route, p):
    """``(leg into position p, leg out of it, leg bridging it)`` of agent ``i``'s route."""
    start, between = problem.start[i], problem.between[i]
    t = route[p]
    head = start if p == 0 else between[route[p - 1]]
    if p + 1 < len(route):
        nxt = route[p + 1]
        return head, head[t], between[t][nxt], head[nxt], nxt
    return head, head[t], 0.0, 0.0, -1


def _others(times, agents, a):
    """For each agent ``b``: ``(max, count at max)`` of the routes other than ``a`` and ``b``."""
    out = {}
    for b in agents:
        # b == a: the routes other than a alone.
        top, count = 0.0, 0
        for i in agents:
            if i == a or i == b:
                continue
            t = times[i]
            if t > top:
                top, count = t, 1
            elif t == top:
                count += 1
        out[b] = (top, count)
    return out


def improve(problem, routes, times, max_rounds=None, use_two_opt=True, in_time=None) -> int:
    """Improve the plan ``(routes, times)`` in place; return the number of moves made.

    :param in_time: ``() -> bool``, asked before every round: False ends the search (a time
        budget; every move taken so far is kept, so the plan is only ever better).
    """
    agents = [i for i, ok in enumerate(problem.planning) if ok]
    if not agents:
        return 0
    if use_two_opt:
        for i in agents:
            if in_time is not None and not in_time():
                return 0
            times[i] = two_opt(problem, i, routes[i], times[i])
    start, between = problem.start, problem.between
    max_rounds = 2 * problem.n_tasks + 8 if max_rounds is None else max_rounds
    moves = 0
    # Cheapest insertions into each route, kept until that route changes.
    inserts = {i: {} for i in agents}
    for _ in range(max_rounds):
        if in_time is not None and not in_time():
            break
        span = max(times)
        if span <= 0:
            break
        total = sum(times)
        critical = [i for i in agents if times[i] == span]
        best, move = (span, len(critical), total), None
        for a in critical:
            others = _others(times, agents, a)
            route_a = routes[a]
            for p, t in enumerate(route_a):
                head, into_t, out_t, bridge, nxt = _context(problem, a, route_a, p)
                kept = span - into_t - out_t
                shorter = kept + bridge
                if len(route_a) > 2:
                    # Or-opt: t to the cheapest other place of its own route.
                    without = route_a[:p] + route_a[p + 1:]
                    added, where = best_insertion(problem, a, without, t)
                    top, count = others[a]
                    key = _key(top, count, shorter + added, 0.0, total - span)
                    if key < best:
                        best, move = key, ('move', a, p, a, where)
                for b in agents:
                    if b == a:
                        continue
                    top, count = others[b]
                    t_b = times[b]
                    rest = total - span - t_b
                    # Relocate t to b (a leg takes a step at least: b must be below the span).
                    if start[b][t] != INF and t_b < span:
                        known = inserts[b].get(t)
                        if known is None:
                            known = inserts[b][t] = best_insertion(problem, b, routes[b], t)
                        added, where = known
                        new_b = t_b + added
                        key = _key(top, count, shorter, new_b, rest)
                        if key < best:
                            best, move = key, ('relocate', a, p, b, where)
                    elif start[b][t] == INF:
                        continue
                    # Swap t with each task u of b.
                    route_b = routes[b]
                    between_b = between[b]
                    for q, u in enumerate(route_b):
                        if start[a][u] == INF:
                            continue
                        new_a = kept + head[u] + (between[a][u][nxt] if nxt >= 0 else 0.0)
                        if new_a > span:
                            continue
                        head_b = start[b] if q == 0 else between_b[route_b[q - 1]]
                        new_b = t_b - head_b[u] + head_b[t]
                        if q + 1 < len(route_b):
                            after = route_b[q + 1]
                            new_b += between_b[t][after] - between_b[u][after]
                        key = _key(top, count, new_a, new_b, rest)
                        if key < best:
                            best, move = key, ('swap', a, p, b, q)
        if move is None:
            break
        moves += 1
        kind, a, p, b, q = move
        if kind in ('relocate', 'move'):
            t = routes[a].pop(p)
            routes[b].insert(q, t)
        else:
            routes[a][p], routes[b][q] = routes[b][q], routes[a][p]
        for i in (a, b):
            inserts[i] = {}
            times[i] = route_time(problem, i, routes[i])
            if use_two_opt:
                times[i] = two_opt(problem, i, routes[i], times[i])
    return moves


def _key(top, count, new_a, new_b, rest):
    """Return the plan key when two routes take ``new_a`` and ``new_b`` steps.

    The other routes peak at ``top`` (``count`` of them) and sum to ``rest``.
    """
    span = max(top, new_a, new_b)
    n_at = (count if top == span else 0) + (new_a == span) + (new_b == span)
    return span, n_at, rest + new_a + new_b
