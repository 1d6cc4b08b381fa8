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

The board also holds the operator's standing commands
(:class:`~mission_common.operator_state.OperatorState`): :meth:`TaskBoard.command` validates one
against the current status and applies it. A cancelled task has status
:data:`~mission_common.progress.CANCELLED`, earns no progress and counts as finished like a done
one; forbidden pairs cost ``inf`` and the operator's priorities replace the tasks' own in
:meth:`TaskBoard.costs`; a pin is released when its task finishes. A forbid that would leave an
unfinished task to no agent (the operator's forbids with the mission's coupling) is refused as
``forbidden_for_all``: the mission could never complete, and a cancel says what is meant.

Every change returns a :class:`BoardChange` naming the tasks to persist and whether the status
(and so the costs) or the operator state must be republished. Times are seconds since the
mission start.
"""

import bisect
from dataclasses import dataclass, replace
import math

import numpy as np

from mission_common.costs import cost_matrix, CostWeights, coupling_costs
from mission_common.mission import (
    Mission,
    mission_problems,
    task_problems,
    TaskArrays,
    TaskProblem,
    TaskSpec,
)
from mission_common.operator_state import Command, finished, OperatorState
from mission_common.path_costs import PathCosts
from mission_common.progress import (
    CANCELLED,
    DONE,
    IN_PROGRESS,
    OPEN,
    task_status,
    update_progress,
)
from task_server.store import TaskRecord

#: Status code -> its name in the diagnostics counts, in code order.
STATUS_NAMES = {OPEN: 'open', IN_PROGRESS: 'in_progress', DONE: 'done', CANCELLED: 'cancelled'}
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
    :ivar operator_changed: the operator state changed (a command, a pin released).
    """

    progressed: tuple[int, ...] = ()
    completed: tuple[Completion, ...] = ()
    status_changed: tuple[int, ...] = ()
    operator_changed: bool = False

    @property
    def changed(self) -> tuple[int, ...]:
        """Tasks whose record changed (the ones to persist), in index order."""
        return tuple(sorted(set(self.progressed) | set(self.status_changed)))

    def merged(self, later: 'BoardChange') -> 'BoardChange':
        """Return the change of this call followed by ``later``."""
        return BoardChange(
            tuple(sorted(set(self.progressed) | set(later.progressed))),
            self.completed + later.completed,
            tuple(sorted(set(self.status_changed) | set(later.status_changed))),
            self.operator_changed or later.operator_changed)


NO_CHANGE = BoardChange()


@dataclass(frozen=True)
class _Views:
    """Per-task arrays built from the records (rebuilt after any change)."""

    done: np.ndarray
    dwell: np.ndarray
    status: np.ndarray


@dataclass(frozen=True)
class _CostInputs:
    """The task arrays and coupling with the operator's priorities and forbidden pairs."""

    arrays: TaskArrays
    coupling: np.ndarray


def _read_only(values: np.ndarray) -> np.ndarray:
    values.setflags(write=False)
    return values


