# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The planner core (no ROS): snapshot, odometry, trigger, allocation, goals, pins, explanation."""
