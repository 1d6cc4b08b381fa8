# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The operator's web dashboard: the live mission in a browser, the operator's commands."""
