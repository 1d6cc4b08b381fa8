# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Pins the operator state released before the planner saw their task finish.

The task server ends a pin when its task is done and publishes ``tasks/status`` and then
``operator/state``; the planner can get them in the other order (a restarted server, another
delivery path). Deciding in between, with the pin gone but the task still open, may move the
agent off the task it has just finished. :class:`PinHold` keeps such a released pin in force
until the next ``tasks/status`` message says whether the task is finished, and never longer
than ``hold_s`` after the first decision it held: an operator's own release (``task -1``) is
delayed by at most that.

Pure: numpy only, no rclpy.
"""

import numpy as np

from mission_common.operator_state import OperatorState


class PinHold:
    """The released pins held for now: agent -> ``[task, expiry or None]``."""

    def __init__(self):
        self._held = {}

    def __bool__(self) -> bool:
        return bool(self._held)

    def released(self, old: OperatorState, new: OperatorState, finished) -> None:
        """Hold the pins of ``old`` that ``new`` ends while ``finished`` (m,) says open."""
        for i, j in old.pins.items():
            if new.pins.get(i) != j and finished is not None and j < len(finished) \
                    and not finished[j]:
                self._held[i] = [j, None]
        for i in new.pins:
            self._held.pop(i, None)

    def status_arrived(self) -> None:
        """Drop every held pin: a task status came, which says whether their tasks are finished."""
        self._held.clear()

    def pins(self, pins, state: OperatorState, finished, now: float, hold_s: float):
        """Return ``pins`` (``(n,)`` or None) with the held pins added (see the module doc)."""
        if not self._held:
            return pins
        out = np.full(state.n_agents, -1, dtype=np.int64) if pins is None else pins.copy()
        for i, held in list(self._held.items()):
            j, until = held
            if until is None:
                held[1] = until = now + hold_s
            if (now > until or j >= len(finished) or finished[j] or j in state.cancelled
                    or (i, j) in state.forbidden or j in out.tolist() or out[i] >= 0):
                del self._held[i]
                continue
            out[i] = j
        return out