class TaskBoard:
    """The tasks of a mission with their progress, status and allocation.

    :param mission: the agents (their names say who completed a task, their order is the
        allocation's) and, unless ``records`` are given, the tasks.
    :param records: stored tasks (:meth:`task_server.store.MissionStore.tasks`), indexed
        ``0..m-1``; their specs replace the mission's and their progress is kept. The status is
        recomputed with no agent allocated and no task cancelled until the stored commands are
        replayed (:meth:`replay`, then :meth:`changed_since`).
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
        self._operator = OperatorState(len(mission.agents), mission.agent_names)
        self._paths = PathCosts.open_world()
        self._unreachable = np.zeros(0, dtype=bool)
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
    def task_names(self) -> tuple[str, ...]:
        """Every task's name, in task order (what ``tasks/names`` publishes)."""
        return tuple(k.name for k in self._mission.tasks)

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
    def finished(self) -> np.ndarray:
        """``(m,)`` bool: task done or cancelled (nobody works on it any more)."""
        return finished(self.status)

    @property
    def complete(self) -> bool:
        """Whether the mission is complete: it has tasks and every one is done or cancelled.

        A task no agent can reach on the map (:meth:`update_reachability`) is left out.
        """
        return bool(len(self)) and bool((self.finished | self.unreachable).all())

    @property
    def unreachable(self) -> np.ndarray:
        """``(m,)`` bool: open tasks no agent can reach on the map (reported, not done)."""
        out = np.zeros(len(self), dtype=bool)
        out[:self._unreachable.size] = self._unreachable[:len(self)]
        return out & ~self.finished

    @property
    def paths(self) -> PathCosts:
        """The cost source: path lengths on the map, or straight lines without one."""
        return self._paths

    @property
    def operator(self) -> OperatorState:
        """The operator's standing commands (to read: change them with :meth:`command`)."""
        return self._operator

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

    def problems(self) -> tuple[TaskProblem, ...]:
        """Return the tasks the fleet cannot do or that name an agent it lacks (to report).

        See :func:`~mission_common.mission.mission_problems`; on a map also ``in_obstacle``
        (the task's map cell is occupied or unknown).
        """
        problems = mission_problems(self._mission)
        if not self._paths.on_map:
            return problems
        grid = self._paths.grid
        return problems + tuple(TaskProblem(j, k.name, 'in_obstacle', grid.blocked_at(k.x, k.y))
                                for j, k in enumerate(self._mission.tasks)
                                if grid.blocked_at(k.x, k.y))

    def refusal(self, spec: TaskSpec, max_tasks: int,
                agent_xy=None) -> tuple[str, str] | None:
        """Return ``(reason, detail)`` why :meth:`add` must not take ``spec``, or None.

        Reasons (diagnostics counter names): ``too_many_tasks`` (the board holds ``max_tasks``),
        then the first of :func:`~mission_common.mission.task_problems` (outside the world
        within the task's radius, infeasible for this fleet, an unknown agent named), then on a
        map ``in_obstacle`` (the pose's map cell is occupied or unknown: the cell is named) and
        ``unreachable`` (no agent at ``agent_xy`` has a path to it).
        """
        if len(self) >= max_tasks:
            return 'too_many_tasks', f'{len(self)} tasks, max_tasks is {max_tasks}'
        problems = task_problems(spec, self._mission.agents, self._mission.bounds)
        if problems:
            return problems[0]
        if self._paths.on_map:
            blocked = self._paths.grid.blocked_at(spec.x, spec.y)
            if blocked:
                return 'in_obstacle', blocked
            if agent_xy is not None and not self._paths.reachable(agent_xy,
                                                                  [[spec.x, spec.y]]).any():
                return 'unreachable', (f'no agent has a path to ({spec.x:.6g}, {spec.y:.6g}) '
                                       'on the map')
        return None

    def set_paths(self, paths: PathCosts, bounds=None) -> None:
        """Use ``paths`` as the cost source (a new map); ``bounds`` the map's world rectangle."""
        self._paths = paths
        if bounds is not None:
            self._set_mission(replace(self._mission, world_bounds=tuple(bounds)))

    def update_reachability(self, agent_xy) -> tuple[int, ...]:
        """Mark the open tasks no agent at ``agent_xy`` can reach; return the newly unreachable.

        Off the map every task is reachable.
        """
        before = self.unreachable
        if self._paths.on_map and len(self):
            self._unreachable = ~self._paths.reachable(agent_xy, self._arrays.xy).any(axis=0)
        else:
            self._unreachable = np.zeros(len(self), dtype=bool)
        return tuple(int(j) for j in np.flatnonzero(self.unreachable & ~before))

    def costs(self, agent_xy, t: float, weights: CostWeights) -> np.ndarray:
        """Compute the agents x tasks cost matrix at mission time ``t``.

        The core cost model with the operator's commands: 0 for a finished (done or cancelled)
        task, ``inf`` for a forbidden pair, each task's cost divided by its priority (the
        operator's where given, else the task's own).
        """
        inputs = self._cost_inputs()
        agent_xy = np.asarray(agent_xy, dtype=float)
        lengths = (self._paths.lengths(agent_xy, inputs.arrays.xy) if self._paths.on_map
                   else None)
        return cost_matrix(agent_xy, inputs.arrays, self.finished, t=t, dwell_done=self.dwell,
                           coupling=inputs.coupling, weights=weights, lengths=lengths)

    # -- changes -----------------------------------------------------------------------------

    def add(self, spec: TaskSpec, source: str = 'added') -> int:
        """Append an open task; return its index."""
        _check_source(source)
        index = len(self._records)
        self._set_mission(self._mission.with_tasks(self._mission.tasks + (spec,)))
        self._records.append(TaskRecord(index, spec, source))
        self._refresh_status()
        return index

    def command(self, cmd: Command) -> tuple[tuple[str, str] | None, BoardChange]:
        """Apply the operator's ``cmd`` if it is valid now.

        :returns: ``(refusal, change)``: ``(reason, detail)`` from
            :meth:`~mission_common.operator_state.OperatorState.refusal` and no change, or
            None and the change (a cancelled task's status).
        """
        refusal = (self._operator.refusal(cmd, self.status, self.task_names)
                   or self._last_agent_refusal(cmd))
        if refusal is not None:
            return refusal, NO_CHANGE
        self._operator.apply(cmd, self.status)
        self._cost_cache = None
        return None, BoardChange(status_changed=self._refresh_status(), operator_changed=True)

    def _last_agent_refusal(self, cmd: Command) -> tuple[str, str] | None:
        """Refuse a forbid that leaves an unfinished task no allowed agent.

        Such a task would never be done and the mission never complete: the operator cancels
        it instead.
        """
        if cmd.kind != 'forbid' or self.finished[cmd.task]:
            return None
        allowed = np.isfinite(self._cost_inputs().coupling[:, cmd.task])
        allowed[cmd.agent] = False
        if allowed.any():
            return None
        return 'forbidden_for_all', (
            f'forbidding task {cmd.task} to agent {cmd.agent} leaves no agent allowed it: '
            f'cancel the task instead, or allow another agent first')

    def replay(self, entries) -> list[tuple[float, Command, str]]:
        """Re-apply stored accepted commands, once, on a new board (after a restart).

        Each command is validated against the status at its time: a task counts as done from
        its ``completed_at`` on (as it was when the command was accepted), and pins of tasks
        finished by then are released first.

        :param entries: ``(mission time, Command)`` in the order they were accepted
            (:meth:`task_server.store.MissionStore.commands`).
        :returns: the entries that no longer apply, with the reason (to log).
        """
        done_at = np.array([r.completed_at if r.done and r.completed_at is not None
                            else math.inf for r in self._records], dtype=float)
        # The status changes only when a completion time passes or a task is cancelled: built
        # again only then (a long log replays in linear time).
        completions = sorted(done_at[np.isfinite(done_at)].tolist())
        skipped, status, key = [], None, None
        for at, cmd in entries:
            now = (bisect.bisect_right(completions, at), len(self._operator.cancelled))
            if now != key:
                key = now
                status = np.where(done_at <= at, DONE, OPEN).astype(np.uint8)
                status[[j for j in self._operator.cancelled if j < len(status)]] = CANCELLED
                self._operator.release_finished(status)
            reason = self._operator.apply(cmd, status, self.task_names)
            if reason is not None:
                skipped.append((float(at), cmd, reason))
        self._cost_cache = None
        self._refresh_status()
        self._operator.release_finished(self.status)
        return skipped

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
        # A cancelled task is worked on like a done one: not at all.
        blocked = views.done | (views.status == CANCELLED)
        done, dwell, by = update_progress(np.asarray(agent_xy, dtype=float), alloc,
                                          self._arrays.xy, self._arrays, blocked,
                                          views.dwell, t, dt)
        newly = done & ~blocked
        progressed = np.flatnonzero(newly | (dwell != views.dwell))
        if not progressed.size:
            return NO_CHANGE
        completed = []
        pins = dict(self._operator.pins)
        for j in progressed:
            record = replace(self._records[j], dwell_done=float(dwell[j]))
            if newly[j]:
                completion = Completion(int(j), self.agent_names[by[j]], float(t))
                completed.append(completion)
                record = replace(record, done=True, completed_at=completion.at,
                                 completed_by=completion.agent)
                self._operator.release_task(int(j))
            self._records[j] = record
        self._views_cache = None
        return BoardChange(tuple(int(j) for j in progressed), tuple(completed),
                           self._refresh_status(), self._operator.pins != pins)

    # -- internals ---------------------------------------------------------------------------

    def _set_mission(self, mission: Mission) -> None:
        self._mission = mission
        self._arrays = mission.task_arrays()
        self._coupling = coupling_costs(mission)
        self._views_cache = None
        self._cost_cache = None

    def _cost_inputs(self) -> _CostInputs:
        if self._cost_cache is None:
            m = len(self._records)
            arrays = replace(self._arrays,
                             priority=self._operator.priority(self._arrays.priority))
            self._cost_cache = _CostInputs(arrays, self._coupling + self._operator.coupling(m))
        return self._cost_cache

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
        cancelled = np.zeros(len(self), dtype=bool)
        cancelled[[j for j in self._operator.cancelled if j < len(self)]] = True
        status = task_status(views.done, self._alloc, views.dwell, len(self), cancelled)
        changed = tuple(int(j) for j in np.flatnonzero(status != views.status))
        for j in changed:
            self._records[j] = replace(self._records[j], status=int(status[j]))
        if changed:
            self._views_cache = None
        return changed


def _check_source(source: str) -> None:
    if source not in SOURCES:
        raise ValueError(f'task source must be one of {SOURCES}, got {source!r}')
