"""Test environment and shared ROS fixtures of the cross-package and end-to-end tests.

Both come from :mod:`mission_common.testing`, as in every package's ``test/conftest.py``: the
environment is set there, here at import time, before any test module imports rclpy or
matplotlib. The Makefile sets the same variables for `make test`; a ROS_DOMAIN_ID that is
already set is kept.
"""

from mission_common.testing import *  # noqa: F401,F403 (the fixtures and the marker hook)
from mission_common.testing import set_test_environment

set_test_environment()
