# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Learning: encodings, action space, simulator, Q-learning, Q table, policy files, env."""
