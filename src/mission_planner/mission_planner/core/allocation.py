# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The decision itself: which policy decides, and its allocation checked before it is used.

:class:`PolicyTable` holds the policy of every task count (resolved by the node, maybe to
greedy) and picks who decides now: greedy while the live-lock watchdog is active, or when no
policy covers the count. :func:`checked_allocation` asks that policy and never lets an invalid
joint action through (:func:`check_allocation`): a policy's action that violates the masks is
replaced by greedy's, and a bug in greedy itself raises.

The operator's pins (``operator/assign``) hold in every policy: :func:`pinned_view` hides the
pinned agents and their tasks from the policy (the agents unavailable, the tasks taken), the
policy decides the rest, and :func:`~mission_common.operator_state.pin_allocation` puts the
pinned agents on their tasks. A pin is in force while its agent is available and its task is
open and not forbidden to it; an agent that dropped out leaves its pinned task to the others
until it is back. Pure: numpy only, no rclpy.
"""

from dataclasses import dataclass, replace
import math

import numpy as np

from mission_common.operator_state import pin_allocation
from mission_planner.policy.protocol import DecidedBy, DecisionInputs, DecisionTrace, NO_TRACE


class AllocationError(AssertionError):
    """An allocation that must never be published (dual allocation, done task, ...)."""


def check_allocation(alloc, n_agents: int, costs=None, done=None, available=None) -> None:
    """Raise :class:`AllocationError` unless ``alloc`` is a valid joint action.

    Valid: ``(n_agents,)`` integers in ``-1 .. m-1``, no two agents on one task, and, when given,
    no done task, no forbidden pair (``inf`` cost) and no unavailable agent allocated. Plain
    Python (it runs twice per decision, on a handful of agents).
    """
    a = np.asarray(alloc)
    if a.shape != (n_agents,) or a.dtype.kind not in 'iu':
        raise AllocationError(f'allocation {a.tolist()} is not {n_agents} integers')
    values = a.tolist()
    taken = [j for j in values if j >= 0]
    if len(set(taken)) != len(taken):
        raise AllocationError(f'dual allocation {values}')
    if any(j < -1 for j in values):
        raise AllocationError(f'allocation {values} names task < -1')
    if costs is not None:
        rows = costs.tolist() if isinstance(costs, np.ndarray) else costs
        m = len(rows[0]) if rows else 0
        for i, j in enumerate(values):
            if j >= m:
                raise AllocationError(f'allocation {values} names a task >= {m}')
            if j >= 0 and not math.isfinite(rows[i][j]):
                raise AllocationError(f'allocation {values} uses a forbidden pair')
    if done is not None and taken:
        flags = done.tolist() if isinstance(done, np.ndarray) else list(done)
        if any(flags[j] for j in taken):
            raise AllocationError(f'allocation {values} names a done task')
    if available is not None:
        ok = available.tolist() if isinstance(available, np.ndarray) else list(available)
        if any(j >= 0 and not ok[i] for i, j in enumerate(values)):
            raise AllocationError(f'allocation {values} allocates an unavailable agent')


class PolicyTable:
    """The policy of every task count, and who decides now.

    :param greedy: decides the counts set to None, the counts never set, and for the watchdog.
    """

    def __init__(self, greedy):
        self.greedy = greedy
        self._by_count = {}  # task count -> (policy or None, label when None)

    def set(self, n_tasks: int, policy, label: DecidedBy = DecidedBy.LEARNED) -> None:
        """Use ``policy`` for ``n_tasks`` tasks; ``None`` = greedy, reported as ``label``."""
        self._by_count[n_tasks] = (policy, DecidedBy(label))

    def covers(self, n_tasks: int) -> bool:
        """Whether :meth:`set` was called for ``n_tasks`` (resolved, maybe to greedy)."""
        return n_tasks in self._by_count

    def select(self, n_tasks: int, watchdog_active: bool) -> tuple:
        """``(policy, label)`` that decides ``n_tasks`` tasks now."""
        if watchdog_active:
            return self.greedy, DecidedBy.GREEDY_WATCHDOG
        policy, label = self._by_count.get(n_tasks, (None, DecidedBy.GREEDY_NO_POLICY))
        if policy is None:
            return self.greedy, label
        return policy, label


@dataclass(frozen=True)
class CheckedAllocation:
    """A valid joint action and who decided it.

    :ivar trace: what the policy reported of its decision (:data:`NO_TRACE` when it was not
        asked: every task done).
    :ivar invalid: the policy's action violated the masks and greedy's replaced it.
    :ivar pinned: ``(n,)`` the pins in force (-1 = not pinned), or None without any.
    """

    alloc: np.ndarray
    decided_by: DecidedBy
    trace: DecisionTrace = NO_TRACE
    invalid: bool = False
    pinned: np.ndarray | None = None


def pinned_view(inputs: DecisionInputs, pinned) -> tuple[DecisionInputs, np.ndarray | None]:
    """Return the inputs the policy decides the unpinned rest from, and the pins in force.

    :param pinned: ``(n,)`` each agent's pinned task (-1 = none), or None.
    """
    if pinned is None:
        return inputs, None
    done, ok, costs = inputs.done, inputs.available, inputs.costs
    m = len(done)
    active = np.array([j if 0 <= j < m and ok[i] and not done[j] and math.isfinite(costs[i, j])
                       else -1 for i, j in enumerate(np.asarray(pinned).tolist())],
                      dtype=np.int64)
    agents = active >= 0
    if not agents.any():
        return inputs, None
    tasks = active[agents]
    view_done = done.copy()
    view_done[tasks] = True
    view_costs = costs.copy()
    view_costs[:, tasks] = 0.0  # a taken task is a done one to the policy (cost 0)
    alloc = np.where(agents | np.isin(inputs.alloc, tasks), -1, inputs.alloc)
    return replace(inputs, alloc=alloc, costs=view_costs, done=view_done,
                   available=ok & ~agents), active


def checked_allocation(policy, label: DecidedBy, greedy, inputs: DecisionInputs,
                       pinned=None) -> CheckedAllocation:
    """Ask ``policy`` (reported as ``label``) for the next allocation; never an invalid one.

    Every task done: nobody is allocated (:attr:`DecidedBy.COMPLETE`). A state the learned
    policy never visited is reported as :attr:`DecidedBy.GREEDY_UNVISITED` (the policy fell
    back to greedy itself), an action violating the masks as :attr:`DecidedBy.GREEDY_INVALID`.
    With ``pinned`` (``(n,)``, -1 = none) the pins in force hold (module docstring); when they
    leave the policy nothing to decide, :attr:`DecidedBy.PINNED` decided.
    """
    n = len(inputs.alloc)
    if all(inputs.done.tolist()):
        return CheckedAllocation(np.full(n, -1, dtype=np.int64), DecidedBy.COMPLETE)
    view, active = pinned_view(inputs, pinned)
    if active is None:
        return _checked(policy, label, greedy, inputs)
    if all(view.done.tolist()) or not view.available.any():
        decided = CheckedAllocation(np.full(n, -1, dtype=np.int64), DecidedBy.PINNED)
    else:
        decided = _checked(policy, label, greedy, view)
    new = pin_allocation(decided.alloc, active)
    check_allocation(new, n, inputs.costs, inputs.done, inputs.available)
    return replace(decided, alloc=new, pinned=active)


def _checked(policy, label, greedy, inputs: DecisionInputs) -> CheckedAllocation:
    n = len(inputs.alloc)
    new = np.asarray(policy.decide(inputs), dtype=np.int64)
    trace = policy.last
    if trace.fallback:
        label = DecidedBy.GREEDY_UNVISITED
    try:
        check_allocation(new, n, inputs.costs, inputs.done, inputs.available)
    except AllocationError:
        new = np.asarray(greedy.decide(inputs), dtype=np.int64)
        # Never published otherwise: this raises on a bug in greedy itself.
        check_allocation(new, n, inputs.costs, inputs.done, inputs.available)
        return CheckedAllocation(new, DecidedBy.GREEDY_INVALID, trace, invalid=True)
    return CheckedAllocation(new, label, trace)
