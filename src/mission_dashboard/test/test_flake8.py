# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Check code style: ament_flake8, else ruff with the stack's rules (lint/ruff.toml)."""

import pytest

from mission_common.package_checks import flake8_problems
from mission_common.testing import assert_package_check


@pytest.mark.linter
def test_flake8():
    assert_package_check(flake8_problems, __file__)
