# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Check package.xml (format 3 schema structure, dependencies) and setup.cfg."""

import pytest

from mission_common.package_checks import manifest_problems
from mission_common.testing import assert_package_check


@pytest.mark.linter
def test_package_xml():
    assert_package_check(manifest_problems, __file__)
