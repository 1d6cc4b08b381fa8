"""``mission-planner op`` against a task server in another process.

:func:`mission_planner.cli.operator.send` makes its own context and spins it, so the task server
runs as a child process; the test process is the operator.
"""

import json
import signal
import subprocess
import sys

import pytest

from mission_common.mission import mission_from_dict, save_mission
from mission_common.testing import child_env, NODE_MODULES, stop_processes
from mission_planner.cli.operator import main, send

#: Seconds the first command may wait for the child to start and publish its state.
START_TIMEOUT = 30.0


def start_task_server(tmp_path, *ros_args):
    """Start a task server process on a two-agent, three-task mission; return it and its log."""
    mission = tmp_path / 'plain.yaml'
    save_mission(mission_from_dict({
        'world_size': 4.0,
        'agents': [{'name': 'robot1', 'x': 0.0, 'y': 0.0}, {'name': 'robot2', 'x': 4.0, 'y': 4.0}],
        'tasks': [{'name': 'dock', 'x': 1.0, 'y': 1.0}, {'name': 'gate', 'x': 3.0, 'y': 3.0},
                  {'x': 2.0, 'y': 0.5}]}), mission)
    db = tmp_path / 'mission.db'
    log = (tmp_path / 'task_server.log').open('w')
    proc = subprocess.Popen(
        [sys.executable, '-m', NODE_MODULES['task_server'], '--ros-args', '-p',
         f'mission_file:={mission}', '-p', f'database:={db}', *ros_args],
        env=child_env(), stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT)
    return proc, log


@pytest.fixture
def task_server(tmp_path):
    """Yield a task server process on a two-agent, three-task mission."""
    proc, log = start_task_server(tmp_path)
    try:
        yield proc
    finally:
        stop_processes([proc])
        log.close()


def run(command, *args, timeout=5.0, as_json=False):
    """Return ``(exit code, printed lines)`` of one ``send``."""
    lines = []
    code = send(command, list(args), timeout, out=lines.append, as_json=as_json)
    return code, lines


@pytest.mark.slow
@pytest.mark.multiprocess
def test_op_commands_are_accepted_rejected_and_reported(task_server, capsys):
    code, lines = run('state', timeout=START_TIMEOUT, as_json=True)
    assert code == 0, lines
    state = json.loads('\n'.join(lines))
    assert state['agents'] == ['robot1', 'robot2'] and state['last'] is None
    assert [t['name'] for t in state['tasks']] == ['dock', 'gate', 'task2']

    # What the server applied, by name; tasks by name or index.
    assert run('cancel', 'gate') == (0, ['accepted: cancel task 1 (gate)'])
    assert run('assign', 'robot1', '2') == (0, ['accepted: assign robot1 to task 2 (task2)'])
    assert run('forbid', '1', 'dock') == (0, ['accepted: forbid robot2 task 0 (dock)'])
    assert run('priority', 'dock', '4') == (0, ['accepted: priority of task 0 (dock) = 4'])
    assert run('cancel', '1') == (1, ['rejected: task 1 (gate) is cancelled'])
    assert run('assign', 'robot2', '0') == (1, ['rejected: robot2 is forbidden task 0 (dock)'])
    assert run('release', 'robot2') == (1, ['rejected: robot2 has no pin'])
    assert run('assign', 'robot3', '0') == (
        1, ["error: unknown agent 'robot3' (agents: robot1, robot2)"])
    # Indices are checked before they are packed: 2^32 + 1 would wrap to task 1 in an Int32.
    assert run('cancel', '4294967297') == (
        1, ['error: task 4294967297 is out of range: the mission has 3 tasks, 0..2'])
    assert run('forbid', '2', '0') == (
        1, ['error: agent 2 is out of range: the mission has 2 agents, 0..1'])
    assert run('cancel', 'nowhere') == (
        1, ["error: unknown task 'nowhere' (tasks: dock, gate, task2)"])

    code, lines = run('state', as_json=True)
    assert code == 0
    state = json.loads('\n'.join(lines))
    assert (state['cancelled'], state['pins'], state['forbidden'], state['priorities']) == (
        [1], [[0, 2]], [[1, 0]], [[0, 4.0]])
    assert state['last'] == {'seq': 7, 'accepted': False,
                             'reason': 'robot2 has no pin',
                             'command': {'kind': 'assign', 'agent': 1, 'task': -1,
                                         'value': 1.0}}
    assert [t['status'] for t in state['tasks']] == ['open', 'cancelled', 'open']
    code, lines = run('state')
    assert code == 0 and lines == [
        'agents: robot1, robot2', 'tasks:',
        '    0  dock   open         -',
        '    1  gate   cancelled    -',
        '    2  task2  open         -',
        'pins: robot1 -> task 2 (task2)',
        'forbidden: robot2 x task 0 (dock)',
        'priorities: task 0 (dock) = 4',
        'last: #7 release robot2: rejected (robot2 has no pin)'], lines
    # The command line: its own parser, the same send.
    assert main(['release', 'robot1', '--timeout', '5']) == 0
    assert capsys.readouterr().out == 'accepted: release robot1\n'
    assert task_server.poll() is None


