# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Learned multi-robot task allocation: encodings, simulator, Q-learning, policies, planner."""
