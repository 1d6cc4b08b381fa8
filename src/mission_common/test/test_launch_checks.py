# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The launch file's check before it starts anything (no launch needed)."""

import ast
from pathlib import Path

import pytest

from mission_common.launch_checks import launch_flag, launch_problem, package_installed

LAUNCH = (Path(__file__).resolve().parents[2] / 'mission_planner' / 'launch'
          / 'mission.launch.py')


def install_marker(prefix: Path, package: str) -> None:
    index = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages'
    index.mkdir(parents=True, exist_ok=True)
    (index / package).write_text('')


def test_rviz_without_rviz2_is_one_line_saying_how_to_install_it(tmp_path):
    install_marker(tmp_path / 'ros', 'mission_planner')
    prefixes = [str(tmp_path / 'missing'), str(tmp_path / 'ros')]
    problem = launch_problem(True, prefixes)
    assert problem is not None and '\n' not in problem
    assert 'rviz2' in problem and 'apt install ros-jazzy-rviz2' in problem
    assert launch_problem(False, prefixes) is None


def test_rviz_with_rviz2_in_any_prefix_is_fine(tmp_path):
    install_marker(tmp_path / 'opt', 'rviz2')
    assert package_installed('rviz2', ['', str(tmp_path / 'ws'), str(tmp_path / 'opt')])
    assert launch_problem(True, [str(tmp_path / 'ws'), str(tmp_path / 'opt')]) is None
    assert not package_installed('rviz2', [])


def test_launch_flags():
    assert [launch_flag('rviz', v) for v in ('true', 'True', '1', 'false', '0', '')] == [
        True, True, True, False, False, False]
    with pytest.raises(ValueError, match='rviz:=maybe'):
        launch_flag('rviz', 'maybe')


def test_the_launch_file_checks_before_it_makes_any_action():
    """``_stack`` calls launch_problem (and raises on a problem) before it builds a Node."""
    tree = ast.parse(LAUNCH.read_text())
    stack = next(f for f in tree.body if isinstance(f, ast.FunctionDef) and f.name == '_stack')
    lines = {}
    for node in ast.walk(stack):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
            lines.setdefault(node.func.id, node.lineno)
        if isinstance(node, ast.Raise):
            lines.setdefault('raise', node.lineno)
    assert 'launch_problem' in lines and 'Node' in lines, sorted(lines)
    assert lines['launch_problem'] < lines['raise'] < lines['Node'], lines
