# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Check every .py file starts with a copyright line and the SPDX id of package.xml."""

import pytest

from mission_common.package_checks import copyright_problems
from mission_common.testing import assert_package_check


@pytest.mark.linter
def test_copyright():
    assert_package_check(copyright_problems, __file__)
