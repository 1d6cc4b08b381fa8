# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The mission as the dashboard shows it, assembled from what the stack's topics carry.

:class:`MissionView` keeps the latest value of every topic the page draws (task poses, names,
status and windows, allocations, each robot's pose and heading, the planner's explanation and
``/diagnostics``, the operator state, the map) as plain Python values, and turns them into one
JSON-able dict for the page (:meth:`MissionView.snapshot`). The node converts the messages
(and rejects malformed ones) before calling the setters; the view only keeps and combines. Its
setters and :meth:`snapshot` may be called from two threads (the ROS executor and the web
server's loop): every access holds one lock. Pure: standard library and numpy.
"""

from collections import deque
from contextlib import contextmanager
from dataclasses import dataclass
import json
import math
import threading

import numpy as np

#: Task status values (mission_common.progress).
OPEN, IN_PROGRESS, DONE, CANCELLED = 0, 1, 2, 3
#: Seconds of forecast history the trend is taken over.
TREND_WINDOW_S = 10.0
#: Diagnostic levels as the page names them (diagnostic_msgs/DiagnosticStatus).
LEVELS = {0: 'OK', 1: 'WARN', 2: 'ERROR', 3: 'STALE'}


@dataclass(frozen=True)
class GridImage:
    """An occupancy grid, reduced for the page: ``cells`` row-major from the origin.

    :ivar cells: ``width * height`` values, -1 unknown, else 0..100 occupied (as on ``map``).
    :ivar resolution: metres per (reduced) cell; :ivar origin_x, origin_y: the lower-left corner.
    """

    width: int
    height: int
    resolution: float
    origin_x: float
    origin_y: float
    cells: tuple

    def to_dict(self) -> dict:
        return {'width': self.width, 'height': self.height, 'resolution': self.resolution,
                'origin': [self.origin_x, self.origin_y], 'cells': list(self.cells)}


def reduce_grid(cells, max_side: int) -> tuple:
    """Return ``(grid, factor)``: ``cells`` ``(h, w)`` int8 pooled so no side passes ``max_side``.

    Each reduced cell is the most occupied of the ``factor x factor`` cells it covers (a wall
    stays visible), unknown (-1) only when all of them are unknown.
    """
    cells = np.asarray(cells, dtype=np.int16)
    h, w = cells.shape
    factor = max(1, math.ceil(max(h, w) / max_side))
    if factor == 1:
        return cells.astype(np.int8), 1
    rows, cols = math.ceil(h / factor), math.ceil(w / factor)
    padded = np.full((rows * factor, cols * factor), -1, dtype=np.int16)
    padded[:h, :w] = cells
    blocks = padded.reshape(rows, factor, cols, factor).max(axis=(1, 3))
    return blocks.astype(np.int8), factor


def _finite(value):
    """``value`` as a float, or None when it is missing, inf or nan (JSON has neither)."""
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def _index(value) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f'not an index: {value!r}')
    return value


def parse_explanation(text: str) -> dict:
    """Return the ``mission/explanation`` JSON reduced to what the page shows, checked.

    :raises ValueError: not JSON, or a field of the wrong type (the node rejects the message
        and keeps the last good explanation).
    """
    try:
        body = json.loads(text)
        agents = []
        for row in body.get('agents') or []:
            task, runner_up = row.get('task'), row.get('runner_up')
            agents.append({
                'agent': str(row['agent']),
                'task': -1 if task is None else _index(task),
                'cost': _finite(row.get('cost')),
                'runner_up': None if runner_up is None else _index(runner_up),
                'runner_up_cost': _finite(row.get('runner_up_cost')),
                'why': str(row.get('why', '')),
                'forbidden': [_index(j) for j in row.get('forbidden') or []]})
        plan = body.get('plan')
        routes = {} if plan is None else {str(a): [_index(j) for j in route]
                                          for a, route in plan.items()}
        late = [{'task': _index(row['task']), 'predicted_s': _finite(row.get('predicted_s')),
                 'deadline_s': _finite(row.get('deadline_s'))} for row in body.get('late') or []]
        return {'time': _finite(body.get('time')), 'trigger': str(body.get('trigger', '')),
                'decided_by': str(body.get('decided_by', '')),
                'policy': str(body.get('policy', '')),
                'score_kind': None if body.get('score_kind') is None else str(body['score_kind']),
                'agents': agents, 'plan': routes, 'late': late}
    except (AttributeError, KeyError, TypeError, ValueError) as exc:
        raise ValueError(f'malformed explanation: {exc}') from None


def _number(values: dict, key: str):
    try:
        return _finite(values[key])
    except (KeyError, TypeError, ValueError):
        return None


class MissionView:
    """The latest state of every topic the page draws, and the page's JSON of it.

    :param agents: the agent names, in ``allocations`` order.
    :param world_size: side (m) of the square world, drawn when no map has come.
    :param clock: seconds (monotonic), for the forecast's trend.
    """

    def __init__(self, agents, world_size: float, clock):
        self._lock = threading.Lock()
        self._clock = clock
        self.agents = tuple(agents)
        self.world_size = float(world_size)
        n = len(self.agents)
        self._poses = [None] * n
        self._task_xy = []
        self._task_names = []
        self._status = []
        self._alloc = [-1] * n
        self._deadlines = []
        self._explanation = None
        self._operator = None
        self._planner = None
        self._map = None
        self._map_version = 0
        self._forecasts = deque()
        self._dashboard = {}
        self.version = 0

    # -- setters (the node calls them with converted, validated data) ------------------------

    def _changed(self) -> None:
        self.version += 1

    @contextmanager
    def _changing(self):
        """Hold the lock for a change of the view; a new version once it is made."""
        with self._lock:
            yield
            self._changed()

    def set_agent_pose(self, i: int, x: float, y: float, yaw: float) -> None:
        with self._changing():
            self._poses[i] = (float(x), float(y), float(yaw))

    def set_task_poses(self, xy) -> None:
        """``xy``: ``(x, y)`` per task, task index = position."""
        with self._changing():
            self._task_xy = [(float(x), float(y)) for x, y in xy]

    def set_task_names(self, names) -> None:
        with self._changing():
            self._task_names = [str(name) for name in names]

    def set_status(self, status) -> None:
        with self._changing():
            self._status = [int(s) for s in status]

    def set_allocation(self, alloc) -> None:
        with self._changing():
            self._alloc = [int(j) for j in alloc]

    def set_deadlines(self, window_close) -> None:
        """Each task's deadline (s from the mission start; inf = none)."""
        with self._changing():
            self._deadlines = [_finite(c) for c in window_close]

    def set_explanation(self, explanation: dict) -> None:
        with self._changing():
            self._explanation = explanation

    def set_operator(self, state: dict) -> None:
        """``state``: the ``operator/state`` JSON (agents, cancelled, pins, ..., last)."""
        with self._changing():
            self._operator = state

    def set_planner_status(self, level: int, message: str, values: dict) -> None:
        """Keep the planner's ``/diagnostics`` status: level, message and its key-value pairs."""
        with self._changing():
            self._planner = (int(level), str(message), dict(values))
            completion = _number(values, 'predicted_completion_s')
            if completion is not None:
                now = self._clock()
                self._forecasts.append((now, completion))
                while self._forecasts and self._forecasts[0][0] < now - TREND_WINDOW_S:
                    self._forecasts.popleft()

    def set_map(self, grid: GridImage) -> None:
        with self._changing():
            self._map = grid
            self._map_version += 1

    def set_dashboard_counters(self, counters: dict) -> None:
        """Keep the dashboard's own counters (refused commands), shown on the page."""
        with self._lock:
            if counters != self._dashboard:
                self._dashboard = dict(counters)
                self._changed()

    # -- what commands are checked against -----------------------------------------------------

    @property
    def task_count(self) -> int:
        with self._lock:
            return len(self._task_xy)

    def bounds(self) -> tuple:
        """``(x0, y0, x1, y1)`` the page draws: the map's extent, else the world square."""
        with self._lock:
            return self._bounds()

    def _bounds(self) -> tuple:
        if self._map is None:
            return (0.0, 0.0, self.world_size, self.world_size)
        g = self._map
        return (g.origin_x, g.origin_y, g.origin_x + g.width * g.resolution,
                g.origin_y + g.height * g.resolution)

    def map_dict(self):
        """Return the reduced occupancy grid as the page draws it, or None."""
        with self._lock:
            return None if self._map is None else self._map.to_dict()

    # -- the page's JSON ---------------------------------------------------------------------

    def snapshot(self) -> dict:
        """Return the page's view of the mission (JSON-able; every number finite or None)."""
        with self._lock:
            return {
                'version': self.version,
                'bounds': list(self._bounds()),
                'map_version': self._map_version if self._map is not None else 0,
                'agents': self._agent_rows(),
                'tasks': self._task_rows(),
                'counts': self._counts(),
                'planner': self._planner_row(),
                'decision': self._decision_row(),
                'operator': self._operator_row(),
                'dashboard': dict(self._dashboard),
            }

    def _explained_agents(self) -> dict:
        if not self._explanation:
            return {}
        return {row.get('agent'): row for row in self._explanation.get('agents') or []
                if isinstance(row, dict)}

    def _routes(self) -> dict:
        plan = (self._explanation or {}).get('plan')
        return plan if isinstance(plan, dict) else {}

    def _pins(self) -> dict:
        pins = (self._operator or {}).get('pins') or []
        return {int(i): int(j) for i, j in pins}

    def _agent_rows(self) -> list:
        explained, routes, pins = self._explained_agents(), self._routes(), self._pins()
        values = self._planner[2] if self._planner else {}
        rows = []
        for i, name in enumerate(self.agents):
            pose = self._poses[i]
            why = explained.get(name) or {}
            route = [int(j) for j in routes.get(name) or [] if isinstance(j, int)]
            rows.append({
                'index': i, 'name': name,
                'x': pose[0] if pose else None, 'y': pose[1] if pose else None,
                'yaw': pose[2] if pose else None,
                'task': self._alloc[i] if i < len(self._alloc) else -1,
                'pinned': pins.get(i, -1),
                'route': route,
                'speed_factor': _number(values, f'speed_factor/{name}'),
                'why': {'task': why.get('task'), 'cost': _finite(why.get('cost')),
                        'runner_up': why.get('runner_up'),
                        'runner_up_cost': _finite(why.get('runner_up_cost')),
                        'why': str(why.get('why', '')), 'forbidden': list(why.get('forbidden')
                                                                          or [])},
            })
        return rows

    def _task_rows(self) -> list:
        operator = self._operator or {}
        pins = {j: i for i, j in self._pins().items()}
        priorities = {int(j): float(p) for j, p in operator.get('priorities') or []}
        forbidden = {}
        for i, j in operator.get('forbidden') or []:
            forbidden.setdefault(int(j), []).append(int(i))
        late = {int(row['task']): row for row in (self._explanation or {}).get('late') or []
                if isinstance(row, dict) and 'task' in row}
        doers = {j: i for i, j in enumerate(self._alloc) if j >= 0}
        rows = []
        for j, (x, y) in enumerate(self._task_xy):
            name = self._task_names[j] if j < len(self._task_names) else f'task {j}'
            warn = late.get(j)
            rows.append({
                'index': j, 'name': name, 'x': x, 'y': y,
                'status': self._status[j] if j < len(self._status) else OPEN,
                'agent': doers.get(j, -1), 'pinned_by': pins.get(j, -1),
                'priority': priorities.get(j, 1.0), 'forbidden_for': sorted(forbidden.get(j, [])),
                'deadline_s': self._deadlines[j] if j < len(self._deadlines) else None,
                'late': None if warn is None else {
                    'predicted_s': _finite(warn.get('predicted_s')),
                    'deadline_s': _finite(warn.get('deadline_s'))},
            })
        return rows

    def _counts(self) -> dict:
        status = self._status
        return {'tasks': len(self._task_xy), 'open': status.count(OPEN),
                'in_progress': status.count(IN_PROGRESS), 'done': status.count(DONE),
                'cancelled': status.count(CANCELLED)}

    def _planner_row(self) -> dict:
        if self._planner is None:
            return {'level': None, 'message': 'no planner diagnostics yet',
                    'predicted_completion_s': None, 'predicted_remaining_s': None,
                    'trend_s': None, 'policy': '', 'mission_time_s': None,
                    'decision_ms_p99': None}
        level, message, values = self._planner
        trend = None
        if len(self._forecasts) >= 2:
            trend = self._forecasts[-1][1] - self._forecasts[0][1]
        return {'level': LEVELS.get(level, str(level)), 'message': message,
                'predicted_completion_s': _number(values, 'predicted_completion_s'),
                'predicted_remaining_s': _number(values, 'predicted_remaining_s'),
                'trend_s': trend, 'policy': str(values.get('policy_now') or values.get('policy')
                                                  or ''),
                'mission_time_s': _number(values, 'mission_time_s'),
                'decision_ms_p99': _number(values, 'decision_ms_p99')}

    def _decision_row(self) -> dict:
        e = self._explanation or {}
        return {'decided_by': str(e.get('decided_by', '')), 'policy': str(e.get('policy', '')),
                'trigger': str(e.get('trigger', '')), 'time': _finite(e.get('time')),
                'score_kind': e.get('score_kind')}

    def _operator_row(self) -> dict:
        operator = self._operator or {}
        return {'last': operator.get('last'), 'pins': operator.get('pins') or [],
                'forbidden': operator.get('forbidden') or [],
                'cancelled': operator.get('cancelled') or []}
