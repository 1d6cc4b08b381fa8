"""Test environment and shared ROS fixtures of the cross-package and end-to-end tests.

Both come from :mod:`mission_common.testing`, as in every package's ``test/conftest.py``: the
environment is set there, here at import time, before any test module imports rclpy or
matplotlib. The Makefile sets the same variables for `make test`; a ROS_DOMAIN_ID that is
already set is kept.
"""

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
