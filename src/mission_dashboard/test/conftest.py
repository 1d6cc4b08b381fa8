# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Run this package's tests in the stack's test environment, with its ROS fixtures."""

from mission_common.testing import *  # noqa: F401,F403 (the fixtures and the marker hook)
from mission_common.testing import set_test_environment

set_test_environment()
