"""Every executable answers a bad command line with one line on stderr and exit code 2.

The executables are the installed scripts, run with :func:`~mission_common.testing.child_env`:
they import the packages from where this test does (the source tree under ``make test``).
"""

from pathlib import Path
import subprocess
import sysconfig

import pytest

from mission_planner.node.mission_main import find_config
from ros_helpers import child_env

SCRIPTS = Path(sysconfig.get_path('scripts'))
NODES = ('task_server', 'agent', 'planner', 'mission', 'dashboard')
MISSION = str(find_config('mission.yaml'))
BAD_LINES = {
    'missing params file': ['--ros-args', '--params-file', 'no/such/params.yaml'],
    'malformed -p': ['--ros-args', '-p', 'agents:=[a,'],
    # `-p agents:=[a, b]` unquoted, as a shell splits it.
    'malformed -p, split by the shell': ['--ros-args', '-p', 'agents:=[a,', 'b]'],
    'unknown option': ['--bogus'],
    # The command line wins over an earlier params file, an empty list too.
    'empty agent list after a params file': ['--ros-args', '--params-file', MISSION,
                                             '-p', 'agents:=[]'],
}
#: What the one line must say, where the case decides it.
PROBLEMS = {'empty agent list after a params file': 'agents must not be empty'}
#: Where an agent runs: its namespace must be one of the agents; a dashboard on any free port.
NODE_ARGS = {'agent': ['-r', '__ns:=/robot1'], 'dashboard': ['-p', 'port:=0']}


def run(exe, args):
    if exe in NODE_ARGS and '--ros-args' in args:
        args = [*args, *NODE_ARGS[exe]]
    return subprocess.run([str(SCRIPTS / exe), *args], stdin=subprocess.DEVNULL,
                          capture_output=True, text=True, timeout=120, env=child_env())


@pytest.mark.parametrize('exe', NODES)
@pytest.mark.parametrize('case', sorted(BAD_LINES))
def test_bad_command_line_is_one_line_and_exit_2(exe, case):
    proc = run(exe, BAD_LINES[case])
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2, proc.stderr
    assert len(lines) == 1 and lines[0].startswith(f'{exe}: '), proc.stderr
    assert 'Traceback' not in proc.stderr and not proc.stdout
    assert PROBLEMS.get(case, '') in lines[0]


def test_the_problem_is_named():
    assert 'params file' in run('task_server', BAD_LINES['missing params file']).stderr
    assert '--bogus' in run('planner', BAD_LINES['unknown option']).stderr


def test_mission_without_tasks_is_one_line_and_exit_2():
    proc = run('mission', ['--png', '', '--ros-args', '-p', 'random_tasks:=0'])
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.strip() == ('mission: the mission has no tasks (random_tasks:=0): '
                                   'nothing to do'), proc.stderr
    assert not proc.stdout


@pytest.mark.parametrize('exe', ('task_server', 'agent', 'planner', 'dashboard'))
def test_help_marks_start_up_only_parameters_read_only(exe):
    proc = run(exe, ['--help'])
    assert proc.returncode == 0
    ro = [line for line in proc.stdout.splitlines() if 'read-only' in line]
    assert ro, proc.stdout
    if exe == 'planner':
        for name in ('agents', 'policy', 'policy_file', 'encoding', 'fallback', 'world_size',
                     'frame_id', 'odom_frame_id'):
            assert any(line.startswith(f'  {name} (') for line in ro), name
        assert not any(line.startswith('  decision_rate (') for line in ro)
