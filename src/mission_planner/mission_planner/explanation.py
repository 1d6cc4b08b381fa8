# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Why each agent has its task: the body of ``mission/explanation`` (schema in docs/design.md).

:func:`explain` turns one decision (the live inputs, the allocation, the operator's pins, who
decided) into a JSON-able dict: per agent the chosen task and its cost, the runner-up task and
its cost, and why (``pinned``, ``unavailable``, or who decided: ``learned``,
``greedy:unvisited``, ``greedy:watchdog``, ``auction_ls:no_policy``, a peer's name, ...); for a
policy with a Q table V(s) and the Q-values of the best allowed joint actions; for a route
planner its plan (a route per agent). Costs are the policy's: live, in unit-square units
(world metres / ``world_size``); ``null`` stands for none or ``inf``. Pure: numpy only.
"""

import json
import math

import numpy as np

from mission_planner.allocation import pinned_view

#: How many joint actions the explanation lists with their Q-values.
TOP_ACTIONS = 3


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
    trace = decision.trace
    body = {
        'time': _number(decision.time), 'trigger': decision.trigger,
        'decided_by': str(decision.decided_by),
        'policy': getattr(policy, 'name', None),
        'state_index': decision.state_index, 'value': _number(decision.value),
        'agents': [], 'top_actions': [], 'plan': None,
    }
    inputs = decision.inputs
    if inputs is None:
        return body
    body['agents'] = agent_lines(names, decision.alloc, inputs, decision.pinned,
                                 str(decision.decided_by))
    if trace is not None and trace.top_actions:
        body['top_actions'] = [{'alloc': list(a), 'q': _number(v)} for a, v in trace.top_actions]
    elif trace is not None and not trace.fallback and decision.decided_by == 'learned':
        view, _ = pinned_view(inputs, decision.pinned)
        body['top_actions'] = q_top_actions(policy, view)
    if getattr(policy, 'uses_scene', False):
        body['plan'] = route_plan(policy, names)
    return body


def explanation_json(names, decision, policy=None) -> str:
    """Return :func:`explain` as compact JSON (the ``mission/explanation`` message)."""
    return json.dumps(explain(names, decision, policy), separators=(',', ':'))
