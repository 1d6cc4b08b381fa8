"""Helpers for tests that talk to ROS nodes: :mod:`mission_common.testing`'s, by their old name.

Use with the fixtures of conftest.py; the package tests import :mod:`mission_common.testing`.
"""

from mission_common.testing import (
    child_env,
    NODE_MODULES,
    overrides,
    send_signals,
    send_until_counted,
    spin_for,
    spin_until,
    stop_processes,
    wait_for_message,
    wait_for_text,
)

__all__ = ['child_env', 'NODE_MODULES', 'overrides', 'send_signals', 'send_until_counted',
           'spin_for', 'spin_until', 'stop_processes', 'wait_for_message', 'wait_for_text']
