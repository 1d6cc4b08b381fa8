# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The planner's policies and startup errors, in process and as an executable.

Which policy decides which fleet shape is test_policy_resolution.py (no ROS); here the
node reports it, fails with one line, or decides greedy with ``fallback:=greedy``.
"""

from pathlib import Path
import subprocess
import sys

import numpy as np
import pytest

from mission_common.testing import child_env, spin_until
from mission_planner.learning.policy_file import DEFAULT_ENCODING, load_policy
from mission_planner.node.planner_node import main, Planner, PlannerStartupError
from mission_planner.policy.protocol import DecidedBy
from planner_helpers import AGENTS, TASKS
from planner_stack import overrides, policy_for_tests, stack_factory

# The fake stack and the 2 x 3 policy of planner_stack.py, as this module's fixtures.
stack = pytest.fixture(stack_factory, name='stack')
policy_path = pytest.fixture(policy_for_tests, scope='module', name='policy_path')


# -- policies and startup errors -------------------------------------------------------------

def test_policy_file_problems_are_one_line_startup_errors(ros_context, tmp_path, policy_path):
    missing = tmp_path / 'missing.npz'
    corrupt = tmp_path / 'corrupt.npz'
    corrupt.write_bytes(b'not a zip file at all')
    truncated = tmp_path / 'truncated.npz'
    truncated.write_bytes(Path(policy_path).read_bytes()[:200])
    cases = [(missing, 'no such policy file'), (corrupt, 'not an .npz archive'),
             (truncated, 'corrupt'),
             (policy_path, 'expected 3 agents')]
    for path, problem in cases:
        agents = ['a', 'b', 'c'] if path == policy_path else list(AGENTS)
        with pytest.raises(PlannerStartupError) as err:
            Planner(context=ros_context, parameter_overrides=overrides(
                policy='learned', policy_file=str(path), agents=agents))
        message = str(err.value)
        assert str(path) in message and problem in message and '\n' not in message
    with pytest.raises(PlannerStartupError, match='encoding'):
        Planner(context=ros_context, parameter_overrides=overrides(
            policy='learned', policy_file=str(policy_path),
            encoding='paper' if DEFAULT_ENCODING != 'paper' else 'order'))


def test_fallback_greedy_runs_greedy_and_says_so(stack, executor, tmp_path):
    planner, fake = stack(policy='learned', policy_file=str(tmp_path / 'missing.npz'),
                          fallback='greedy')
    assert spin_until(executor, lambda: fake.last_alloc == [0, 1], 3.0)
    assert spin_until(executor, lambda: fake.last_diag.get('decided_by'), 2.0)
    assert fake.last_diag['decided_by'] == DecidedBy.GREEDY_NO_POLICY
    assert 'missing.npz' in fake.last_diag['policy']
    assert fake.last_diag['_level'] == b'\x01'


def test_a_task_count_no_policy_covers_is_decided_by_the_fleet_layer(stack, executor,
                                                                policy_path):
    tasks = np.array([[0.5 + 0.4 * k, 2.0] for k in range(7)])
    planner, fake = stack(tasks=tasks, policy='learned')
    assert spin_until(executor, lambda: fake.last_diag.get('decided_by') == str(
        DecidedBy.FLEET_NO_POLICY), 3.0), fake.last_diag
    assert not planner.failed and fake.last_alloc is not None
    assert fake.last_diag['policy'].startswith('fleet (no Q-table policy covers 2 agents x 7')
    stack.stop(planner)
    stack.stop(fake)
    # A policy file for another task count: the message names the file.
    other, fake2 = stack(tasks=TASKS[:2], policy='learned', policy_file=str(policy_path))
    assert spin_until(executor, lambda: other.finished.done(), 3.0)
    assert str(policy_path) in other.failure and '2 tasks' in other.failure
    stack.stop(other)
    stack.stop(fake2)
    # With fallback:=greedy the same count is decided greedy.
    greedy, fake3 = stack(tasks=tasks, policy='learned', fallback='greedy')
    assert spin_until(executor, lambda: greedy.core.last is not None, 3.0)
    assert greedy.core.last.decided_by == DecidedBy.GREEDY_NO_POLICY and not greedy.failed


def test_the_learned_policy_decides_the_shipped_count(stack, executor, policy_path):
    planner, fake = stack(policy='learned', policy_file=str(policy_path))
    assert spin_until(executor, lambda: planner.core.last is not None, 3.0)
    assert planner.core.last.decided_by in ('learned', 'greedy:unvisited')
    assert planner.core.last.state_index >= 0
    policy = load_policy(policy_path)
    assert policy.n_tasks == 3


# -- the executable --------------------------------------------------------------------------

def run_planner(*args, timeout=60):
    return subprocess.run([sys.executable, '-m', 'mission_planner.node.planner_node', *args],
                          capture_output=True, text=True, timeout=timeout, env=child_env())


def test_main_help_needs_no_ros(capsys):
    assert main(['planner', '--help']) == 0
    out = capsys.readouterr().out
    assert 'decision_rate' in out and 'allocations' in out and '--executor' in out


@pytest.mark.slow
def test_startup_errors_are_one_line_without_traceback(tmp_path):
    missing = tmp_path / 'nope.npz'
    for args, needle in [(['-p', f'policy_file:={missing}'], str(missing)),
                         (['-p', 'decision_rate:=0.0'], 'decision_rate'),
                         (['-p', 'encoding:=nope'], 'unknown encoding')]:
        result = run_planner('--ros-args', *args)
        assert result.returncode == 2, result
        lines = [line for line in result.stderr.splitlines() if line.strip()]
        assert len(lines) == 1 and needle in lines[0], result.stderr
        assert 'Traceback' not in result.stderr + result.stdout
