# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""``tasks/windows`` <-> the mission's time windows and start, with validation.

``std_msgs/Float64MultiArray``: ``layout.data_offset`` 1, ``data[0]`` the **mission start**
(seconds on the task server's ROS clock: the time it started the mission, kept in its database,
so a restarted server publishes the same start), then ``[window_open, window_close]`` per task,
seconds from the mission start (``window_close`` inf = no deadline); ``layout.dim`` ``tasks``
(size m, stride 2m) and ``window`` (size 2, stride 2). A subscriber's mission time is its ROS
clock minus the start (one clock on one machine; NTP across machines, as for ``tf``).
Invalid input raises :class:`~mission_common.messages.RejectedInput` (``wrong_layout``,
``wrong_size``, ``non_finite_start``, ``implausible_start``, ``bad_window``): more than
:data:`MAX_TASKS` tasks is refused before the data is read, and a start more than
:data:`MAX_AHEAD_S` after the receiver's clock or :data:`MAX_AGE_S` before it (a start of 0
on a system clock: every task late) is not believed.
"""

import math

import numpy as np
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from mission_common.messages import RejectedInput

#: Most tasks a windows message may carry (the task server's ``max_tasks`` is far below).
MAX_TASKS = 10_000
#: Seconds the mission start may lie ahead of the receiver's clock (clocks a little apart).
MAX_AHEAD_S = 60.0
#: Seconds the mission start may lie before the receiver's clock (a mission of 30 days).
MAX_AGE_S = 30 * 86400.0


def windows_msg(start: float, window_open, window_close) -> Float64MultiArray:
    """Return the ``tasks/windows`` message of the mission started at ``start``."""
    window_open = np.asarray(window_open, dtype=float)
    window_close = np.asarray(window_close, dtype=float)
    m = len(window_open)
    msg = Float64MultiArray()
    msg.layout.data_offset = 1
    msg.layout.dim = [MultiArrayDimension(label='tasks', size=m, stride=2 * m),
                      MultiArrayDimension(label='window', size=2, stride=2)]
    msg.data = [float(start)] + np.stack([window_open, window_close], axis=1).ravel().tolist()
    return msg


def windows_from_msg(msg: Float64MultiArray, n_tasks=None, now=None) -> tuple:
    """Return ``(start, window_open (m,), window_close (m,))``; RejectedInput when invalid.

    :param now: the receiver's clock (s, the ROS clock), to check the start against.
    """
    dims = msg.layout.dim
    if (msg.layout.data_offset != 1 or len(dims) != 2 or dims[0].label != 'tasks'
            or dims[1].label != 'window' or dims[1].size != 2):
        raise RejectedInput('wrong_layout', 'expected data_offset 1, dims labelled tasks, '
                                            'window (size 2)')
    m = dims[0].size
    if m > MAX_TASKS or len(msg.data) > 1 + 2 * MAX_TASKS:
        raise RejectedInput('wrong_size', f'{len(msg.data)} values for {m} tasks: at most '
                                          f'{MAX_TASKS} tasks')
    if len(msg.data) != 1 + 2 * m:
        raise RejectedInput('wrong_size', f'{len(msg.data)} values for {m} tasks: expected '
                                          f'{1 + 2 * m} (the start, 2 per task)')
    if n_tasks is not None and m != n_tasks:
        raise RejectedInput('wrong_size', f'{m} tasks, expected {n_tasks}')
    data = np.asarray(msg.data, dtype=float)
    start = float(data[0])
    if not math.isfinite(start):
        raise RejectedInput('non_finite_start', f'mission start {start}')
    if now is not None and not now - MAX_AGE_S <= start <= now + MAX_AHEAD_S:
        raise RejectedInput('implausible_start', f'mission start {start:.1f} s, the clock says '
                                                 f'{now:.1f} s')
    windows = data[1:].reshape(m, 2)
    window_open, window_close = windows[:, 0].copy(), windows[:, 1].copy()
    bad = (~np.isfinite(window_open) | (window_open < 0) | np.isnan(window_close)
           | (window_close < window_open))
    if bad.any():
        j = int(np.flatnonzero(bad)[0])
        raise RejectedInput('bad_window', f'task {j}: [{window_open[j]}, {window_close[j]}]')
    return start, window_open, window_close
