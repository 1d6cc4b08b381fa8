# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Local search on a plan: relocate and swap tasks between routes, 2-opt within a route.

A move is taken only when the plan's key (:func:`~.routes.plan_key`: makespan, routes at
the makespan, total) strictly drops, so the search ends. The moves that can lower the makespan
or the number of routes at it start from a route at the makespan (a critical route): every
round tries moving each of its tasks to the cheapest place of another route (relocate) and
exchanging it with each task of another route (swap), and takes the best. A 2-opt move (a
segment of one route reversed) changes one route only, so it helps exactly when it shortens
that route: every route is 2-opted to a local optimum at the start and whenever it changed.
"""

from mission_planner.peers.routes import best_insertion, INF, route_time


def two_opt(problem, i, route, steps) -> float:
    """Reverse segments of agent ``i``'s route while that shortens it (in place); new time.

    Legs are whole steps, so the sums below are exact in any order: the change of reversing
    ``route[p..q]`` is split into a part of ``p`` and one of ``q`` computed once per route.
    """
    start, between = problem.start[i], problem.between[i]
    while len(route) >= 2:
        size = len(route)
        # out_leg[q]: route[q] -> route[q + 1]; back_leg[q]: the reverse.
        out_leg = [between[route[q]][route[q + 1]] for q in range(size - 1)]
        back_leg = [between[route[q + 1]][route[q]] for q in range(size - 1)]
        # spread[q]: the segment to q reversed minus forward (a prefix sum of the differences).
        spread, total = [0.0], 0.0
        for f, b in zip(out_leg, back_leg):
            total += b - f
            spread.append(total)
        # q before the end: spread[q] minus the leg out of q (the leg into q + 1 changes).
        inner = [s - f for s, f in zip(spread, out_leg)]
        best, move = 0.0, None
        for p in range(size - 1):
            head = start if p == 0 else between[route[p - 1]]
            first = route[p]
            # change(p, q) = head[route[q]] + inner[q] + from_first[route[q + 1]] - offset.
            offset = head[first] + spread[p]
            bar = best + offset
            from_first = between[first]
            for q in range(p + 1, size - 1):
                change = head[route[q]] + inner[q] + from_first[route[q + 1]]
                if change < bar:
                    best, move = change - offset, (p, q)
                    bar = change
            change = head[route[size - 1]] + spread[size - 1]
            if change < bar:
                best, move = change - offset, (p, size - 1)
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
    """For each agent ``b``: ``(max, count at max)`` of the routes other than ``a`` and ``b``.

    ``b == a``: of the routes other than ``a`` alone; no route left: ``(0.0, 0)``.
    """
    # The top two values of the routes other than a, with their counts: b drops at most one.
    top = second = 0.0
    count = count_second = 0
    for i in agents:
        if i == a:
            continue
        t = times[i]
        if t > top:
            second, count_second, top, count = top, count, t, 1
        elif t == top:
            count += 1
        elif t > second:
            second, count_second = t, 1
        elif t == second:
            count_second += 1
    out = {}
    alone = (top, count)
    for b in agents:
        if b == a or times[b] != top:
            out[b] = alone
        elif count > 1:
            out[b] = (top, count - 1)
        else:
            out[b] = (second, count_second)
    return out


def improve(problem, routes, times, max_rounds=None, use_two_opt=True, in_time=None) -> int:
    """Improve the plan ``(routes, times)`` in place; return the number of moves made.

    :param in_time: ``() -> bool``, asked before every round and after each task of a round:
        False ends the search (a time budget) once the best move found so far is made; every
        move taken is kept, so the plan is only ever better.
    """
    agents = [i for i, ok in enumerate(problem.planning) if ok]
    if not agents:
        return 0
    if use_two_opt:
        for i in agents:
            if in_time is not None and not in_time():
                return 0
            times[i] = two_opt(problem, i, routes[i], times[i])
    start, between, into = problem.start, problem.between, problem.into
    max_rounds = 2 * problem.n_tasks + 8 if max_rounds is None else max_rounds
    moves = 0
    # Cheapest insertions into each route, kept until that route changes.
    inserts = {i: {} for i in agents}
    late = False
    for _ in range(max_rounds):
        if late or in_time is not None and not in_time():
            break
        span = max(times)
        if span <= 0:
            break
        total = sum(times)
        critical = [i for i in agents if times[i] == span]
        best, move = (span, len(critical), total), None
        # A move wins only with a key below ``best``: no route of it may take longer than
        # ``best[0]`` (the cheap test that skips most swaps before their key is made).
        for a in critical:
            if late:
                break
            others = _others(times, agents, a)
            route_a = routes[a]
            start_a = start[a]
            for p, t in enumerate(route_a):
                # A round is long next to a decision's bar: out of time, the search ends
                # with the best move found so far.
                if in_time is not None and p and not in_time():
                    late = True
                    break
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
                # u in t's place: a's route takes kept + head[u] + into_next[u] steps.
                into_next = into[a][nxt] if nxt >= 0 else None
                for b in agents:
                    if b == a:
                        continue
                    t_b = times[b]
                    # Relocate t to b (a leg takes a step at least: b must be below the span).
                    if start[b][t] != INF and t_b < span:
                        top, count = others[b]
                        known = inserts[b].get(t)
                        if known is None:
                            known = inserts[b][t] = best_insertion(problem, b, routes[b], t)
                        added, where = known
                        key = _key(top, count, shorter, t_b + added, total - span - t_b)
                        if key < best:
                            best, move = key, ('relocate', a, p, b, where)
                    elif start[b][t] == INF:
                        continue
                    # Swap t with each task u of b.
                    route_b = routes[b]
                    between_b = between[b]
                    start_b = start[b]
                    last_q = len(route_b) - 1
                    limit = best[0] - kept
                    for q, u in enumerate(route_b):
                        swap_in = head[u] if into_next is None else head[u] + into_next[u]
                        if swap_in > limit or start_a[u] == INF:
                            continue
                        head_b = start_b if q == 0 else between_b[route_b[q - 1]]
                        new_b = t_b - head_b[u] + head_b[t]
                        if q < last_q:
                            after = route_b[q + 1]
                            new_b += between_b[t][after] - between_b[u][after]
                        if new_b > best[0]:
                            continue
                        top, count = others[b]
                        key = _key(top, count, kept + swap_in, new_b, total - span - t_b)
                        if key < best:
                            best, move = key, ('swap', a, p, b, q)
                            limit = best[0] - kept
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
