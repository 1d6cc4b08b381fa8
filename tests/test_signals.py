"""SIGINT and SIGTERM, once or repeated, end every executable with exit code 0, no traceback.

Each node runs in its own process (``python -m <module>``, the source tree first on PYTHONPATH)
mid-mission, as under ``ros2 launch``; the one-process ``mission`` too. A process is up once the
probe sees what it publishes (or, for ``mission``, once it prints its first allocation); then it
gets the signal(s). Cases: SIGTERM; SIGINT twice in quick succession (a group SIGINT plus the
one ``ros2 launch`` forwards), then a restart of every node on the same database
(:func:`repeated_sigint`, also a row of ``bench/bench_faults.py``) with SIGINT inherited ignored
(``cmd &`` in a script: a handler must be installed explicitly), then one SIGINT; agents at
200 Hz odometry, stopped ten times, once or twice each. ``mission`` (SIGTERM, SIGINT twice,
SIGINT inherited ignored) also prints its summary when stopped, and a ``tasks/status`` from
outside (all done) does not end it: its verdict is the in-process task server's board.
"""

import os
import signal
import subprocess
import sys
import time

from nav_msgs.msg import Odometry
import pytest
from std_msgs.msg import UInt8MultiArray

from mission_common import messages, qos
from mission_common.node_main import empty_list_overrides, StopSignals
from ros_helpers import (
    child_env,
    NODE_MODULES,
    send_signals,
    spin_until,
    stop_processes,
    wait_for_message,
    wait_for_text,
)
import test_faults as faults
from test_faults import stack  # noqa: F401 (the fixture)

#: Seconds a signalled process may take to exit (teardown on a loaded 2-core machine).
EXIT_TIMEOUT = 10.0
MISSION_MODULE = 'mission_planner.node.mission_main'
#: Agents started together in one round of the 200 Hz case, and the rounds.
BATCH, ROUNDS = 5, 2


