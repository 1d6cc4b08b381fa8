# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""``policy:=ortools`` through the planner node: decides with the extra, one line without it."""

import subprocess
import sys
import textwrap

import pytest

from mission_common.testing import child_env, spin_until
from mission_planner.peers import ortools_routing
from mission_planner.policy.protocol import DecidedBy
from planner_stack import stack_factory

stack = pytest.fixture(stack_factory, name='stack')


@pytest.mark.skipif(not ortools_routing.AVAILABLE, reason='ortools not installed')
def test_the_planner_decides_with_ortools_solving_beside_its_decisions(stack, executor):
    planner, fake = stack(policy='ortools')
    try:
        assert spin_until(executor, lambda: fake.last_alloc is not None
                          and max(fake.last_alloc) >= 0, 10.0), fake.allocs
        last = planner.core.last
        assert last.decided_by == DecidedBy.ORTOOLS
        # The live policy: a solve runs in a worker process, never in the decision.
        assert last.policy.name == 'ortools' and last.policy.asynchronous
    finally:
        stack.stop(planner)   # destroys the node: its worker process ends


BLOCKED_ORTOOLS = textwrap.dedent("""
    import importlib.abc, sys
    class Block(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name.split('.')[0] == 'ortools':
                raise ImportError('ortools is not installed here')
    sys.meta_path.insert(0, Block())
    from mission_planner.node.planner_node import main
    sys.exit(main(sys.argv[1:]))
""")


@pytest.mark.slow
def test_policy_ortools_without_the_package_is_one_line_and_exit_2():
    result = subprocess.run([sys.executable, '-c', BLOCKED_ORTOOLS, '--ros-args', '-p',
                             'policy:=ortools'], capture_output=True, text=True, timeout=60,
                            env=child_env())
    assert result.returncode == 2, result
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and 'pip install ortools' in lines[0], result.stderr
    assert 'Traceback' not in result.stderr + result.stdout
