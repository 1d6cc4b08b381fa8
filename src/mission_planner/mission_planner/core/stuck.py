# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Stuck robots: a goal and no progress toward it for ``stuck_timeout_s``, its pose fresh.

Whatever the goal interface, a robot that reports its pose but does not get closer to its goal
(blocked, a goal its navigation rejected, a robot stopped short of the task) would keep its task
for ever, the goal re-sent every ``goal_retry_s``. :class:`StuckWatch` declares it stuck: the
planner masks it out (its task goes back to the others, as for a robot whose pose is stale),
penalises the pair (agent, task) for ``penalty_s`` (:func:`penalise`: forbidden while another
available agent may do the task, else its cost plus :data:`PAIR_PENALTY`) and reports it. It is
released, and may get new work, once its pose is ``release_m`` from where it got stuck (it
moves again). Pure: numpy only, no rclpy.
"""

from dataclasses import dataclass
import math

import numpy as np

#: Added to a penalised pair's cost when no other agent may do its task (unit-square units:
#: one side of the world).
PAIR_PENALTY = 1.0


def penalise(costs, pairs, available, done) -> np.ndarray:
    """Return ``costs`` ``(n, m)`` with the penalised ``(agent, task)`` pairs penalised.

    A pair is forbidden (``inf``) while another available agent has a finite cost for the task
    (the task is done by another robot); when none has, it costs :data:`PAIR_PENALTY` more (the
    task is not held up for ``penalty_s``). Done tasks and forbidden pairs are left alone.
    """
    costs = np.array(costs, dtype=float)
    n, m = costs.shape
    for i, j in pairs:
        if i >= n or j >= m or done[j] or not np.isfinite(costs[i, j]):
            continue
        others = np.isfinite(costs[:, j]) & np.asarray(available, dtype=bool)
        others[i] = False
        costs[i, j] = math.inf if others.any() else costs[i, j] + PAIR_PENALTY
    return costs


@dataclass(frozen=True)
class StuckChange:
    """Agent ``agent`` got stuck on ``task`` (``stuck``) or moved again (``task`` -1)."""

    agent: int
    stuck: bool
    task: int
    stalled_s: float


class StuckWatch:
    """Which agents are stuck, where they stopped, and the pairs penalised until when."""

    def __init__(self, n_agents: int):
        self.stuck = np.zeros(n_agents, dtype=bool)
        #: Per agent the task it got stuck on (-1 none) and where it stood then.
        self.task = np.full(n_agents, -1, dtype=np.int64)
        self._at = np.full((n_agents, 2), math.nan)
        self._penalty_until = {}   # (agent, task) -> time
        self.episodes = np.zeros(n_agents, dtype=np.int64)

    def check(self, now: float, goal_tasks, stalled_s, available, xy, *, timeout_s: float,
              penalty_s: float) -> list[StuckChange]:
        """Declare stuck every available agent whose goal made no progress for ``timeout_s``.

        :param goal_tasks: ``(n,)`` each agent's goal task (-1 none); :param stalled_s:
            ``(n,)`` seconds since its last progress toward it (0 without a goal or when
            there); :param available: ``(n,)`` its pose is fresh; :param xy: ``(n, 2)`` poses.
        """
        if timeout_s <= 0:
            return []
        out = []
        for i in np.flatnonzero(~self.stuck & available & (np.asarray(goal_tasks) >= 0)
                                & (np.asarray(stalled_s) >= timeout_s)).tolist():
            j = int(goal_tasks[i])
            self.stuck[i], self.task[i], self._at[i] = True, j, xy[i]
            self._penalty_until[(i, j)] = now + penalty_s
            self.episodes[i] += 1
            out.append(StuckChange(i, True, j, float(stalled_s[i])))
        return out

    def moved(self, i: int, xy, release_m: float) -> StuckChange | None:
        """Release agent ``i`` when ``xy`` is ``release_m`` from where it got stuck."""
        if not self.stuck[i]:
            return None
        at = self._at[i]
        if math.hypot(xy[0] - at[0], xy[1] - at[1]) < release_m:
            return None
        self.stuck[i], self.task[i] = False, -1
        return StuckChange(i, False, -1, 0.0)

    def add_penalty(self, i: int, j: int, until: float) -> None:
        """Penalise the pair ``(i, j)`` until ``until`` (a goal its robot did not reach)."""
        self._penalty_until[(i, j)] = max(until, self._penalty_until.get((i, j), until))

    def penalised(self, now: float) -> list[tuple[int, int]]:
        """Return the ``(agent, task)`` pairs penalised at ``now`` (and forget expired ones)."""
        self._penalty_until = {pair: t for pair, t in self._penalty_until.items() if t > now}
        return sorted(self._penalty_until)

    def drop_tasks_from(self, m: int) -> None:
        """Forget penalties on tasks ``>= m`` (the task count shrank)."""
        self._penalty_until = {p: t for p, t in self._penalty_until.items() if p[1] < m}
