# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Why each agent has its task: the body of ``mission/explanation`` (schema in docs/design.md).

:func:`explain` turns one decision (the live inputs, the allocation, the operator's pins, who
decided) into a JSON-able dict: per agent the chosen task and its cost, the runner-up task and
its cost, and why (``pinned``, ``unavailable``, or who decided: ``learned``,
``greedy:unvisited``, ``greedy:watchdog``, ``fleet:no_policy``, a peer's name, ...); for a
policy with a Q table V(s) and the Q-values of the best allowed joint actions; for a peer its
scores of the alternatives it weighed (:data:`SCORE_KINDS`); for a route planner its plan (a
route per agent). Costs are the policy's: live, in unit-square units (world metres /
``world_size``); ``null`` stands for none or ``inf``. Pure: numpy (and scipy, through the
matching peer).
"""

import json
import math

import numpy as np
from scipy.optimize import linear_sum_assignment

from mission_common.operator_state import pin_allocation
from mission_planner.core.allocation import pinned_view
from mission_planner.peers.matching import HungarianPolicy
from mission_planner.peers.routes import (
    best_insertion,
    INF,
    route_time,
    route_times,
    to_local,
)
from mission_planner.policy.protocol import DecidedBy

#: How many joint actions the explanation lists with their scores.
TOP_ACTIONS = 3
#: What ``score`` of a top action means, by ``score_kind``.
SCORE_KINDS = {
    'q': 'Q(s, a) of the learned policy (higher is better)',
    'makespan': "the route plan's makespan in decision steps (lower is better)",
    'total_cost': "the assignment's total cost, unit-square units (lower is better)",
}


def _number(x):
    x = float(x)
    return round(x, 6) if math.isfinite(x) else None


def _runner_up(row, done, chosen: int):
    """Return ``(task, cost)`` of the cheapest allowed open task other than ``chosen``."""
    best, best_cost = -1, math.inf
    for j, c in enumerate(row):
        if j != chosen and not done[j] and c < best_cost:
            best, best_cost = j, c
    return (best, best_cost) if best >= 0 else (None, math.inf)


def agent_lines(names, alloc, inputs, pinned, decided_by: str) -> list:
    """Return the per-agent part of the explanation (see the module docstring)."""
    costs, done, ok = inputs.costs.tolist(), inputs.done.tolist(), inputs.available.tolist()
    pins = [-1] * len(names) if pinned is None else np.asarray(pinned).tolist()
    lines = []
    for i, (name, j) in enumerate(zip(names, np.asarray(alloc).tolist())):
        row = costs[i]
        runner, runner_cost = _runner_up(row, done, j)
        why = 'pinned' if pins[i] >= 0 else decided_by if ok[i] else 'unavailable'
        lines.append({
            'agent': name, 'task': None if j < 0 else j,
            'cost': None if j < 0 else _number(row[j]),
            'runner_up': runner, 'runner_up_cost': _number(runner_cost), 'why': why,
            'forbidden': [k for k, c in enumerate(row) if not done[k] and math.isinf(c)],
        })
    return lines


def q_top_actions(policy, inputs, k: int = TOP_ACTIONS) -> list:
    """Return the ``k`` best allowed joint actions of ``policy``'s Q table in ``inputs``.

    ``[{'alloc': [task per agent], 'q': Q}, ...]``, best first; empty for a policy without a
    Q table or a state it never visited. ``inputs`` are those the policy decided from.
    """
    table = getattr(policy, 'q', None)
    enc = getattr(policy, 'enc', None)
    if table is None or enc is None or not hasattr(policy, 'space'):
        return []
    costs, done = inputs.costs.tolist(), inputs.done.tolist()
    alloc = inputs.alloc.tolist() if getattr(policy, 'encoding', '') == 'paper' else None
    code, perm = enc.encode(alloc, costs, done)
    rows = getattr(policy, '_row', None)
    row = rows.get(code) if rows is not None else next(
        iter(np.flatnonzero(np.asarray(policy.keys) == code).tolist()), None)
    if row is None:
        return []
    ok = inputs.available.tolist()
    avail_bits = sum(1 << i for i, a in enumerate(ok) if a)
    allowed = np.isfinite(np.asarray(inputs.costs)[:, list(perm)])
    valid = policy.space.mask_one(int(policy.open_bits[row]), avail_bits, allowed,
                                  **policy.rules)
    q = np.where(valid, np.asarray(table[row], dtype=float), -np.inf)
    order = np.argsort(-q, kind='stable')[:k]
    return [{'alloc': [perm[j] if j >= 0 else -1 for j in policy.space.allocs[a]],
             'q': _number(q[a])} for a in order.tolist() if q[a] > -np.inf]


def _total(costs, alloc) -> float:
    return float(sum(costs[i][j] for i, j in enumerate(alloc) if j >= 0))


def matching_top_actions(inputs, alloc, k: int = TOP_ACTIONS) -> list:
    """Return the matching peer's best assignment and the runners-up, with total costs.

    ``[(alloc tuple, total cost), ...]``: ``alloc`` (the peer's own, on ``inputs``) first, then
    the best assignments without one of its pairs each (the second best is among them), those
    that idle fewer agents first, then by total: one small matching per allocated agent, on the
    peer's own terms (:func:`~.matching.hungarian_allocation`: forbidden pairs last).
    """
    rows = inputs.costs.tolist()
    best = tuple(np.asarray(alloc).tolist())
    agents = np.flatnonzero(inputs.available)
    tasks = np.flatnonzero(~inputs.done)
    sub = inputs.costs[np.ix_(agents, tasks)]
    finite = np.isfinite(sub)
    if not finite.any():
        return [(best, 0.0)]
    big = (float(sub[finite].max()) + 1.0) * (min(sub.shape) + 1)
    matrix = np.where(finite, sub, big)
    ok, agent_list, task_list = finite.tolist(), agents.tolist(), tasks.tolist()
    where_agent = {a: r for r, a in enumerate(agent_list)}
    where_task = {t: c for c, t in enumerate(task_list)}
    others = {}
    for i, j in enumerate(best):
        if j < 0 or i not in where_agent or j not in where_task:
            continue
        r, c = where_agent[i], where_task[j]
        matrix[r, c] = big  # the pair excluded for this one, then restored
        picked_rows, picked_cols = linear_sum_assignment(matrix)
        matrix[r, c] = sub[r, c]
        other = [-1] * len(best)
        for pr, pc in zip(picked_rows.tolist(), picked_cols.tolist()):
            if ok[pr][pc] and (pr, pc) != (r, c):
                other[agent_list[pr]] = task_list[pc]
        other = tuple(other)
        others.setdefault(other, (-sum(t >= 0 for t in other), _total(rows, other)))
    ranked = sorted(others, key=others.get)[:max(k - 1, 0)]
    return [(best, _total(rows, best))] + [(a, others[a][1]) for a in ranked]


def relocations(problem, routes) -> list:
    """Return the plans one move away: each route's first task relocated, with makespans.

    For every agent with a route, its first task goes to the cheapest place of the route of
    the agent that keeps the makespan lowest (then the total): ``[(first task per agent,
    makespan), ...]`` (local ``routes`` of ``problem``).
    """
    times = route_times(problem, routes)
    tasks = problem.tasks
    heads = [tasks[r[0]] if r else -1 for r in routes]
    # The three longest routes: the longest other than a and b is among them.
    longest = sorted(range(len(times)), key=times.__getitem__, reverse=True)[:3]
    out = []
    for a, route in enumerate(routes):
        if not route:
            continue
        task, kept = route[0], route_time(problem, a, route[1:])
        best = None
        for b, planning in enumerate(problem.planning):
            if b == a or not planning:
                continue
            added, where = best_insertion(problem, b, routes[b], task)
            if added == INF:
                continue
            rest = next((times[i] for i in longest if i != a and i != b), 0.0)
            key = (max(rest, kept, times[b] + added), kept + added)
            if best is None or key < best[0]:
                best = (key, b, where)
        if best is not None:
            key, b, where = best
            alloc = list(heads)
            alloc[a] = tasks[route[1]] if len(route) > 1 else -1
            if where == 0:
                alloc[b] = tasks[task]
            out.append((tuple(alloc), key[0]))
    return out


def route_top_actions(policy, compared) -> list:
    """Return a route peer's plans: those it compared, then the one-move runners-up.

    ``compared`` is the policy's trace of this decision (the followed plan first), the
    runners-up are :func:`relocations` of its plan on its :attr:`problem`. The followed plan
    stays first, the others by makespan; one entry per joint action.
    """
    plan, problem = getattr(policy, 'plan', None), getattr(policy, 'problem', None)
    extra = []
    if plan is not None and problem is not None:
        local = to_local(problem, plan)
        if local is not None:
            extra = relocations(problem, local[0])
    first, listed = compared[0], {tuple(compared[0][0])}
    rest = []
    for alloc, score in sorted(compared[1:] + extra, key=lambda a: a[1]):
        if tuple(alloc) not in listed:
            listed.add(tuple(alloc))
            rest.append((alloc, score))
    return [first] + rest[:TOP_ACTIONS - 1]


def _scored(policy, decision, trace):
    """Return ``(score kind, [(alloc, score), ...])`` of a peer's decision (or ``(None, [])``)."""
    if str(decision.decided_by) == DecidedBy.GREEDY_INVALID:
        return None, []  # greedy replaced what the policy scored
    source = policy
    if getattr(policy, 'exact', True) is False and hasattr(policy, 'beyond'):
        source = policy.beyond  # the exact optimum did not fit: auction_ls decided
        trace = source.last
    if trace is not None and trace.top_actions:
        kind = getattr(source, 'score_kind', 'q')
        if kind != 'makespan':
            return kind, list(trace.top_actions)
        return kind, route_top_actions(source, list(trace.top_actions))
    if isinstance(policy, HungarianPolicy) and str(decision.decided_by) == policy.name:
        view, active = pinned_view(decision.inputs, decision.pinned)
        own = decision.alloc if active is None else np.where(active >= 0, -1, decision.alloc)
        return 'total_cost', matching_top_actions(view, own)
    return None, []


def top_actions(policy, decision) -> tuple:
    """Return ``(score kind, top actions)`` of ``decision``: see :data:`SCORE_KINDS`.

    Each action is ``{'alloc': [task per agent], 'score': s}`` (Q-values also as ``q``), best
    first, with the operator's pins in force filled in.
    """
    trace, inputs = decision.trace, decision.inputs
    kind, scored = _scored(policy, decision, trace)
    if not scored and trace is not None and not trace.fallback \
            and decision.decided_by == DecidedBy.LEARNED:
        view, _ = pinned_view(inputs, decision.pinned)
        kind, scored = 'q', [(a['alloc'], a['q']) for a in q_top_actions(policy, view)]
    if not scored:
        return None, []
    _, active = pinned_view(inputs, decision.pinned)
    out = []
    for alloc, score in scored:
        alloc = list(alloc) if active is None else pin_allocation(alloc, active).tolist()
        entry = {'alloc': alloc, 'score': _number(score)}
        if kind == 'q':
            entry['q'] = entry['score']
        out.append(entry)
    return kind, out


def route_plan(policy, names) -> dict | None:
    """Return a route planner's current plan, ``{agent: [task, ...]}``, or None."""
    plan = getattr(policy, 'plan', None)
    if plan is None:
        return None
    return {name: [int(j) for j in route] for name, route in zip(names, plan)}


def explain(names, decision, policy=None) -> dict:
    """Return the explanation of ``decision`` (a :class:`~.planner_core.Decision`).

    :param policy: who was asked (default ``decision.policy``), for its Q table or plan.
    """
    policy = decision.policy if policy is None else policy
    body = {
        'time': _number(decision.time), 'trigger': decision.trigger,
        'decided_by': str(decision.decided_by),
        'policy': getattr(policy, 'name', None),
        'state_index': decision.state_index, 'value': _number(decision.value),
        'agents': [], 'score_kind': None, 'top_actions': [], 'plan': None,
    }
    inputs = decision.inputs
    if inputs is None:
        return body
    body['agents'] = agent_lines(names, decision.alloc, inputs, decision.pinned,
                                 str(decision.decided_by))
    body['score_kind'], body['top_actions'] = top_actions(policy, decision)
    if getattr(policy, 'uses_scene', False):
        body['plan'] = route_plan(policy, names)
    return body


def explanation_json(names, decision, policy=None) -> str:
    """Return :func:`explain` as compact JSON (the ``mission/explanation`` message)."""
    return json.dumps(explain(names, decision, policy), separators=(',', ':'))


def with_field(explanation: str, key: str, value) -> str:
    """Return the JSON object text ``explanation`` with ``key: value`` appended (no re-parse)."""
    body = explanation.rstrip()
    if not body.endswith('}'):
        raise ValueError('an explanation is a JSON object')
    field = json.dumps(value, separators=(',', ':'))
    return f'{body[:-1]}{"," if body != "{}" else ""}{json.dumps(key)}:{field}}}'
