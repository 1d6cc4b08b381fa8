# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The learned fleet layer: Q-guided plan edits over the best peer, its budget and training."""
