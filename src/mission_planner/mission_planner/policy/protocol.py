# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The one interface every allocation policy implements, and who-decided labels.

A policy maps the live reduced inputs to the next joint allocation::

    decide(alloc, costs, done, available=None) -> next alloc

``alloc`` is ``(n,)`` int (-1 = none), ``costs`` ``(n, m)`` float in unit-square units (``inf`` =
forbidden pair, 0 for a done task), ``done`` ``(m,)`` bool, ``available`` ``(n,)`` bool (agents
with fresh odometry). A policy never allocates two agents to one task, a done task, a forbidden
pair or an unavailable agent. Every policy also has ``enc`` (its reduced-state encoding, or None
for a policy without states) and ``last`` (the :class:`DecisionTrace` of its last decision).

Planners of routes (the auction peers, the exact optimum) also need task-task distances, which
``costs`` does not carry. They declare ``uses_scene = True`` and take one more keyword,
``decide(alloc, costs, done, available=None, scene=None)``, where ``scene`` is a
:class:`Scene` (where the agents and tasks are, the step length). Callers hand it over through
:func:`decide_with_scene`, which passes it only to a policy that declares it, so every other
policy and every existing caller stays unchanged.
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
    :ivar top_actions: optional ``((alloc tuple, score), ...)``, best first: the Q-values (or a
        peer's scores) of the best joint actions, for the decision's explanation. Empty when
        the policy does not report them (the explanation then reads a Q table itself).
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


def decide_with_scene(policy, alloc, costs, done, available=None, scene=None) -> np.ndarray:
    """Call ``policy.decide``, handing ``scene`` over only to a policy that uses one."""
    if scene is not None and getattr(policy, 'uses_scene', False):
        return policy.decide(alloc, costs, done, available, scene=scene)
    return policy.decide(alloc, costs, done, available)


@runtime_checkable
class Policy(Protocol):
    """Decides one joint allocation at a time (see the module docstring)."""

    name: str
    #: The reduced-state encoding the policy decides from; None for a policy without states.
    enc: object | None
    last: DecisionTrace

    def decide(self, alloc, costs, done, available=None) -> np.ndarray:
        ...


@runtime_checkable
class ScenePolicy(Policy, Protocol):
    """A policy that plans with the decision's :class:`Scene` (``uses_scene`` is True)."""

    uses_scene: bool

    def decide(self, alloc, costs, done, available=None, scene=None) -> np.ndarray:
        ...


@runtime_checkable
class BatchPolicy(Policy, Protocol):
    """A policy that also decides a whole batch of episodes at once (every agent available)."""

    def decide_batch(self, alloc, costs, done) -> tuple[np.ndarray, np.ndarray]:
        """``((B, n) allocations, (B,) fallback flags)``."""
        ...


class DecidedBy(StrEnum):
    """Who decided an allocation (the planner's decisions, ``/diagnostics``, the summary)."""

    LEARNED = 'learned'
    #: A non-learned peer planner decides (``policy:=auction_ls`` etc.; the description names it).
    PEER = 'peer'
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
    #: The learned fleet layer on top of auction_ls (``policy:=fleet``).
    FLEET = 'fleet'
    #: No Q-table policy covers the fleet shape: the learned fleet layer (auction_ls plus the
    #: learned plan-edit search) decides.
    FLEET_NO_POLICY = 'fleet:no_policy'
