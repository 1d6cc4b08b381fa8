# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""RViz markers of a mission: tasks coloured by status, agents, allocation lines, the operator.

:func:`mission_markers` builds one ``visualization_msgs/MarkerArray`` from plain arrays, so the
planner node publishes it on ``mission/markers`` without touching message fields itself.
Namespaces (stable ids, so RViz updates markers in place):

- ``tasks``: a cylinder per task (id = task index), grey open, orange in progress, green done,
  dark red translucent cancelled, black when no agent can reach it on the map;
- ``task_labels``: the task index above it;
- ``agents``: a sphere per agent (id = agent index), in the agent's colour, grey when
  unavailable (stale odometry) or not seen yet;
- ``agent_labels``: the agent's name;
- ``allocations``: an arrow from each allocated agent to its task (deleted when unallocated);
- ``pins``: a thick solid line from each pinned agent to its pinned task (id = agent index),
  in the agent's colour, and ``pin_labels``: ``pinned`` at its middle;
- ``forbidden``: a red dashed line with a cross at its middle from the agent to the task of
  each forbidden pair (id = ``agent * tasks + task``).

The operator's markers come from the operator state the planner mirrors (``operator/state``);
only unfinished tasks are drawn, and every pair id is re-sent as DELETE when it no longer
applies, so a released pin or an allowed pair disappears from RViz.
"""

import math

from geometry_msgs.msg import Point
import numpy as np
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from mission_common.progress import CANCELLED, DONE, IN_PROGRESS

STATUS_COLOURS = {
    0: (0.6, 0.6, 0.6, 0.9),  # open
    IN_PROGRESS: (1.0, 0.6, 0.0, 0.9),
    DONE: (0.1, 0.8, 0.2, 0.9),
    CANCELLED: (0.45, 0.1, 0.1, 0.4),
}
AGENT_COLOURS = ((0.12, 0.47, 0.71), (0.84, 0.15, 0.16), (0.58, 0.40, 0.74),
                 (0.55, 0.34, 0.29), (0.09, 0.75, 0.81), (0.74, 0.74, 0.13))
UNAVAILABLE = (0.3, 0.3, 0.3, 0.6)
FORBIDDEN = (0.9, 0.1, 0.1, 0.9)
WHITE = (1.0, 1.0, 1.0, 1.0)
#: A task no agent can reach on the map (a closed room, a new obstacle): open, but black.
UNREACHABLE = (0.05, 0.05, 0.05, 0.9)
#: Dashes of a forbidden pair's line (drawn and blank parts alternate).
DASHES = 8


def _colour(rgba) -> ColorRGBA:
    r, g, b = rgba[:3]
    a = rgba[3] if len(rgba) > 3 else 1.0
    return ColorRGBA(r=float(r), g=float(g), b=float(b), a=float(a))


def _marker(ns, marker_id, kind, frame_id, stamp, scale) -> Marker:
    m = Marker()
    m.header.frame_id = frame_id
    m.header.stamp = stamp
    m.ns = ns
    m.id = int(marker_id)
    m.type = kind
    m.action = Marker.ADD
    m.pose.orientation.w = 1.0
    m.scale.x, m.scale.y, m.scale.z = (float(s) for s in scale)
    return m


def _place(m: Marker, x, y, z=0.0) -> Marker:
    m.pose.position.x, m.pose.position.y, m.pose.position.z = float(x), float(y), float(z)
    return m


def _point(xy, z) -> Point:
    return Point(x=float(xy[0]), y=float(xy[1]), z=float(z))


def _drawable(agent_xy, task_xy, status, i: int, j: int) -> bool:
    """Whether the pair ``(i, j)`` has both ends: agent seen, task known and not finished."""
    return (0 <= i < len(agent_xy) and 0 <= j < len(task_xy)
            and bool(np.isfinite(agent_xy[i]).all())
            and (j >= len(status) or int(status[j]) < DONE))


def dashed_segments(start, end, z: float, dashes: int = DASHES) -> list:
    """Return the points of a ``LINE_LIST``: ``dashes`` dashes from ``start`` to ``end``.

    Each dash is the first half of one of ``dashes`` equal parts; a cross of two strokes,
    a tenth of the line long, marks the middle.
    """
    a, b = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    points = []
    for k in range(dashes):
        points += [_point(a + (b - a) * (k / dashes), z),
                   _point(a + (b - a) * ((k + 0.5) / dashes), z)]
    mid, d = (a + b) / 2, (b - a) / 20
    normal = np.array([-d[1], d[0]])
    for sign in (1.0, -1.0):
        points += [_point(mid - d - sign * normal, z), _point(mid + d + sign * normal, z)]
    return points


def operator_markers(task_xy, status, agent_xy, operator, *, frame_id: str, stamp,
                     world_size: float = 4.0) -> list:
    """Return the markers of the operator's pins and forbidden pairs (module docstring).

    :param operator: an :class:`~mission_common.operator_state.OperatorState` (its ``pins``
        ``{agent: task}`` and ``forbidden`` ``{(agent, task)}``); None: nothing to draw, and
        nothing deleted. Every pair id gets ADD or DELETE, so stale markers go.
    """
    if operator is None:
        return []
    task_xy = np.asarray(task_xy, dtype=float).reshape(-1, 2)
    agent_xy = np.asarray(agent_xy, dtype=float).reshape(-1, 2)
    status = np.asarray(status).reshape(-1)
    n, m = len(agent_xy), len(task_xy)
    size = 0.04 * world_size
    out = []
    for i in range(n):
        line = _marker('pins', i, Marker.LINE_STRIP, frame_id, stamp, (size * 0.25, 0, 0))
        label = _marker('pin_labels', i, Marker.TEXT_VIEW_FACING, frame_id, stamp,
                        (0, 0, size * 0.8))
        j = operator.pins.get(i, -1)
        if _drawable(agent_xy, task_xy, status, i, j):
            line.points = [_point(agent_xy[i], size * 0.6), _point(task_xy[j], size * 0.6)]
            line.color = _colour(AGENT_COLOURS[i % len(AGENT_COLOURS)] + (1.0,))
            _place(label, *((agent_xy[i] + task_xy[j]) / 2), size * 1.1)
            label.text = 'pinned'
            label.color = _colour(WHITE)
        else:
            line.action = label.action = Marker.DELETE
        out += [line, label]
    for i in range(n):
        for j in range(m):
            cross = _marker('forbidden', i * m + j, Marker.LINE_LIST, frame_id, stamp,
                            (size * 0.12, 0, 0))
            if (i, j) in operator.forbidden and _drawable(agent_xy, task_xy, status, i, j):
                cross.points = dashed_segments(agent_xy[i], task_xy[j], size * 0.4)
                cross.color = _colour(FORBIDDEN)
            else:
                cross.action = Marker.DELETE
            out.append(cross)
    return out


def mission_markers(task_xy, status, agent_xy, alloc, agent_names, *, frame_id: str, stamp,
                    available=None, world_size: float = 4.0, operator=None,
                    routes=None, unreachable=(), task_names=()) -> MarkerArray:
    """Build the markers of one mission state.

    :param task_xy: ``(m, 2)`` task positions; :param status: ``(m,)`` 0 open, 1 in progress,
        2 done, 3 cancelled. :param agent_xy: ``(n, 2)`` agent positions (nan = not seen yet).
    :param alloc: ``(n,)`` task per agent, -1 none. :param available: ``(n,)`` bool.
    :param world_size: sets the marker sizes (a few percent of the world).
    :param operator: the operator's state, for :func:`operator_markers` (None: none drawn).
    :param routes: on a map, ``{agent index: (k, 2) waypoints}``: each allocated agent's planned
        path to its task (a line strip in ``paths``); None: no path markers.
    :param unreachable: open tasks no agent can reach on the map (drawn black, labelled so).
    :param task_names: the tasks' names (``tasks/names``): a label is ``3 north_west`` where the
        name is known, else ``task 3``.
    """
    task_xy = np.asarray(task_xy, dtype=float).reshape(-1, 2)
    agent_xy = np.asarray(agent_xy, dtype=float).reshape(-1, 2)
    status = np.asarray(status).reshape(-1)
    alloc = np.asarray(alloc).reshape(-1)
    n = len(agent_xy)
    available = np.ones(n, dtype=bool) if available is None else np.asarray(available, bool)
    size = 0.04 * world_size
    out = MarkerArray()
    for j, (x, y) in enumerate(task_xy):
        m = _place(_marker('tasks', j, Marker.CYLINDER, frame_id, stamp,
                           (size, size, size * 0.5)), x, y, size * 0.25)
        cut_off = j in unreachable
        m.color = _colour(UNREACHABLE if cut_off else STATUS_COLOURS.get(
            int(status[j]) if j < len(status) else 0, STATUS_COLOURS[0]))
        out.markers.append(m)
        label = _place(_marker('task_labels', j, Marker.TEXT_VIEW_FACING, frame_id, stamp,
                               (0, 0, size)), x, y, size * 1.2)
        label.text = (f'{j} {task_names[j]}' if j < len(task_names) else f'task {j}') + (
            ' (unreachable)' if cut_off else '')
        label.color = _colour(WHITE)
        out.markers.append(label)
    for i in range(n):
        x, y = agent_xy[i]
        seen = math.isfinite(x) and math.isfinite(y)
        rgb = AGENT_COLOURS[i % len(AGENT_COLOURS)] + (1.0,)
        m = _marker('agents', i, Marker.SPHERE, frame_id, stamp, (size, size, size))
        label = _marker('agent_labels', i, Marker.TEXT_VIEW_FACING, frame_id, stamp,
                        (0, 0, size))
        arrow = _marker('allocations', i, Marker.ARROW, frame_id, stamp,
                        (size * 0.15, size * 0.3, size * 0.3))
        if not seen:
            for hidden in (m, label, arrow):
                hidden.action = Marker.DELETE
                out.markers.append(hidden)
            continue
        _place(m, x, y, size * 0.5)
        m.color = _colour(rgb if available[i] else UNAVAILABLE)
        _place(label, x, y, size * 1.5)
        label.text = str(agent_names[i])
        label.color = _colour((1.0, 1.0, 1.0, 1.0))
        out.markers += [m, label]
        j = int(alloc[i]) if i < len(alloc) else -1
        if 0 <= j < len(task_xy):
            arrow.points = [Point(x=float(x), y=float(y), z=size * 0.5),
                            Point(x=float(task_xy[j, 0]), y=float(task_xy[j, 1]),
                                  z=size * 0.5)]
            arrow.color = _colour(rgb[:3] + (0.8,))
        else:
            arrow.action = Marker.DELETE
        out.markers.append(arrow)
    if routes is not None:
        out.markers += _path_markers(agent_xy, routes, frame_id, stamp, size)
    out.markers += operator_markers(task_xy, status, agent_xy, operator, frame_id=frame_id,
                                    stamp=stamp, world_size=world_size)
    return out


def _path_markers(agent_xy, routes, frame_id, stamp, size) -> list:
    """One line strip per agent along its planned path (deleted for an agent without one)."""
    out = []
    for i, (x, y) in enumerate(agent_xy):
        line = _marker('paths', i, Marker.LINE_STRIP, frame_id, stamp, (size * 0.1, 0, 0))
        route = routes.get(i)
        if route is None or not len(route) or not (math.isfinite(x) and math.isfinite(y)):
            line.action = Marker.DELETE
        else:
            line.points = [Point(x=float(px), y=float(py), z=size * 0.2)
                           for px, py in np.vstack([[x, y], route])]
            line.color = _colour(AGENT_COLOURS[i % len(AGENT_COLOURS)] + (0.6,))
        out.append(line)
    return out
