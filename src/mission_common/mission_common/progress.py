# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Task progress bookkeeping: completion radius, time windows, dwell and status.

Shared by the simulators and the task server node so that "done" means the same everywhere.
Broadcasts over leading batch dimensions.
"""

import numpy as np

from mission_common.mission import TaskArrays

OPEN, IN_PROGRESS, DONE = 0, 1, 2
#: Status of a task the operator cancelled: finished like a done task, never worked on again.
CANCELLED = 3


def _gather(values, index):
    """Gather ``values[..., index[..., k]]`` along the task axis.

    ``values`` is ``(..., m[, 2])``, ``index`` ``(..., n)``; plain fancy indexing (faster than
    ``take_along_axis``).
    """
    lead = index.shape[:-1]
    if not lead:
        return values[index]
    flat_values = values.reshape((-1,) + values.shape[len(lead):])
    flat_index = index.reshape(-1, index.shape[-1])
    rows = np.arange(flat_index.shape[0])[:, None]
    return flat_values[rows, flat_index].reshape(index.shape + values.shape[len(lead) + 1:])


def _task_attribute(values, index, shape):
    """Look up a task attribute (shared ``(m,)`` or per episode ``(..., m)``) per agent."""
    values = np.asarray(values)
    if values.ndim == 1:
        return values[index]
    return _gather(np.broadcast_to(values, shape), index)


def update_progress(agent_xy, alloc, task_xy, tasks: TaskArrays, done, dwell_done, t, dt):
    """Advance dwell and completion by one interval ``dt`` ending at time ``t``.

    An allocated agent within ``radius`` of its (open) task, with ``t >= window_open``, adds
    ``dt`` of dwell; a task whose dwell reaches its ``dwell`` is done. Dwell already done is kept
    when the agent leaves (an interrupted dwell resumes later).

    :param agent_xy: ``(..., n, 2)``; :param alloc: ``(..., n)`` int, -1 = none.
    :param task_xy: ``(..., m, 2)``; :param done: ``(..., m)`` bool;
        :param dwell_done: ``(..., m)``.
    :returns: ``(done, dwell_done, completed_by)``: new arrays, and ``(..., m)`` int with the index
        of the agent that completed each task in this interval (-1 if none).
    """
    alloc = np.asarray(alloc)
    done = np.asarray(done, dtype=bool)
    m = task_xy.shape[-2]
    safe = np.clip(alloc, 0, max(m - 1, 0))
    target = _gather(task_xy, safe)
    diff = agent_xy - target
    dist = np.sqrt(diff[..., 0] * diff[..., 0] + diff[..., 1] * diff[..., 1])
    radius = _task_attribute(tasks.radius, safe, task_xy.shape[:-1])
    w_open = _task_attribute(tasks.window_open, safe, task_xy.shape[:-1])
    task_done = _gather(np.broadcast_to(done, task_xy.shape[:-1]), safe)
    # Tiny slack so that an agent moved exactly onto the task always counts as there.
    at_task = (alloc >= 0) & ~task_done & (dist <= radius + 1e-9) & (np.asarray(t)[..., None]
                                                                      >= w_open)
    # (..., n, m) one-hot of the agent working at each task this interval.
    working = at_task[..., :, None] & (safe[..., :, None] == np.arange(m))
    # any / first-true over the (few) agents, unrolled: numpy reductions over a short axis of a
    # big batch are slow.
    n = working.shape[-2]
    any_working = working[..., 0, :].copy() if n else np.zeros(done.shape, dtype=bool)
    first = np.zeros(any_working.shape, dtype=np.int64)
    for i in range(n - 1, 0, -1):
        first = np.where(working[..., i, :], i, first)
        any_working |= working[..., i, :]
    first = np.where(working[..., 0, :], 0, first) if n else first
    dwell_done = dwell_done + np.where(any_working, dt, 0.0)
    newly = any_working & ~done & (dwell_done >= tasks.dwell - 1e-9)
    completed_by = np.where(newly, first, -1)
    return done | newly, dwell_done, completed_by


def task_status(done, alloc, dwell_done, m, cancelled=None):
    """Status per task: OPEN, IN_PROGRESS (allocated or dwell partly done), DONE or CANCELLED.

    :param cancelled: ``(..., m)`` bool, the tasks the operator cancelled (None: none). A
        cancelled task is CANCELLED whatever its progress or allocation.
    """
    alloc = np.asarray(alloc)
    allocated = (alloc[..., :, None] == np.arange(m)).any(-2)
    status = np.where(allocated | (np.asarray(dwell_done) > 0), IN_PROGRESS, OPEN)
    status = np.where(done, DONE, status)
    if cancelled is not None:
        status = np.where(cancelled, CANCELLED, status)
    return status.astype(np.uint8)
