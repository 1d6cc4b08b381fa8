# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The last odometry of every agent: where it is, and whether it counts as available.

An agent whose odometry is older than the planner's ``odom_timeout`` is unavailable: its
allocation is masked to -1 and its task goes back to the others, until its odometry resumes.
:meth:`FleetOdometry.changes` says who dropped out or (re)joined since it was last asked, for
the node's log. Pure: numpy only, no rclpy.
"""

from dataclasses import dataclass
import math

import numpy as np


@dataclass(frozen=True)
class AvailabilityChange:
    """Agent ``agent`` (row index) became available or unavailable.

    :ivar available: it is available now (its pose is fresh).
    :ivar first: its first pose ever (a join, not a rejoin).
    :ivar silent_s: unavailable: how old its last pose is; rejoined: how long it was silent.
    """

    agent: int
    available: bool
    first: bool
    silent_s: float


class FleetOdometry:
    """Position, time and count of the latest odometry per agent (agents in row order).

    :ivar xy: ``(n, 2)`` last positions (nan until an agent is seen).
    :ivar time: ``(n,)`` when they arrived (-inf until then).
    :ivar count: ``(n,)`` odometry messages accepted per agent.
    """

    def __init__(self, n_agents: int):
        self.xy = np.full((n_agents, 2), np.nan)
        self.time = np.full(n_agents, -math.inf)
        self.count = np.zeros(n_agents, dtype=np.int64)
        # The times again as plain floats: availability is asked on every odometry message,
        # and a few agents are compared faster without numpy.
        self._times = [-math.inf] * n_agents
        self._reported = bytes(n_agents)  # the availability :meth:`changes` last reported
        self._silent_from = [-math.inf] * n_agents  # last pose before a drop-out

    def update(self, i: int, xy, now: float) -> bool:
        """Agent ``i`` is at ``xy`` (validated) at time ``now``; return whether it is its first."""
        first = self._times[i] == -math.inf
        self.xy[i] = xy
        self.time[i] = now
        self._times[i] = now
        self.count[i] += 1
        return first

    def available(self, now: float, timeout) -> np.ndarray:
        """``(n,)`` bool: agents whose odometry is at most ``timeout`` old.

        :param timeout: seconds, one for all agents or one per agent.
        """
        return (now - self.time) <= timeout

    def available_key(self, now: float, timeout) -> bytes:
        """Return :meth:`available` as its bytes (``.tobytes()``), computed without numpy."""
        if isinstance(timeout, (int, float)):
            return bytes([now - t <= timeout for t in self._times])
        return bytes([now - t <= limit for t, limit in zip(self._times, timeout)])

    def changes(self, now: float, timeout) -> list[AvailabilityChange]:
        """Return the agents whose availability changed since the last call (row order)."""
        key = self.available_key(now, timeout)
        if key == self._reported:
            return []
        out = []
        for i, (ok, was) in enumerate(zip(key, self._reported)):
            if ok == was:
                continue
            t = self._times[i]
            if not ok:
                self._silent_from[i] = t
                out.append(AvailabilityChange(i, False, False, now - t))
            else:
                first = self._silent_from[i] == -math.inf
                out.append(AvailabilityChange(i, True, first,
                                              0.0 if first else t - self._silent_from[i]))
        self._reported = key
        return out

    def distance(self, i: int, xy) -> float:
        """Distance from agent ``i`` to the point ``xy`` (nan until the agent is seen)."""
        d = self.xy[i] - xy
        return float(math.hypot(d[0], d[1]))
