# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Simulated agents: the agent node (motion is in mission_common.motion)."""