def ignore_sigint():
    """``preexec_fn`` of a child that inherits SIGINT ignored, as ``cmd &`` in a script does."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def exits(procs: dict, timeout_sec=EXIT_TIMEOUT) -> dict:
    """Wait for every process of ``procs`` (name -> Popen); return name -> exit code.

    A process still running after ``timeout_sec`` is killed and reported as ``'hung'``.
    """
    deadline = time.monotonic() + timeout_sec
    codes = {}
    for name, proc in procs.items():
        try:
            codes[name] = proc.wait(timeout=max(deadline - time.monotonic(), 0.1))
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)
            codes[name] = 'hung'
    return codes


def log_text(nodes, name) -> str:
    return nodes.logs[name][-1].read_text(errors='replace')


def stop_stack(nodes, signals) -> dict:
    """Send ``signals`` to every process of ``nodes``; return name -> exit code.

    ``nodes`` is a test_faults Stack; its processes are no longer in it afterwards. Also checks
    that every one exited 0 and none printed a traceback.
    """
    procs = {name: nodes.procs.pop(name) for name in list(nodes.procs)}
    send_signals(procs.values(), signals)
    codes = exits(procs)
    tracebacks = [name for name in procs if 'Traceback' in log_text(nodes, name)]
    assert set(codes.values()) == {0} and not tracebacks, (
        f'exit codes {codes}, tracebacks from {tracebacks}\n{nodes.log_tail(25)}')
    return codes


def repeated_sigint(nodes, restart_preexec_fn=None) -> faults.FaultResult:
    """SIGINT twice to every node mid-mission, then every node again on the same database.

    Every process exits 0 without a traceback; the restarted nodes complete the mission with the
    tasks done before the stop kept as they were (they still run afterwards).

    :param restart_preexec_fn: ``preexec_fn`` of the restarted processes.
    """
    nodes.start_all(together=True)
    nodes.wait_started()
    nodes.wait(lambda: faults.midway(nodes.status.last), faults.MISSION_TIMEOUT,
               'a task done and one open')
    t_stop = time.monotonic()
    stop_stack(nodes, (signal.SIGINT, signal.SIGINT))
    stopped_in = time.monotonic() - t_stop
    before = nodes.records()
    assert any(r.done for r in before) and not all(r.done for r in before), before
    nodes.start_all(restart_preexec_fn, together=True)
    nodes.wait_done()
    after = nodes.records()
    for b, a in zip(before, after):
        if b.done:
            assert (a.completed_at, a.completed_by) == (b.completed_at, b.completed_by), (b, a)
    return faults.FaultResult('repeated SIGINT + restart', nodes.done(),
                              sum(not r.done for r in after), time.monotonic() - t_stop,
                              {'all_exited_in_s': round(stopped_in, 2),
                               'done_at_stop': sum(r.done for r in before)})


# -- the mechanism ---------------------------------------------------------------------------

def test_a_signal_is_only_recorded_and_the_handlers_come_back():
    before = {signum: signal.getsignal(signum) for signum in StopSignals.SIGNALS}
    try:
        with StopSignals() as quiet:
            assert signal.getsignal(signal.SIGINT) == quiet._record
        assert not quiet.requested
        assert {s: signal.getsignal(s) for s in StopSignals.SIGNALS} == before
        with StopSignals() as stop:
            os.kill(os.getpid(), signal.SIGTERM)
            os.kill(os.getpid(), signal.SIGINT)
            # A Python handler runs between two bytecodes of the main thread: here, at once.
        assert stop.received == [signal.SIGTERM, signal.SIGINT] and stop.name == 'SIGTERM'
        # On the way out after a stop: further signals are ignored.
        assert signal.getsignal(signal.SIGINT) == signal.SIG_IGN
    finally:
        for signum, handler in before.items():
            signal.signal(signum, handler)


def test_empty_lists_on_the_command_line_become_unset_overrides():
    argv = ['mission', '--ros-args', '--params-file', 'm.yaml', '-p', 'agents:=[]',
            '--param', 'planner:pose_sources:=[ ]', '-p', 'seed:=1', '-p', 'tags:=[a]', '--',
            '-p', 'outside:=[]']
    assert [p.name for p in empty_list_overrides(argv, 'task_server')] == ['agents']
    planner = empty_list_overrides(argv, 'planner')
    assert [p.name for p in planner] == ['agents', 'pose_sources']
    assert all(p.type_.name == 'NOT_SET' for p in planner)
    assert empty_list_overrides(['agent', '-p', 'agents:=[]'], 'agent') == []


# -- the nodes -------------------------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.multiprocess
def test_every_node_stops_cleanly_on_sigterm_mid_mission(stack):  # noqa: F811 (the fixture)
    s = stack(planner_args=faults.PLANNER_ARGS)
    s.start_all(together=True)
    s.wait_started()
    stop_stack(s, (signal.SIGTERM,))


@pytest.mark.slow
@pytest.mark.multiprocess
def test_repeated_sigint_mid_mission_then_restart(stack):  # noqa: F811 (the fixture)
    s = stack(planner_args=faults.PLANNER_ARGS)
    result = repeated_sigint(s, restart_preexec_fn=ignore_sigint)
    assert result.complete and result.lost == 0
    # The restarted nodes inherited SIGINT ignored (``cmd &`` in a script): one SIGINT still
    # stops each of them cleanly.
    stop_stack(s, (signal.SIGINT,))


@pytest.mark.slow
@pytest.mark.multiprocess
def test_agents_at_200_hz_stop_cleanly_every_time(executor, make_node, tmp_path):
    """Ten agents publishing odometry at 200 Hz, each stopped while publishing."""
    probe = make_node('probe')
    names = [f'robot{k + 1}' for k in range(BATCH)]
    failures = []
    for round_ in range(ROUNDS):
        procs, logs = {}, {}
        try:
            for name in names:
                logs[name] = tmp_path / f'{name}.{round_}.log'
                with open(logs[name], 'w') as out:
                    procs[name] = subprocess.Popen(
                        [sys.executable, '-m', NODE_MODULES['agent'], '--ros-args',
                         '-r', f'__ns:=/{name}', '-p', f'agents:=[{",".join(names)}]',
                         '-p', 'odom_rate:=200.0'],
                        env=child_env(), stdin=subprocess.DEVNULL, stdout=out,
                        stderr=subprocess.STDOUT)
            for name in names:
                assert wait_for_message(executor, probe, Odometry, f'/{name}/odom', qos.SENSOR,
                                        timeout_sec=faults.START_TIMEOUT), f'no odom from {name}'
            # Half get one SIGINT, half two in quick succession.
            for k, name in enumerate(names):
                send_signals([procs[name]], (signal.SIGINT,) * (1 + (k + round_) % 2))
            codes = exits(procs)
        finally:
            stop_processes(procs.values())
        for name, code in codes.items():
            text = logs[name].read_text(errors='replace')
            if code != 0 or 'Traceback' in text:
                failures.append(f'{name} (round {round_}): exit {code}\n{text[-1500:]}')
    assert not failures, '\n'.join(failures)


# -- the one-process mission -----------------------------------------------------------------

class MissionProcess:
    """``mission`` in a child process, its stdout and stderr in files of ``workdir``."""

    #: Slow agents: the mission is still under way when the test stops it.
    ROS_ARGS = ('--ros-args', '-p', 'speed:=0.2', '-p', 'seed:=1')

    def __init__(self, workdir, preexec_fn=None):
        self.stdout, self.stderr = workdir / 'mission.out', workdir / 'mission.err'
        with open(self.stdout, 'w') as out, open(self.stderr, 'w') as err:
            self.proc = subprocess.Popen(
                [sys.executable, '-m', MISSION_MODULE, '--png', '', '--timeout', '60',
                 *self.ROS_ARGS], env=child_env(), stdin=subprocess.DEVNULL, stdout=out,
                stderr=err, preexec_fn=preexec_fn)

    def wait_for(self, text, timeout_sec=faults.START_TIMEOUT):
        assert wait_for_text(self.stdout, text, timeout_sec, self.proc), (
            f'no {text!r} from mission (exit {self.proc.poll()})\n{self.output()}')

    def output(self) -> str:
        return self.stdout.read_text() + self.stderr.read_text()

    def stop(self, signals) -> str:
        """Send ``signals``; check the exit (0, no traceback); return the standard output."""
        send_signals([self.proc], signals)
        code = exits({'mission': self.proc})['mission']
        assert code == 0 and 'Traceback' not in self.stderr.read_text(), (
            f'exit {code}\n{self.output()}')
        return self.stdout.read_text()


@pytest.fixture
def mission(tmp_path):
    """Return a factory of one :class:`MissionProcess`; it is stopped at teardown."""
    made = []

    def factory(**kwargs):
        made.append(MissionProcess(tmp_path, **kwargs))
        return made[-1]

    try:
        yield factory
    finally:
        stop_processes([m.proc for m in made])


@pytest.mark.slow
@pytest.mark.multiprocess
def test_mission_ignores_a_spoofed_status_and_prints_its_summary_on_sigterm(
        mission, executor, make_node):
    run = mission()
    run.wait_for('allocation:')
    spoofer = make_node('spoofer')
    pub = spoofer.create_publisher(UInt8MultiArray, '/tasks/status', qos.LATCHED)
    assert spin_until(executor, lambda: pub.get_subscription_count() >= 1,
                      faults.START_TIMEOUT), 'the planner never subscribed to tasks/status'
    pub.publish(messages.status_msg([faults.DONE] * 3))
    # The planner believed it (it drops every allocation); the runner's verdict must not.
    run.wait_for('robot1 -> none, robot2 -> none')
    with pytest.raises(subprocess.TimeoutExpired):
        run.proc.wait(timeout=1.0)
    out = run.stop((signal.SIGTERM,))
    assert 'mission complete' not in out, out
    summary = [line for line in out.splitlines() if line.startswith('mission stopped by SIGTERM')]
    assert summary and '/3 tasks done' in summary[0], out
    assert any(line.strip().startswith('robot1:') for line in out.splitlines()), out


@pytest.mark.slow
@pytest.mark.multiprocess
def test_mission_stops_on_two_quick_sigints(mission):
    run = mission()
    run.wait_for('allocation:')
    assert 'mission stopped by SIGINT' in run.stop((signal.SIGINT, signal.SIGINT))


@pytest.mark.slow
@pytest.mark.multiprocess
def test_mission_started_with_sigint_ignored_stops_on_sigint(mission):
    run = mission(preexec_fn=ignore_sigint)
    run.wait_for('allocation:')
    assert 'mission stopped by SIGINT' in run.stop((signal.SIGINT,))

