# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

from setuptools import setup

setup()
