# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Check docstrings: ament_pep257, else ruff's pydocstyle rules of the stack."""

import pytest

from mission_common.package_checks import pep257_problems
from mission_common.testing import assert_package_check


@pytest.mark.linter
def test_pep257():
    assert_package_check(pep257_problems, __file__)
