"""A stop signal at any moment of start-up: exit 0 with the summary, never lost, no traceback.

Each executable (the installed scripts, importing the packages from where this test does, as
in test_command_line.py) gets SIGINT, SIGTERM or SIGHUP while it starts: once its handlers are
in (the process catches SIGTERM and SIGHUP: ``SigCgt`` in ``/proc/<pid>/status``; before that
the interpreter itself is starting, twice with the ROS wheels' bootstrapper), at once or a
moment later, while it imports rclpy and builds its nodes. It must exit 0 with its summary
line (``stopped by <signal>``) and no traceback, also with SIGINT inherited ignored (``cmd &``
in a script), where a lost signal would let it run on.
"""

from pathlib import Path
import signal
import subprocess
import sysconfig
import time

import pytest

from ros_helpers import child_env, stop_processes

SCRIPTS = Path(sysconfig.get_path('scripts'))
#: Seconds an executable may take to get its handlers in, and to exit after the signal.
HANDLERS_TIMEOUT, EXIT_TIMEOUT = 20.0, 20.0
#: Seconds after the handlers are in when the signal comes: during the imports, later.
DELAYS = (0.0, 0.25)
ARGS = {'task_server': ['--ros-args', '-p', 'database:=mission.db'],
        'agent': ['--ros-args', '-r', '__ns:=/robot1'],
        'planner': [],
        'mission': ['--png', '', '--timeout', '60', '--ros-args', '-p', 'speed:=0.2']}
#: The summary line each executable prints when a signal stops it.
SUMMARY = {'task_server': 'task_server: stopped by {}', 'agent': 'agent: stopped by {}',
           'planner': 'planner: stopped by {}', 'mission': 'mission stopped by {}'}


def caught(pid: int) -> set:
    """Return the signals the process ``pid`` has a handler for (none once it is gone)."""
    try:
        text = Path(f'/proc/{pid}/status').read_text()
    except OSError:
        return set()
    mask = int(next(line.split()[1] for line in text.splitlines()
                    if line.startswith('SigCgt:')), 16)
    return {s for s in signal.Signals if mask >> (s - 1) & 1}


def wait_for_handlers(proc, timeout_sec=HANDLERS_TIMEOUT) -> bool:
    """Poll until ``proc`` catches SIGTERM and SIGHUP (its stop handlers are installed)."""
    deadline = time.monotonic() + timeout_sec
    while time.monotonic() < deadline and proc.poll() is None:
        if {signal.SIGTERM, signal.SIGHUP} <= caught(proc.pid):
            return True
        time.sleep(0.002)   # polling /proc, not waiting for a message
    return False


def ignore_sigint():
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@pytest.mark.slow
@pytest.mark.multiprocess
@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM, signal.SIGHUP],
                         ids=lambda s: s.name)
@pytest.mark.parametrize('exe', sorted(ARGS))
def test_a_signal_during_start_up_stops_it_with_its_summary(exe, signum, tmp_path):
    failures = []
    for k, delay in enumerate(DELAYS):
        out, err = tmp_path / f'{k}.out', tmp_path / f'{k}.err'
        with open(out, 'w') as stdout, open(err, 'w') as stderr:
            proc = subprocess.Popen([str(SCRIPTS / exe), *ARGS[exe]], cwd=tmp_path,
                                    env=child_env(), stdin=subprocess.DEVNULL, stdout=stdout,
                                    stderr=stderr, preexec_fn=ignore_sigint if k else None)
        try:
            assert wait_for_handlers(proc), f'{exe}: no handlers (exit {proc.poll()})'
            time.sleep(delay)   # the moment of start-up the signal comes at, itself
            proc.send_signal(signum)
            code = proc.wait(timeout=EXIT_TIMEOUT)
        except subprocess.TimeoutExpired:
            code = 'hung'
        finally:
            stop_processes([proc], signum=signal.SIGKILL)
        text = out.read_text() + err.read_text()
        if (code != 0 or 'Traceback' in text
                or SUMMARY[exe].format(signum.name) not in out.read_text()):
            failures.append(f'{signum.name} {delay} s after the handlers: exit {code}\n'
                            f'{text[-1500:]}')
    assert not failures, '\n'.join(failures)
