# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The agent's executable: stop signals first, then the node (mission_common.stop_signals)."""

import sys

from mission_common.stop_signals import run_main


def agent(args=None) -> int:
    """``agent``: :func:`agent_sim.agent_node.main` with the handlers in first."""
    return run_main('agent_sim.agent_node', args)


if __name__ == '__main__':
    sys.exit(agent())
