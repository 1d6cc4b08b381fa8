# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The observer (Fig. 2): progress estimator, model correction, its store, deadlines."""
