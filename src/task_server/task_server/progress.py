"""Task progress bookkeeping: completion radius, time windows, dwell and status.

Shared by the simulators and the task server node so that "done" means the same everywhere.
Broadcasts over leading batch dimensions.
"""

import numpy as np

from task_server.mission import TaskArrays

OPEN, IN_PROGRESS, DONE = 0, 1, 2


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
    m = task_xy.shape[-2]
    safe = np.clip(alloc, 0, max(m - 1, 0))
    target = np.take_along_axis(task_xy, safe[..., None].repeat(2, axis=-1), axis=-2)
    dist = np.sqrt(((agent_xy - target) ** 2).sum(-1))
    radius = np.take_along_axis(np.broadcast_to(tasks.radius, task_xy.shape[:-1]), safe, -1)
    w_open = np.take_along_axis(np.broadcast_to(tasks.window_open, task_xy.shape[:-1]), safe, -1)
    task_done = np.take_along_axis(done, safe, -1)
    # Tiny slack so that an agent moved exactly onto the task always counts as there.
    at_task = (alloc >= 0) & ~task_done & (dist <= radius + 1e-9) & (np.asarray(t)[..., None]
                                                                      >= w_open)
    # (..., n, m) one-hot of the agent working at each task this interval.
    working = at_task[..., :, None] & (safe[..., :, None] == np.arange(m))
    any_working = working.any(-2)
    dwell_done = dwell_done + np.where(any_working, dt, 0.0)
    newly = any_working & ~done & (dwell_done >= tasks.dwell - 1e-9)
    completed_by = np.where(newly, working.argmax(-2), -1)
    return done | newly, dwell_done, completed_by


def task_status(done, alloc, dwell_done, m):
    """Status per task: OPEN, IN_PROGRESS (allocated or dwell partly done) or DONE."""
    alloc = np.asarray(alloc)
    allocated = (alloc[..., :, None] == np.arange(m)).any(-2)
    status = np.where(allocated | (np.asarray(dwell_done) > 0), IN_PROGRESS, OPEN)
    return np.where(done, DONE, status).astype(np.uint8)
