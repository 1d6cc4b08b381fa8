"""Every executable answers a bad command line with one line on stderr and exit code 2."""

from pathlib import Path
import subprocess
import sysconfig

import pytest

SCRIPTS = Path(sysconfig.get_path('scripts'))
NODES = ('task_server', 'agent', 'planner', 'mission')
BAD_LINES = {
    'missing params file': ['--ros-args', '--params-file', 'no/such/params.yaml'],
    'malformed -p': ['--ros-args', '-p', 'agents:=[a,'],
    'unknown option': ['--bogus'],
}


def run(exe, args):
    return subprocess.run([str(SCRIPTS / exe), *args], stdin=subprocess.DEVNULL,
                          capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize('exe', NODES)
@pytest.mark.parametrize('case', sorted(BAD_LINES))
def test_bad_command_line_is_one_line_and_exit_2(exe, case):
    proc = run(exe, BAD_LINES[case])
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2, proc.stderr
    assert len(lines) == 1 and lines[0].startswith(f'{exe}: '), proc.stderr
    assert 'Traceback' not in proc.stderr and not proc.stdout


def test_the_problem_is_named():
    assert 'params file' in run('task_server', BAD_LINES['missing params file']).stderr
    assert '--bogus' in run('planner', BAD_LINES['unknown option']).stderr


@pytest.mark.parametrize('exe', ('task_server', 'agent', 'planner'))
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
