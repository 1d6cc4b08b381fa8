# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The human-guided reward: what the planner learns from the operator."""