@pytest.mark.slow
@pytest.mark.multiprocess
def test_a_command_refused_as_a_flood_says_so(tmp_path):
    # One command every 20 s per topic: the second one at once is a flood, whoever sent the
    # first.
    proc, log = start_task_server(tmp_path, '-p', 'max_command_rate:=0.05')
    try:
        assert run('state', timeout=START_TIMEOUT)[0] == 0
        assert run('forbid', 'robot2', '1') == (0, ['accepted: forbid robot2 task 1 (gate)'])
        code, lines = run('forbid', 'robot2', '0')
        assert code == 1 and lines[0].startswith('refused: flood'), lines
        assert 'operator/forbid' in lines[0]
        state = json.loads('\n'.join(run('state', as_json=True)[1]))
        assert state['forbidden'] == [[1, 1]] and state['floods'] == 1
    finally:
        stop_processes([proc])
        log.close()


def test_no_task_server_is_an_error_within_the_timeout():
    assert run('cancel', '1', timeout=0.5) == (
        1, ['error: no task server answered on operator/state within 0.5 s'])


@pytest.mark.slow
@pytest.mark.multiprocess
def test_the_state_the_cli_sees_survives_a_task_server_sigkill(task_server, tmp_path):
    assert run('state', timeout=START_TIMEOUT)[0] == 0
    for command in (('cancel', '1'), ('forbid', 'robot2', '0'), ('assign', 'robot1', '2'),
                    ('priority', '0', '2.5')):
        assert run(*command)[0] == 0, command
    before = json.loads('\n'.join(run('state', as_json=True)[1]))
    task_server.send_signal(signal.SIGKILL)
    assert task_server.wait(timeout=10) == -signal.SIGKILL
    # The same command line: the same mission file and database.
    with (tmp_path / 'task_server.restarted.log').open('w') as log:
        restarted = subprocess.Popen(task_server.args, env=child_env(), stdin=subprocess.DEVNULL,
                                     stdout=log, stderr=subprocess.STDOUT)
    try:
        code, lines = run('state', timeout=START_TIMEOUT, as_json=True)
        assert code == 0, lines
        after = json.loads('\n'.join(lines))
        keys = ('cancelled', 'pins', 'forbidden', 'priorities')
        assert [after[k] for k in keys] == [before[k] for k in keys] == [
            [1], [[0, 2]], [[1, 0]], [[0, 2.5]]]
        # Validated against the replayed state: still cancelled, still forbidden.
        assert run('cancel', '1') == (1, ['rejected: task 1 (gate) is cancelled'])
        assert run('assign', 'robot2', '0') == (1, ['rejected: robot2 is forbidden task 0 (dock)'])
    finally:
        stop_processes([restarted])
