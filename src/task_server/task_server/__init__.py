# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Task server: the task board, its SQLite store and the task_server node."""
