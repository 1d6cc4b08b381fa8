# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Shared mission domain (pure) and node helpers, below every node package."""
