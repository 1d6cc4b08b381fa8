# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""RViz markers of a mission: tasks coloured by status, agents, allocation lines.

:func:`mission_markers` builds one ``visualization_msgs/MarkerArray`` from plain arrays, so the
planner node publishes it on ``mission/markers`` without touching message fields itself.
Namespaces (stable ids, so RViz updates markers in place):

- ``tasks``: a cylinder per task (id = task index), grey open, orange in progress, green done;
- ``task_labels``: the task index above it;
- ``agents``: a sphere per agent (id = agent index), in the agent's colour, grey when
  unavailable (stale odometry) or not seen yet;
- ``agent_labels``: the agent's name;
- ``allocations``: an arrow from each allocated agent to its task (deleted when unallocated).
"""

import math

from geometry_msgs.msg import Point
import numpy as np
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from mission_common.progress import DONE, IN_PROGRESS

STATUS_COLOURS = {
    0: (0.6, 0.6, 0.6, 0.9),  # open
    IN_PROGRESS: (1.0, 0.6, 0.0, 0.9),
    DONE: (0.1, 0.8, 0.2, 0.9),
}
AGENT_COLOURS = ((0.12, 0.47, 0.71), (0.84, 0.15, 0.16), (0.58, 0.40, 0.74),
                 (0.55, 0.34, 0.29), (0.09, 0.75, 0.81), (0.74, 0.74, 0.13))
UNAVAILABLE = (0.3, 0.3, 0.3, 0.6)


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


def mission_markers(task_xy, status, agent_xy, alloc, agent_names, *, frame_id: str, stamp,
                    available=None, world_size: float = 4.0) -> MarkerArray:
    """Build the markers of one mission state.

    :param task_xy: ``(m, 2)`` task positions; :param status: ``(m,)`` 0 open, 1 in progress,
        2 done. :param agent_xy: ``(n, 2)`` agent positions (nan = not seen yet).
    :param alloc: ``(n,)`` task per agent, -1 none. :param available: ``(n,)`` bool.
    :param world_size: sets the marker sizes (a few percent of the world).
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
        m.color = _colour(STATUS_COLOURS.get(int(status[j]) if j < len(status) else 0,
                                             STATUS_COLOURS[0]))
        out.markers.append(m)
        label = _place(_marker('task_labels', j, Marker.TEXT_VIEW_FACING, frame_id, stamp,
                               (0, 0, size)), x, y, size * 1.2)
        label.text = f'task {j}'
        label.color = _colour((1.0, 1.0, 1.0, 1.0))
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
    return out
