# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The peer planners: route model, auction, local search, matching, exact, ortools."""
