# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""What the CLI and the benchmarks run: evaluation, table3, scale, mismatch, plots."""
