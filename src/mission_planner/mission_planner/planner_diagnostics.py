# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The planner's ``/diagnostics`` status (moved out of ``planner_node.py``, which shells it).

:func:`allocation_report` turns the core's state into the values, level and notes of the
planner's ``<name>: allocation`` status: the core's counters and stats, the policy, the event
decisions' latency, and WARN for a fallback deciding, an unavailable agent or a task predicted
to miss its deadline (:mod:`mission_planner.deadlines`); ERROR once the planner stopped.
"""

from diagnostic_msgs.msg import DiagnosticStatus

from mission_planner.policy_protocol import DecidedBy


def allocation_report(core, now: float, *, policy: str, decision_rate: float, event_latency,
                      failed: bool, deadlines=None, clock_s: float = 0.0) -> tuple:
    """Return ``(level, notes, values)`` of the planner's status at ``now``.

    :param core: the :class:`~mission_planner.planner_core.PlannerCore`.
    :param policy: what decides the current task count (the node's description).
    :param event_latency: seconds from input to allocations publish of recent event decisions.
    :param deadlines: a :class:`~mission_planner.deadlines.DeadlineMonitor` (None: none), with
        ``clock_s`` the ROS clock (s) for mission time.
    """
    stats = core.stats(now)
    m = core.n_tasks
    values = dict(stats)
    values['policy'] = policy
    values['policy_now'] = core.policy_label() if m is not None else ''
    values['decision_rate'] = decision_rate
    if event_latency:
        lat = sorted(event_latency)
        values['input_to_allocation_ms_median'] = f'{lat[len(lat) // 2] * 1e3:.3f}'
        values['input_to_allocation_ms_p99'] = f'{lat[int(0.99 * (len(lat) - 1))] * 1e3:.3f}'
        values['input_to_allocation_ms_max'] = f'{lat[-1] * 1e3:.3f}'
    level, notes = DiagnosticStatus.OK, []
    if failed:
        level, notes = DiagnosticStatus.ERROR, ['stopped: no usable policy']
    elif m is None:
        level, notes = DiagnosticStatus.WARN, ['waiting for tasks/poses, costs and status']
    else:
        label = core.policy_label()
        notes.append(f'{stats["tasks_done"]}/{m} tasks done, {label} deciding')
        if label in (DecidedBy.GREEDY_WATCHDOG, DecidedBy.GREEDY_NO_POLICY):
            level = DiagnosticStatus.WARN
        if stats['unavailable']:
            level = DiagnosticStatus.WARN
            notes.append(f'unavailable: {stats["unavailable"]}')
    if deadlines is not None and not failed:
        note = deadlines.report(core, now, clock_s, values)
        if note:
            level = max(level, DiagnosticStatus.WARN)
            notes.append(note)
    return level, notes, values
