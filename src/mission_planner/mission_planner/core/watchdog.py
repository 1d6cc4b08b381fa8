# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The live-lock watchdog: greedy decides while the policy makes no task progress.

A policy can live-lock: allocate nobody, or keep agents switching between tasks, so that no
task is ever completed. The watchdog counts regular decisions without task progress; after
``limit`` of them greedy decides until a task is completed. Approaching a task alone does not
end it: the policy that stalled would stall again. An allocated agent at its task (within the
task radius) is dwelling there, which is progress however long the dwell. Pure: numpy only,
no rclpy.
"""

import math

import numpy as np


class LivelockWatchdog:
    """Decisions without task progress, and whether greedy has taken over.

    Progress is a task completed, an allocated agent closer to its task than ever before (by
    ``progress_eps``; the first sight of a pair is not progress), or one at its task (within
    ``at_task``: dwelling).

    :ivar active: greedy decides (the policy made no progress for ``limit`` decisions).
    :ivar steps_without_progress: regular decisions since the last progress.
    """

    def __init__(self, n_agents: int):
        self._n_agents = n_agents
        self._pair_best = np.full((n_agents, 0), math.inf)  # best distance per agent, task
        self._done_count = 0
        self.steps_without_progress = 0
        self.active = False

    def resize(self, m: int) -> None:
        """Follow a new task count, keeping what is known of the tasks that stay."""
        pair_best = np.full((self._n_agents, m), math.inf)
        keep = min(self._pair_best.shape[1], m)
        pair_best[:, :keep] = self._pair_best[:, :keep]
        self._pair_best = pair_best

    def update(self, done: np.ndarray, alloc: np.ndarray, available: np.ndarray, distance, *,
               limit: int, progress_eps: float, at_task: float = 0.0) -> bool:
        """Count one regular decision; return whether :attr:`active` changed.

        :param done: ``(m,)`` done tasks; :param alloc: ``(n,)`` the current allocation.
        :param distance: ``distance(i, j)``, agent ``i`` to task ``j`` (nan when unknown).
        :param limit: decisions without progress before greedy takes over (0 = never).
        :param at_task: an allocated agent this near its open task is dwelling (progress).
        """
        done_count = int(done.sum())
        completed = done_count > self._done_count
        self._done_count = done_count
        approached = False
        m = len(done)
        for i in np.flatnonzero((alloc >= 0) & available).tolist():
            j = int(alloc[i])
            if j >= m or done[j]:
                continue
            d = distance(i, j)
            if not math.isfinite(d):
                continue
            if d <= at_task:
                approached = True   # dwelling at its task
            best = self._pair_best[i, j]
            if d < best - progress_eps:
                approached = approached or math.isfinite(best)
                self._pair_best[i, j] = d
        if completed or done.all() or limit <= 0:
            self.steps_without_progress = 0
            return self._set_active(False)
        if approached:
            self.steps_without_progress = 0
            return False
        self.steps_without_progress += 1
        if self.steps_without_progress >= limit:
            return self._set_active(True)
        return False

    def _set_active(self, active: bool) -> bool:
        changed = active != self.active
        self.active = active
        return changed
