# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The planner's and ``mission``'s executables: stop signals first, then the nodes.

See :mod:`mission_common.stop_signals`: a signal while rclpy, the policies and the nodes are
imported is recorded by the handlers installed here and stops the executable as soon as it can,
with its summary.
"""

from mission_common.stop_signals import run_main


def planner(args=None) -> int:
    """``planner``: :func:`mission_planner.node.planner_node.main` with the handlers in first."""
    return run_main('mission_planner.node.planner_node', args)


def mission(args=None) -> int:
    """``mission``: :func:`mission_planner.node.mission_main.main` with the handlers in first."""
    return run_main('mission_planner.node.mission_main', args)
