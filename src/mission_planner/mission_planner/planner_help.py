# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The planner executable's ``--help``: its summary, its topics and its own option.

Moved out of ``planner_node.py`` (which keeps the node): :func:`describe` builds the text from
:class:`~mission_planner.planner_params.PlannerParams` and the topic constants,
:func:`add_options` adds ``--executor``.
"""

from mission_common.node_main import EXECUTORS, help_text
from mission_common.topics import (
    ALLOCATIONS,
    AMCL_POSE,
    DIAGNOSTICS,
    EXPLANATION,
    GOAL_POSE,
    MARKERS,
    ODOM,
    OPERATOR_STATE,
    SAVE_POLICY,
    TASK_COSTS,
    TASK_POSES,
    TASK_STATUS,
    TASK_WINDOWS,
)
from mission_planner.planner_params import PlannerParams

PUBLISHES = (ALLOCATIONS, GOAL_POSE, EXPLANATION, MARKERS, DIAGNOSTICS)
SUBSCRIBES = (TASK_POSES, TASK_COSTS, TASK_STATUS, TASK_WINDOWS, OPERATOR_STATE, SAVE_POLICY,
              ODOM, AMCL_POSE)
SUMMARY = """
Planner: allocates tasks to agents with the learned policy (or a peer planner) from
the task server's latched topics, the operator's state and the agents' odometry."""
EXECUTOR_OPTION = (f'--executor {{{",".join(EXECUTORS)}}}',
                   'rclpy executor (default events: lowest latency)')


def describe(prog: str) -> str:
    """Return the ``--help`` text of the planner."""
    return help_text(prog, SUMMARY, PlannerParams, publishes=PUBLISHES, subscribes=SUBSCRIBES,
                     options=(EXECUTOR_OPTION,))


def add_options(parser) -> None:
    """Add the planner's own option: ``--executor`` (the EventsExecutor by default)."""
    parser.add_argument('--executor', choices=EXECUTORS, default='events')
