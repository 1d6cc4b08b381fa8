# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""When an input decides at once, instead of waiting for the regular decision.

**Event-driven decisions.** The planner decides regularly (the node's ``decision_rate`` timer)
and also polls after every accepted input: :class:`DecisionTrigger` says whether that input
changed the reduced state enough to decide at once, as selected by ``events``:

- ``urgent`` (default): an agent's availability changed (it dropped out, or its odometry
  resumed: the odometry message that brings it back decides) or the task count changed (a task
  was added); for a route planner (a policy that plans with the scene: the peers, the fleet
  layer) also a task done, since its plan holds the agent's next task and waiting for the
  regular decision only idles the agent. Everything else is decided on the regular decision
  grid, as the learned policy was trained: the simulator decides once per step, from the
  state at the end of the step. Deciding at every cost-level crossing of the continuous motion
  shows the policy states the simulator skips (missions run longer than simulated with the
  learned policy), and reallocating the moment a task is done skips the rest of the step the
  simulator spends on it (missions run shorter than simulated); ``bench/bench_ros.py``
  measures both against the simulator.
- ``all``: also any other change of the reduced state of the current allocation (the policy's
  encoding of ``(alloc, costs, done)``; for policies without an encoding, the allocation they
  would pick), including task completions and cost levels moved by odometry.
- ``none``: regular decisions only.

A decision's own new allocation does not count as a change, so decisions never cascade.

**Hold** (``all`` only). After an allocation change, a non-urgent change of the state is not
decided by an event for ``hold_s`` (the node uses one decision period); the next input after
that decides it, or the regular decision does. Without it, a policy whose reduced state flips
with the motion it commands (an agent between two tasks of nearly equal cost) would chatter at
the odometry rate.

Pure: numpy only, no rclpy.
"""

import math

import numpy as np

from mission_planner.policy.protocol import DecisionInputs

#: Which input changes trigger an immediate decision (``Options.events``).
EVENT_MODES = ('urgent', 'all', 'none')


def state_signature(policy, inputs: DecisionInputs) -> tuple:
    """Return what must change for ``events='all'`` to decide: the reduced state of ``inputs``.

    The task count, done tasks, available agents and the policy's state code; a policy without
    an encoding (greedy, the peers) is asked for the allocation it would pick
    (:meth:`~.protocol.Policy.preview`, which changes nothing: signing an input must not change
    what the next decision starts from), which is its state.
    """
    if policy.enc is not None:
        code, _ = policy.enc.encode(inputs.alloc.tolist(), inputs.costs.tolist(),
                                    inputs.done.tolist())
    else:
        code = tuple(np.asarray(policy.preview(inputs)).tolist())
    done = inputs.done
    return (len(done), done.tobytes(), inputs.available.tobytes(), code)


class DecisionTrigger:
    """Whether the latest input decides at once (see the module docstring).

    The planner asks :meth:`is_urgent`, then :meth:`may_decide`, then (for a non-urgent input)
    :meth:`state_changed`, and reports every decision it makes with :meth:`decided`.
    """

    def __init__(self):
        self._signature = None
        #: ``(policy, inputs)`` the last decision left, signed when the next input asks.
        self._left = None
        self._urgent_key = None
        self._done_key = None
        self._changed_at = -math.inf

    def forget(self) -> None:
        """Make the next input decide (the policy or the task count changed)."""
        self._signature = None
        self._left = None

    def is_urgent(self, n_tasks: int, available, done: bytes | None = None) -> bool:
        """Whether availability, the task count (or ``done``) changed since the last decision.

        :param available: ``(n,)`` bool array, or its ``tobytes()`` (asked on every message:
            :meth:`~mission_planner.core.odometry.FleetOdometry.available_key`).
        :param done: the finished tasks as ``tobytes()``, for a route planner; None: not asked.
        """
        key = available if isinstance(available, bytes) else available.tobytes()
        return (n_tasks, key) != self._urgent_key or (done is not None
                                                       and done != self._done_key)

    def holding(self, now: float, hold_s: float) -> bool:
        """Whether the last allocation change is less than ``hold_s`` old."""
        return now - self._changed_at < hold_s

    def may_decide(self, now: float, urgent: bool, *, events: str, hold_s: float) -> bool:
        """Whether an input may decide under ``events`` (urgent, or ``all`` not held).

        Asked only where events decide at all (not under ``none``: the core asks first).
        """
        return urgent or (events == 'all' and not self.holding(now, hold_s))

    def state_changed(self, policy, inputs: DecisionInputs) -> bool:
        """Whether the reduced state of ``inputs`` differs from the one the last decision left."""
        return state_signature(policy, inputs) != self._last_signature()

    def decided(self, now: float, policy, left: DecisionInputs, changed: bool) -> None:
        """Record a decision: ``left`` holds its new allocation, ``changed`` whether it moved."""
        if changed:
            self._changed_at = now
        self._urgent_key = (len(left.done), left.available.tobytes())
        self._done_key = left.done.tobytes()
        # Signed when the next input asks for it (after the allocation is out), not here.
        self._signature = None
        self._left = (policy, left)

    def _last_signature(self):
        if self._signature is None and self._left is not None:
            self._signature = state_signature(*self._left)
            self._left = None
        return self._signature
