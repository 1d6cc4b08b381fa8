# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Why each agent has its task: the body of ``mission/explanation`` (schema in docs/design.md).

:func:`explain` turns one decision (the live inputs, the allocation, the operator's pins, who
decided) into a JSON-able dict: per agent the chosen task and its cost, the runner-up task and
its cost, and why (``pinned``, ``unavailable``, or who decided: ``learned``,
``greedy:unvisited``, ``greedy:watchdog``, ``fleet:no_policy``, a peer's name, ...); for a
policy with a Q table V(s) and the Q-values of the best allowed joint actions; for a peer its
scores of the alternatives it weighed (:data:`SCORE_KINDS`); for a route planner its plan (a
route per agent). The scores are the policy's own (:meth:`~.protocol.Policy.alternatives`).
Costs are the policy's: live, in unit-square units (world metres / ``world_size``); ``null``
stands for none or ``inf``. Pure: numpy only.
"""

import json
import math

import numpy as np

from mission_common.operator_state import pin_allocation
from mission_planner.core.allocation import pinned_view
from mission_planner.policy.protocol import DecidedBy

#: What ``score`` of a top action means, by ``score_kind``.
SCORE_KINDS = {
    'q': 'Q(s, a) of the learned policy (higher is better)',
    'makespan': "the route plan's makespan in decision steps (lower is better)",
    'total_cost': "the assignment's total cost, unit-square units (lower is better)",
}


#: Decisions whose allocation is not the asked policy's own.
_NOT_ITS_OWN = frozenset({DecidedBy.COMPLETE, DecidedBy.PINNED, DecidedBy.GREEDY_INVALID})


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


def top_actions(policy, decision) -> tuple:
    """Return ``(score kind, top actions)`` of ``decision``: see :data:`SCORE_KINDS`.

    Each action is ``{'alloc': [task per agent], 'score': s}`` (Q-values also as ``q``), best
    first, with the operator's pins in force filled in. The policy scores the unpinned rest it
    decided; nothing when it was not asked (every task done, every agent pinned), greedy
    replaced its action or it fell back to greedy.
    """
    trace, inputs = decision.trace, decision.inputs
    if decision.decided_by in _NOT_ITS_OWN or (trace is not None and trace.fallback):
        return None, []
    view, active = pinned_view(inputs, decision.pinned)
    own = decision.alloc if active is None else np.where(active >= 0, -1, decision.alloc)
    kind, scored = policy.alternatives(view, own)
    if not scored:
        return None, []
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
    if not policy.plans_routes or policy.plan is None:
        return None
    return {name: [int(j) for j in route] for name, route in zip(names, policy.plan)}


def explain(names, decision, policy=None) -> dict:
    """Return the explanation of ``decision`` (a :class:`~.planner_core.Decision`).

    :param policy: who was asked (default ``decision.policy``), for its Q table or plan.
    """
    policy = decision.policy if policy is None else policy
    body = {
        'time': _number(decision.time), 'trigger': decision.trigger,
        'decided_by': str(decision.decided_by),
        'policy': None if policy is None else policy.name,
        'state_index': decision.state_index, 'value': _number(decision.value),
        'agents': [], 'score_kind': None, 'top_actions': [], 'plan': None,
    }
    inputs = decision.inputs
    if inputs is None:
        return body
    body['agents'] = agent_lines(names, decision.alloc, inputs, decision.pinned,
                                 str(decision.decided_by))
    body['score_kind'], body['top_actions'] = top_actions(policy, decision)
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
