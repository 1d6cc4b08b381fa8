# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The ROS side: the planner node, its parameters and graph checks, markers, the runner."""
