# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The agent's executable: stop signals first, then the node (see mission_common.stop_signals).

A signal while rclpy and the node are imported is recorded by the handlers installed here and
stops the executable as soon as it can, with its summary.
"""

import sys

from mission_common.stop_signals import StopSignals


def agent(args=None) -> int:
    """``agent``: :func:`agent_sim.agent_node.main` with the handlers in first."""
    with StopSignals() as stop:
        # Deferred on purpose: the handlers must be in before this import (rclpy, the node).
        from agent_sim.agent_node import main

        return main(args, stop=stop)


if __name__ == '__main__':
    sys.exit(agent())
