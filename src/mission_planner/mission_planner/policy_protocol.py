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
    """

    state_index: int = -1
    value: float = math.nan
    fallback: bool = False


#: The trace of a policy without states (greedy, fixed routes).
NO_TRACE = DecisionTrace()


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
class BatchPolicy(Policy, Protocol):
    """A policy that also decides a whole batch of episodes at once (every agent available)."""

    def decide_batch(self, alloc, costs, done) -> tuple[np.ndarray, np.ndarray]:
        """``((B, n) allocations, (B,) fallback flags)``."""
        ...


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
