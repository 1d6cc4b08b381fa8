# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The task server's tasks and their progress: one record per task, no ROS.

A :class:`TaskBoard` holds, per task, its :class:`~mission_common.mission.TaskSpec`, its progress
(done, dwell done), its status, who completed it and when, and where it came from (``'mission'``
or ``'added'``), as the :class:`~task_server.store.TaskRecord` the store keeps. It also holds the
current allocation, because the status depends on it. Completion is
:func:`mission_common.progress.update_progress` and the status
:func:`mission_common.progress.task_status`, both called in one place each, so a new status is
added by changing :meth:`TaskBoard._refresh_status` alone.

Every change returns a :class:`BoardChange` naming the tasks to persist and whether the status
(and so the costs) must be republished. Times are seconds since the mission start.
"""

from dataclasses import dataclass, replace

import numpy as np

from mission_common.costs import cost_matrix, CostWeights, coupling_costs
from mission_common.mission import Mission, TaskArrays, TaskSpec
from mission_common.progress import DONE, IN_PROGRESS, OPEN, task_status, update_progress
from task_server.store import TaskRecord

#: Status code -> its name in the diagnostics counts, in code order.
STATUS_NAMES = {OPEN: 'open', IN_PROGRESS: 'in_progress', DONE: 'done'}
#: Where a task came from: the mission (file or random) or ``tasks/add`` at runtime.
SOURCES = ('mission', 'added')


@dataclass(frozen=True)
class Completion:
    """Task ``index`` was completed by ``agent`` at mission time ``at``."""

    index: int
    agent: str
    at: float


@dataclass(frozen=True)
class BoardChange:
    """What one call changed on a :class:`TaskBoard`.

    :ivar progressed: tasks whose done flag or dwell changed.
    :ivar completed: tasks newly done, with the agent that did them.
    :ivar status_changed: tasks whose status changed (empty: nothing to republish).
    """

    progressed: tuple[int, ...] = ()
    completed: tuple[Completion, ...] = ()
    status_changed: tuple[int, ...] = ()

    @property
    def changed(self) -> tuple[int, ...]:
        """Tasks whose record changed (the ones to persist), in index order."""
        return tuple(sorted(set(self.progressed) | set(self.status_changed)))

    def merged(self, later: 'BoardChange') -> 'BoardChange':
        """Return the change of this call followed by ``later``."""
        return BoardChange(
            tuple(sorted(set(self.progressed) | set(later.progressed))),
            self.completed + later.completed,
            tuple(sorted(set(self.status_changed) | set(later.status_changed))))


NO_CHANGE = BoardChange()


@dataclass(frozen=True)
class _Views:
    """Per-task arrays built from the records (rebuilt after any change)."""

    done: np.ndarray
    dwell: np.ndarray
    status: np.ndarray


def _read_only(values: np.ndarray) -> np.ndarray:
    values.setflags(write=False)
    return values


class TaskBoard:
    """The tasks of a mission with their progress, status and allocation.

    :param mission: the agents (their names say who completed a task, their order is the
        allocation's) and, unless ``records`` are given, the tasks.
    :param records: stored tasks (:meth:`task_server.store.MissionStore.tasks`), indexed
        ``0..m-1``; their specs replace the mission's and their progress is kept. The status is
        recomputed with no agent allocated (see :meth:`changed_since`).
    :raises ValueError: records not indexed ``0..m-1`` or of an unknown source;
        :class:`~mission_common.mission.MissionError` (a ValueError) for an invalid task.
    """

    def __init__(self, mission: Mission, records=None):
        if records is None:
            records = [TaskRecord(j, spec) for j, spec in enumerate(mission.tasks)]
        records = list(records)
        if [r.index for r in records] != list(range(len(records))):
            raise ValueError('task indices are not 0..m-1')
        for r in records:
            _check_source(r.source)
        self._records = records
        self._alloc = np.full(len(mission.agents), -1, dtype=np.int64)
        self._set_mission(mission.with_tasks(r.spec for r in records))
        self._refresh_status()

    # -- views -------------------------------------------------------------------------------

    def __len__(self) -> int:
        return len(self._records)

    @property
    def mission(self) -> Mission:
        """The mission with the board's current tasks."""
        return self._mission

    @property
    def tasks(self) -> tuple[TaskSpec, ...]:
        return self._mission.tasks

    @property
    def agent_names(self) -> tuple[str, ...]:
        return self._mission.agent_names

    @property
    def arrays(self) -> TaskArrays:
        """The tasks as arrays, for the cost model and :func:`update_progress`."""
        return self._arrays

    @property
    def done(self) -> np.ndarray:
        """Read-only ``(m,)`` bool: task done."""
        return self._views().done

    @property
    def dwell(self) -> np.ndarray:
        """Read-only ``(m,)``: seconds of dwell done per task (kept when the agent leaves)."""
        return self._views().dwell

    @property
    def status(self) -> np.ndarray:
        """Read-only ``(m,)`` uint8 status (:data:`STATUS_NAMES`)."""
        return self._views().status

    @property
    def allocation(self) -> np.ndarray:
        """Task per agent (-1 = none), as last set by :meth:`set_allocation`."""
        return self._alloc.copy()

    def record(self, index: int) -> TaskRecord:
        return self._records[index]

    def records(self, indices=None) -> list[TaskRecord]:
        """Return the records of ``indices`` (default: every task), for the store."""
        if indices is None:
            return list(self._records)
        return [self._records[int(j)] for j in indices]

    def changed_since(self, records) -> tuple[int, ...]:
        """Return the indices whose record differs from the one in ``records`` (e.g. stored)."""
        return tuple(r.index for r in records if self._records[r.index] != r)

    def counts(self) -> dict[str, int]:
        """Return the number of tasks, per status name, and added at runtime (diagnostics)."""
        status = self.status
        counts = {'tasks': len(self)}
        counts.update((name, int((status == code).sum())) for code, name in STATUS_NAMES.items())
        counts['tasks_added'] = sum(r.source == 'added' for r in self._records)
        return counts

    def costs(self, agent_xy, t: float, weights: CostWeights) -> np.ndarray:
        """Compute the agents x tasks cost matrix at mission time ``t``."""
        return cost_matrix(agent_xy, self._arrays, self.done, t=t, dwell_done=self.dwell,
                           coupling=self._coupling, weights=weights)

    # -- changes -----------------------------------------------------------------------------

    def add(self, spec: TaskSpec, source: str = 'added') -> int:
        """Append an open task; return its index."""
        _check_source(source)
        index = len(self._records)
        self._set_mission(self._mission.with_tasks(self._mission.tasks + (spec,)))
        self._records.append(TaskRecord(index, spec, source))
        self._refresh_status()
        return index

    def set_allocation(self, alloc) -> BoardChange:
        """Set the task of each agent (-1 = none, validated by the caller); refresh the status."""
        alloc = np.asarray(alloc, dtype=np.int64)
        if alloc.shape != self._alloc.shape:
            raise ValueError(f'{alloc.size} allocations for {len(self._alloc)} agents')
        self._alloc = alloc.copy()
        return BoardChange(status_changed=self._refresh_status())

    def advance(self, t: float, dt: float, agent_xy, alloc) -> BoardChange:
        """Credit dwell and completion for the interval ``dt`` ending at mission time ``t``.

        :param agent_xy: ``(n, 2)`` agent positions during the interval.
        :param alloc: the task each agent works at (-1 = none): the allocation, less the agents
            that may not be credited (e.g. without recent odometry).
        """
        alloc = np.asarray(alloc, dtype=np.int64)
        if not len(self) or not (alloc >= 0).any():
            return NO_CHANGE
        views = self._views()
        done, dwell, by = update_progress(np.asarray(agent_xy, dtype=float), alloc,
                                          self._arrays.xy, self._arrays, views.done,
                                          views.dwell, t, dt)
        progressed = np.flatnonzero((done != views.done) | (dwell != views.dwell))
        if not progressed.size:
            return NO_CHANGE
        completed = []
        for j in progressed:
            record = replace(self._records[j], dwell_done=float(dwell[j]))
            if done[j] and not views.done[j]:
                completion = Completion(int(j), self.agent_names[by[j]], float(t))
                completed.append(completion)
                record = replace(record, done=True, completed_at=completion.at,
                                 completed_by=completion.agent)
            self._records[j] = record
        self._views_cache = None
        return BoardChange(tuple(int(j) for j in progressed), tuple(completed),
                           self._refresh_status())

    # -- internals ---------------------------------------------------------------------------

    def _set_mission(self, mission: Mission) -> None:
        self._mission = mission
        self._arrays = mission.task_arrays()
        self._coupling = coupling_costs(mission)
        self._views_cache = None

    def _views(self) -> _Views:
        if self._views_cache is None:
            m = len(self._records)
            self._views_cache = _Views(
                done=_read_only(np.array([r.done for r in self._records], dtype=bool)
                                .reshape(m)),
                dwell=_read_only(np.array([r.dwell_done for r in self._records], dtype=float)
                                 .reshape(m)),
                status=_read_only(np.array([r.status for r in self._records], dtype=np.uint8)
                                  .reshape(m)))
        return self._views_cache

    def _refresh_status(self) -> tuple[int, ...]:
        """Recompute every task's status (the one place status rules live); return the changed."""
        views = self._views()
        status = task_status(views.done, self._alloc, views.dwell, len(self))
        changed = tuple(int(j) for j in np.flatnonzero(status != views.status))
        for j in changed:
            self._records[j] = replace(self._records[j], status=int(status[j]))
        if changed:
            self._views_cache = None
        return changed


def _check_source(source: str) -> None:
    if source not in SOURCES:
        raise ValueError(f'task source must be one of {SOURCES}, got {source!r}')
