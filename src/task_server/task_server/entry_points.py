# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The task server's executable: stop signals first, then the node (see stop_signals)."""

import sys

from mission_common.stop_signals import run_main


def task_server(args=None) -> int:
    """``task_server``: :func:`task_server.task_server_node.main` with the handlers in first."""
    return run_main('task_server.task_server_node', args)


if __name__ == '__main__':
    sys.exit(task_server())
