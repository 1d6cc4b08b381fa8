# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Which agents need their ``goal_pose`` (again): on an allocation change, and without progress.

A goal is sent when an agent's allocation changes to a task. It is sent again when the agent's
odometry shows no progress toward it for ``retry_s`` (a lost message, a robot that did not take
the goal): progress is a distance to the goal smaller than the best so far by ``progress_eps``.
An agent within ``arrive_tol`` of its goal is there (dwelling) and never needs it again.
Pure: numpy only, no rclpy.
"""

import math

import numpy as np


class GoalTracker:
    """The goal task of every agent, its best distance, and when it was sent or approached.

    Distances come from ``distance(i, j)``: agent ``i`` to task ``j`` (nan when unknown).
    """

    def __init__(self, n_agents: int):
        self._task = np.full(n_agents, -1, dtype=np.int64)
        self._best = np.full(n_agents, math.inf)
        self._progress_at = np.full(n_agents, -math.inf)
        self._sent_at = np.full(n_agents, -math.inf)

    def task(self, i: int) -> int:
        """Return agent ``i``'s goal task (-1 none)."""
        return int(self._task[i])

    def assign(self, alloc: np.ndarray, previous: np.ndarray, distance, now: float, *,
               arrive_tol: float) -> tuple:
        """Follow a new allocation; return the agents whose goal must be sent now.

        Those are the agents whose allocation changed to a task; they count as sent now. An
        unallocated agent has no goal.
        """
        new_l, prev_l = alloc.tolist(), previous.tolist()
        goals = tuple(i for i, (j, k) in enumerate(zip(new_l, prev_l)) if j != k and j >= 0)
        for i in goals:
            d = distance(i, new_l[i])
            self._task[i] = new_l[i]
            self._best[i] = d if math.isfinite(d) else math.inf
            if prev_l[i] < 0 or distance(i, prev_l[i]) <= arrive_tol:
                # A switch from one goal to another keeps the clock of the last progress (a
                # robot that cannot move is stuck whichever goal it is given), unless the
                # robot reached the goal it leaves: arriving is progress.
                self._progress_at[i] = now
            self._sent_at[i] = now
        for i, j in enumerate(new_l):
            if j < 0:
                self._task[i] = -1
        return goals

    def drop_tasks_from(self, m: int) -> None:
        """Forget goals on tasks ``>= m`` (the task count shrank)."""
        self._task = np.where(self._task < m, self._task, -1)

    def due(self, now: float, available: np.ndarray, distance, *, retry_s: float,
            progress_eps: float, arrive_tol: float) -> list:
        """Return the available agents whose goal must be sent again; they count as sent now."""
        due = []
        for i in np.flatnonzero((self._task >= 0) & available).tolist():
            d = distance(i, int(self._task[i]))
            if not math.isfinite(d):
                continue
            if d < self._best[i] - progress_eps:
                self._best[i] = d
                self._progress_at[i] = now
            if d <= arrive_tol:
                continue
            if now - max(self._progress_at[i], self._sent_at[i]) >= retry_s:
                self._sent_at[i] = now
                due.append(i)
        return due

    def tasks(self) -> np.ndarray:
        """Return ``(n,)`` every agent's goal task (-1 none)."""
        return self._task.copy()

    def stalled(self, now: float, distance, arrive_tol: float) -> np.ndarray:
        """Return ``(n,)`` seconds since each agent last got closer to its goal.

        0 for an agent without a goal, one not seen, or one there (within ``arrive_tol``).
        Progress is what :meth:`due` last measured (it runs first, on every regular decision).
        """
        out = np.zeros(len(self._task))
        for i in np.flatnonzero(self._task >= 0).tolist():
            d = distance(i, int(self._task[i]))
            if math.isfinite(d) and d > arrive_tol:
                out[i] = now - self._progress_at[i]
        return out

