# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The one decision interface, its inputs and trace, and the greedy and learned policies."""
