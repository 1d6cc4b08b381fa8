# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Task deadlines against the observer's forecast: which tasks will be late, and why.

The task server publishes the mission start and every task's time window on the latched
``tasks/windows`` (:mod:`mission_common.task_windows`); the planner keeps the last good one in a
:class:`DeadlineMonitor`. Mission time is the planner's ROS clock minus the mission start.
:meth:`DeadlineMonitor.check` asks the core for the live
:class:`~mission_planner.observer.correction.Forecast` (a task is not finished before its window
opens) and lists every open task whose **predicted completion** (mission time now + its
predicted time to completion) passes its deadline (``window_close``): :func:`late_tasks`. The
prediction counts dwell as 0 (the planner does not know it), so it errs early: a task listed is
late even if its dwell were nothing. The planner turns the list into a ``/diagnostics`` WARN
naming each task and into the ``late`` field of ``mission/explanation``
(:func:`with_late`). Pure: numpy only.
"""

from dataclasses import dataclass
import json
import math

import numpy as np


@dataclass(frozen=True)
class TaskWindows:
    """The mission's start and time windows, as ``tasks/windows`` carries them.

    :ivar start: the mission start, seconds on the task server's clock.
    :ivar window_open: ``(m,)`` seconds from the start; :ivar window_close: ``(m,)`` the
        deadlines (inf = none).
    """

    start: float
    window_open: np.ndarray
    window_close: np.ndarray

    @property
    def n_tasks(self) -> int:
        return len(self.window_open)

    @property
    def constrained(self) -> bool:
        """Whether any window matters (a deadline, or a window that opens after the start)."""
        return bool(np.isfinite(self.window_close).any() or (self.window_open > 0).any())


def late_tasks(task_eta, window_close, mission_now: float) -> list:
    """Return the tasks predicted to finish after their deadline, by task index.

    :param task_eta: ``(m,)`` predicted seconds from now until each task is done (nan: done
        already, or nobody can do it: never late by prediction).
    :returns: ``[{'task': j, 'predicted_s': ..., 'deadline_s': ...}]`` in mission time (s).
    """
    late = []
    for j, (eta, close) in enumerate(zip(np.asarray(task_eta, float).tolist(),
                                         np.asarray(window_close, float).tolist())):
        if math.isfinite(eta) and math.isfinite(close) and mission_now + eta > close:
            late.append({'task': j, 'predicted_s': round(mission_now + eta, 3),
                         'deadline_s': round(close, 3)})
    return late


def late_note(late) -> str:
    """Return the ``/diagnostics`` message part naming every late task."""
    return 'predicted late: ' + ', '.join(
        f"task {d['task']} done at {d['predicted_s']:.1f} s > deadline {d['deadline_s']:.1f} s"
        for d in late)


def with_late(explanation: str, late) -> str:
    """Return the ``mission/explanation`` JSON object ``explanation`` with its ``late`` field.

    Spliced into the compact JSON text (no parse of the rest; the object's other fields are
    :mod:`mission_planner.core.explanation`'s).
    """
    body = explanation.rstrip()
    if not body.endswith('}'):
        raise ValueError('an explanation is a JSON object')
    field = json.dumps(list(late), separators=(',', ':'))
    return f'{body[:-1]}{"," if body != "{}" else ""}"late":{field}}}'


class DeadlineMonitor:
    """The last good ``tasks/windows`` and the late tasks of the latest forecast.

    :ivar windows: the :class:`TaskWindows`, None until the first message.
    :ivar late: the late tasks of the last :meth:`check` (see :func:`late_tasks`).
    """

    def __init__(self):
        self.windows = None
        self.late = []
        #: The forecast of the last check that needed the windows (None: windows unneeded).
        self.forecast = None
        self._checked_at = None

    def set_windows(self, start: float, window_open, window_close) -> None:
        """Adopt a validated ``tasks/windows`` (the next check uses it)."""
        self.windows = TaskWindows(float(start), np.asarray(window_open, float),
                                   np.asarray(window_close, float))
        self._checked_at = None

    def mission_time(self, clock_s: float) -> float:
        """Seconds since the mission start at ``clock_s`` (the ROS clock; nan: no windows)."""
        return math.nan if self.windows is None else clock_s - self.windows.start

    def check(self, core, now: float, clock_s: float) -> list:
        """Update and return :attr:`late` from ``core``'s forecast at ``now`` (once per ``now``).

        :param core: the :class:`~mission_planner.core.planner_core.PlannerCore`.
        :param now: the core's clock; :param clock_s: the ROS clock (s), for mission time.
        """
        if self._checked_at == now:
            return self.late
        self._checked_at = now
        windows = self.windows
        self.late, self.forecast = [], None
        if windows is None or not windows.constrained or core.n_tasks != windows.n_tasks:
            return self.late
        mission_now = clock_s - windows.start
        self.forecast = core.forecast(now, ready_in=windows.window_open - mission_now)
        if self.forecast is not None:
            self.late = late_tasks(self.forecast.task_eta, windows.window_close, mission_now)
        return self.late

    def report(self, core, now: float, clock_s: float, values: dict) -> str:
        """Add the deadline values to ``values``; return the WARN note ('' when none is late).

        With windows that matter, the forecast values are the windows' (tasks wait for theirs).
        """
        late = self.check(core, now, clock_s)
        if self.forecast is not None:
            since = now - (now if core.first_decision_at is None else core.first_decision_at)
            values['predicted_remaining_s'] = f'{self.forecast.remaining:.2f}'
            values['predicted_completion_s'] = f'{since + self.forecast.remaining:.2f}'
        values['mission_time_s'] = f'{self.mission_time(clock_s):.2f}'
        values['late_tasks'] = ' '.join(str(d['task']) for d in late)
        return late_note(late) if late else ''
