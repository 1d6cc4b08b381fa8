"""``mission-planner op save-policy`` against a planner (and its task server) in other processes.

:func:`mission_planner.cli.operator.save_policy` makes its own context and spins it, so the
planner and the task server run as child processes; the test process is the operator.
"""

import hashlib
import subprocess
import sys

import pytest

from mission_common.mission import mission_from_dict, save_mission
from mission_common.testing import child_env, NODE_MODULES, stop_processes, wait_for_text
from mission_planner.cli.operator import save_policy, send
from mission_planner.learning.policy_file import read_meta, SHIPPED_DIR

#: Seconds the first command may wait for the children to start.
START_TIMEOUT = 30.0


def _digest():
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(SHIPPED_DIR.glob('*.npz'))}


@pytest.fixture
def stack(tmp_path):
    """Yield the guided policy directory of a running task server + planner (no agents).

    Once the planner has loaded the shipped 2x3 policy (its log says so).
    """
    mission = tmp_path / 'plain.yaml'
    save_mission(mission_from_dict({
        'world_size': 4.0,
        'agents': [{'name': 'robot1', 'x': 0.0, 'y': 0.0}, {'name': 'robot2', 'x': 4.0, 'y': 4.0}],
        'tasks': [{'x': 1.0, 'y': 1.0}, {'x': 3.0, 'y': 3.0}, {'x': 2.0, 'y': 0.5}]}), mission)
    out = tmp_path / 'guided'
    logs, procs = [], []
    for name, params in (('task_server', [f'mission_file:={mission}',
                                          f'database:={tmp_path / "mission.db"}']),
                         ('planner', [f'guided_policy_dir:={out}'])):
        logs.append((tmp_path / f'{name}.log').open('w'))
        args = [a for p in params for a in ('-p', p)]
        procs.append(subprocess.Popen(
            [sys.executable, '-m', NODE_MODULES[name], '--ros-args', *args], env=child_env(),
            stdin=subprocess.DEVNULL, stdout=logs[-1], stderr=subprocess.STDOUT))
    try:
        assert wait_for_text(tmp_path / 'planner.log', 'shipped policy order_2x3.npz',
                             START_TIMEOUT, procs[1]), (tmp_path / 'planner.log').read_text()
        yield out
    finally:
        stop_processes(procs)
        for log in logs:
            log.close()


@pytest.mark.slow
@pytest.mark.multiprocess
def test_save_policy_writes_new_versions_never_a_shipped_file(stack):
    shipped = _digest()
    lines = []
    # Nothing learned yet: nothing is written (a flood of requests fills no disk).
    assert save_policy(START_TIMEOUT, out=lines.append) == 1, lines
    assert lines == ['not saved: nothing to save: nothing learned since the last save']
    assert list(stack.glob('*.npz')) == []
    # An override teaches the planner; the next save is a new version that says so.
    assert send('assign', ['robot2', '2'], START_TIMEOUT, out=lines.append) == 0, lines
    lines.clear()
    assert save_policy(START_TIMEOUT, out=lines.append) == 0, lines
    first = stack / 'order_2x3.guided-1.npz'
    assert lines[-1] == f'saved: {first}', lines
    # Asked again at once, mostly within a second of that save: the planner refuses it as a
    # flood, and the command asks once more past the window instead of timing out; nothing
    # was learned since, so nothing is written.
    lines.clear()
    assert save_policy(START_TIMEOUT, out=lines.append) == 1, lines
    assert lines[-1] == 'not saved: nothing to save: nothing learned since the last save'
    assert read_meta(first)['guided']['overrides'] == 1
    assert sorted(p.name for p in stack.glob('*.npz')) == [first.name]
    assert _digest() == shipped


@pytest.mark.slow
@pytest.mark.multiprocess
def test_save_policy_without_a_planner_is_an_error_within_the_timeout():
    lines = []
    assert save_policy(0.5, out=lines.append) == 1
    assert lines == ['error: no planner reported guided learning on /diagnostics within 0.5 s']
