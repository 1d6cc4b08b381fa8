# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""``mission -p dashboard:=true``: the operator's web dashboard in the one-process stack.

The ``dashboard`` parameter is declared on the mission's monitor node; when it is true the
dashboard node (``mission_dashboard``, an optional package with its web library) is imported,
made in the stack's context with the same ``--ros-args`` (``host``, ``port``, ``token``, ...)
and its URL printed.
"""

from rcl_interfaces.msg import ParameterDescriptor

from mission_common.node_main import empty_list_overrides

PARAMETER = 'dashboard'


def start_dashboard(monitor, context, argv, echo=None) -> list:
    """Return ``[the dashboard node]`` when ``monitor``'s ``dashboard`` parameter is true, else [].

    ``echo(line)`` prints the URL (default: print, flushed).

    :raises ValueError: the mission_dashboard package is not installed, or the dashboard cannot
        start (address in use, off loopback without a token: one line).
    """
    monitor.declare_parameter(PARAMETER, False, ParameterDescriptor(
        description="also serve the operator's web dashboard (mission_dashboard) in this "
                    'process', read_only=True))
    if not monitor.get_parameter(PARAMETER).value:
        return []
    try:
        # Here, not at the top: the dashboard and its web library are optional.
        from mission_dashboard.dashboard_node import Dashboard
    except ImportError as exc:
        raise ValueError(f'dashboard:=true needs the mission_dashboard package ({exc})') from None
    dashboard = Dashboard(context=context,
                          parameter_overrides=empty_list_overrides(argv, 'dashboard'))
    (echo or (lambda line: print(line, flush=True)))(f'dashboard: {dashboard.url}')
    return [dashboard]
