# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Run this package's tests in the stack's test environment, with its ROS fixtures."""

from mission_common.testing import (
    executor,
    make_node,
    pytest_configure,
    ros_context,
    set_test_environment,
    spawn,
)

__all__ = ['executor', 'make_node', 'pytest_configure', 'ros_context', 'spawn']

set_test_environment()
