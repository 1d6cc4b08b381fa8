# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The one interface every allocation policy implements, and who-decided labels.

A policy maps the inputs of one decision to the next joint allocation::

    decide(inputs: DecisionInputs) -> next alloc

:class:`DecisionInputs` carries ``alloc`` ``(n,)`` int (-1 = none), ``costs`` ``(n, m)`` float
in unit-square units (``inf`` = forbidden pair, 0 for a done task), ``done`` ``(m,)`` bool,
``available`` ``(n,)`` bool (agents with fresh odometry; None: all) and, when the caller has
one, the ``scene`` (where the agents and tasks are, the step length): the route planners (the
auction peers, the exact optimum, the fleet layer) plan with it; every other policy ignores it.
A policy never allocates two agents to one task, a done task, a forbidden pair or an
unavailable agent.

Every policy also has ``enc`` (its reduced-state encoding, or None for a policy without
states), ``last`` (the :class:`DecisionTrace` of its last decision), ``plans_routes`` (it plans
routes from the scene and keeps them in ``plan``), and answers :meth:`Policy.preview` (the
allocation it would pick, changing nothing: what event triggering compares) and
:meth:`Policy.alternatives` (its scores of the best joint actions, for the explanation).
:class:`PolicyBase` gives the defaults of a memoryless policy without scores.
"""

from dataclasses import dataclass
from enum import StrEnum
import math
from typing import Protocol, runtime_checkable

import numpy as np


@dataclass(frozen=True, slots=True)
class DecisionTrace:
    """What a policy's last ``decide`` did.

    :ivar state_index: state code of the decision (-1 for policies without states).
    :ivar value: V(s) = max over allowed actions of Q(s, a) (nan without a Q table).
    :ivar fallback: True when the state was never visited in training and greedy decided.
    :ivar top_actions: optional ``((alloc tuple, score), ...)``, best first: the plans a route
        planner compared (the followed one first), for its :meth:`Policy.alternatives`.
    """

    state_index: int = -1
    value: float = math.nan
    fallback: bool = False
    top_actions: tuple = ()


#: The trace of a policy without states (greedy, fixed routes).
NO_TRACE = DecisionTrace()


@dataclass(frozen=True, slots=True)
class Scene:
    """The geometry of one decision, for the policies that plan routes.

    Lengths are in any one unit (world metres, or unit-square units): a leg's step count,
    ``ceil((distance - radius) / step)``, does not depend on it.

    :ivar agent_xy: ``(n, 2)`` agent positions, in the order of ``alloc``.
    :ivar task_xy: ``(m, 2)`` task positions, in the order of ``costs``' columns.
    :ivar step: how far an agent moves in one decision step (speed x decision period): a scalar
        or ``(n,)``.
    :ivar radius: optional ``(m,)`` completion radius of each task (None: 0).
    :ivar dwell_left: optional ``(m,)`` seconds of dwell still to do at each task (None: 0).
    :ivar dt: seconds per decision step (the unit of ``dwell_left``).
    :ivar start_factor: optional ``(n, m)`` multiplier of the distance from agent ``i`` to task
        ``j`` (a slow region on the way: the observer's model correction); None: 1.
    :ivar between_factor: optional ``(m, m)`` multiplier of the distance from task ``l`` to task
        ``j``, every agent alike (None: 1).
    :ivar start_length: optional ``(n, m)`` travel length from agent ``i`` to task ``j`` on a
        map (:class:`mission_common.path_costs.PathCosts`; ``inf``: no path); None: straight.
    :ivar between_length: optional ``(m, m)`` travel length between tasks, with
        ``start_length``.
    """

    agent_xy: np.ndarray
    task_xy: np.ndarray
    step: object
    radius: object = None
    dwell_left: object = None
    dt: float = 1.0
    start_factor: object = None
    between_factor: object = None
    start_length: object = None
    between_length: object = None


@dataclass(frozen=True, slots=True)
class DecisionInputs:
    """What a policy decides from (see the module docstring).

    In the planner, ``alloc`` is the current allocation with unavailable agents and finished
    tasks masked to -1 and ``costs`` are live (:func:`~.snapshot.policy_inputs`).
    """

    alloc: np.ndarray
    costs: np.ndarray
    done: np.ndarray
    available: np.ndarray | None = None
    scene: Scene | None = None


@runtime_checkable
class Policy(Protocol):
    """Decides one joint allocation at a time (see the module docstring)."""

    name: str
    #: The reduced-state encoding the policy decides from; None for a policy without states.
    enc: object | None
    last: DecisionTrace
    #: Whether it plans routes from ``inputs.scene`` (kept in :attr:`plan`).
    plans_routes: bool
    #: The standing routes (task indices per agent) of a route planner, else None.
    plan: list | None

    def decide(self, inputs: DecisionInputs) -> np.ndarray:
        ...

    def preview(self, inputs: DecisionInputs) -> np.ndarray:
        """Return the allocation :meth:`decide` would pick now, changing nothing."""
        ...

    def alternatives(self, inputs: DecisionInputs, alloc) -> tuple:
        """Return ``(score kind, [(alloc, score), ...])`` of this decision's best actions.

        ``alloc`` is what the policy decided from ``inputs``; ``(None, [])`` when it scores
        nothing. The kinds are the explanation's ``score_kind``.
        """
        ...

    def close(self) -> None:
        """Release what the policy holds beyond itself (a worker process)."""
        ...


@runtime_checkable
class BatchPolicy(Policy, Protocol):
    """A policy that also decides a whole batch of episodes at once (every agent available)."""

    def decide_batch(self, alloc, costs, done) -> tuple[np.ndarray, np.ndarray]:
        """``((B, n) allocations, (B,) fallback flags)``."""
        ...


class PolicyBase:
    """The defaults of a memoryless policy that plans no routes and scores nothing."""

    enc = None
    plans_routes = False
    plan = None
    last = NO_TRACE

    def decide(self, inputs: DecisionInputs) -> np.ndarray:
        raise NotImplementedError

    def preview(self, inputs: DecisionInputs) -> np.ndarray:
        return self.decide(inputs)

    def alternatives(self, inputs: DecisionInputs, alloc) -> tuple:
        return None, []

    def close(self) -> None:
        return None


class DecidedBy(StrEnum):
    """Who decided an allocation (the planner's decisions, ``/diagnostics``, the summary)."""

    LEARNED = 'learned'
    #: The configured policy is greedy (``policy:=greedy``, or ``fallback:=greedy`` in use).
    GREEDY = 'greedy'
    #: No policy covers the agent and task count: greedy decides instead.
    GREEDY_NO_POLICY = 'greedy:no_policy'
    #: The live-lock watchdog is active.
    GREEDY_WATCHDOG = 'greedy:watchdog'
    #: The learned policy never visited this state.
    GREEDY_UNVISITED = 'greedy:unvisited'
    #: The policy returned an action violating the masks.
    GREEDY_INVALID = 'greedy:invalid_action'
    #: Every task is done: nobody is allocated.
    COMPLETE = 'complete'
    #: Every agent that could work is pinned by the operator (``operator/assign``).
    PINNED = 'pinned'
    #: A peer planner is the configured policy (``policy:=<peer>``).
    HUNGARIAN = 'hungarian'
    AUCTION = 'auction'
    AUCTION_LS = 'auction_ls'
    OPTIMAL = 'optimal'
    ORTOOLS = 'ortools'
    #: The learned fleet layer on top of auction_ls (``policy:=fleet``).
    FLEET = 'fleet'
    #: No Q-table policy covers the fleet shape: the learned fleet layer (auction_ls plus the
    #: learned plan-edit search) decides.
    FLEET_NO_POLICY = 'fleet:no_policy'
