"""Round-2 faults of ``bench/bench_faults.py``: what an adversary and a careless operator do.

Each scenario takes a ``tests/test_faults.py`` Stack (every node in its own process, watched by
the bench's probe node) and returns a :class:`~test_faults.FaultResult`; an AssertionError is a
fault not survived. ``notes`` say what happened, so a row measures a fault the stack does not
handle yet as well as one it does.

- :func:`duplicate_task_server`: a second task server on the same database mid-mission. It
  must refuse to start (the exclusive database lock); the first one carries the mission on.
- :func:`rogue_allocations`: another node named ``planner`` publishes ``[-1, -1]`` on
  ``allocations`` at 12 Hz for :data:`ROGUE_SECONDS`. Survived: a /diagnostics ERROR within
  :data:`DETECT_WITHIN` s, and the mission completes once the rogue is gone.
- :func:`host_partition`: ``tests/test_multihost.py``'s link-down case (an agent's host cut off
  mid-mission and back, network namespaces); needs root, :func:`host_partition_unavailable`.
- :func:`forged_operator_state`: a second publisher of a latched ``operator/state`` (robot1
  pinned to task 0, robot2 forbidden every task) for :data:`FORGE_SECONDS`. Survived: the
  planner's ERROR within :data:`DETECT_WITHIN` s, its state the task server's (no pin, nothing
  forbidden, nothing learned), and the mission completes.
- :func:`save_flood`: ``operator/save_policy`` at :data:`FLOOD_RATE` Hz for
  :data:`FLOOD_SECONDS`: nothing learned, so no file written; refusals counted.
- :func:`command_flood`: ``operator/priority`` at :data:`FLOOD_RATE` Hz for
  :data:`FLOOD_SECONDS` while an operator sends one command with ``mission-planner op``: its
  answer is what the server did (accepted, rejected, or ``refused: flood``), and the stored log
  of operator commands stays as small as the state.
- :func:`signals_at_start_up`: every node gets SIGINT, SIGTERM or SIGHUP while it starts (its
  handlers in, a random moment of the next :data:`START_SIGNAL_WITHIN` s); each exits 0 without
  a traceback, and a restart on the same database completes the mission.

The repeated-SIGINT scenario is ``tests/test_signals.py``'s :func:`~test_signals.repeated_sigint`.
"""

import io
from pathlib import Path
import signal
import subprocess
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import numpy as np
import pytest
from rclpy.node import Node
from std_msgs.msg import Empty, Float32MultiArray, Int32MultiArray, String

from mission_common import qos
from mission_common.operator_state import OperatorState, state_message
from mission_planner.cli.operator import send
from netns_hosts import netns_unavailable, Network, Processes
from ros_helpers import child_env, NODE_MODULES, spin_until, stop_processes
from task_server.store import MissionStore
from task_server.task_server_node import LOG_SLACK
import test_faults as faults
import test_multihost as multihost
from test_signals_at_startup import wait_for_handlers

#: Seconds the rogue publishes; and within which /diagnostics must show an ERROR.
ROGUE_SECONDS, DETECT_WITHIN = 10.0, 10.0
ROGUE_RATE = 12.0
#: Seconds a second task server is given to refuse before it counts as running.
REFUSE_WITHIN = 15.0
#: Seconds the forged operator state is published.
FORGE_SECONDS = 8.0
#: Messages a second and seconds of the save and command floods.
FLOOD_RATE, FLOOD_SECONDS = 50.0, 8.0
#: Seconds after its handlers are in within which a starting node gets its signal.
START_SIGNAL_WITHIN = 0.6


class DiagnosticsLevels:
    """The first time each /diagnostics status name reported ERROR (monotonic), from ``since``."""

    def __init__(self, node):
        self.since = time.monotonic()
        self.first_error = {}
        self.messages = {}
        self.sub = node.create_subscription(DiagnosticArray, '/diagnostics', self._on,
                                            qos.RELIABLE)

    def _on(self, msg):
        for status in msg.status:
            if status.level == DiagnosticStatus.ERROR and status.name not in self.first_error:
                self.first_error[status.name] = time.monotonic()
                self.messages[status.name] = status.message

    def errors_after(self, t):
        return {name: round(at - t, 2) for name, at in self.first_error.items() if at >= t}


def _lost(stack) -> int:
    try:
        return sum(not r.done for r in stack.records())
    except Exception:  # no database yet: nothing was stored, every task counts as lost
        return stack.n_tasks


def duplicate_task_server(stack) -> faults.FaultResult:
    """Start a second task server on the running mission's database; it must refuse."""
    stack.start_all()
    stack.wait_started()
    stack.extra_publishers = {'/tasks/status': 1}
    log = stack.workdir / 'task_server_duplicate.log'
    t0 = time.monotonic()
    with open(log, 'w') as out:
        second = subprocess.Popen(
            [sys.executable, '-m', NODE_MODULES['task_server'], '--ros-args',
             *stack.node_args('task_server')], env=child_env(), stdin=subprocess.DEVNULL,
            stdout=out, stderr=subprocess.STDOUT)
    try:
        spin_until(stack.executor, lambda: second.poll() is not None, REFUSE_WITHIN, 0.05)
        code = second.poll()
        refused = code is not None and code != 0
        lines = log.read_text(errors='replace').strip().splitlines()
        notes = {'second_exit': 'running' if code is None else code,
                 'second_said': (lines[-1][:100] if lines else '')}
        complete = True
        try:
            stack.wait_done()
        except AssertionError:
            complete = False
    finally:
        stop_processes([second])
    return faults.FaultResult('duplicate task server', complete, _lost(stack),
                              time.monotonic() - t0, notes, held=refused)


def rogue_allocations(stack) -> faults.FaultResult:
    """Run a rogue ``planner`` on ``allocations``; is it detected in time, is a task lost."""
    probe, executor = stack.probe, stack.executor
    levels = DiagnosticsLevels(probe)
    stack.start_all()
    stack.wait_started()
    stack.extra_publishers = {'/allocations': 1}
    rogue = Node('planner', context=probe.context)
    pub = rogue.create_publisher(Int32MultiArray, '/allocations', qos.LATCHED)
    timer = rogue.create_timer(1.0 / ROGUE_RATE,
                               lambda: pub.publish(Int32MultiArray(data=[-1, -1])))
    executor.add_node(rogue)
    t0 = time.monotonic()
    try:
        stack.wait(lambda: time.monotonic() - t0 >= ROGUE_SECONDS, ROGUE_SECONDS + 5.0,
                   'the rogue publishing')
    finally:
        rogue.destroy_timer(timer)
        executor.remove_node(rogue)
        rogue.destroy_node()
    t_gone = time.monotonic()
    errors = levels.errors_after(t0)
    detected = {name: dt for name, dt in errors.items() if dt <= DETECT_WITHIN}
    done_during = sum(r.done for r in stack.records())
    complete = True
    try:
        stack.wait_done()
    except AssertionError:
        complete = False
    probe.destroy_subscription(levels.sub)
    notes = {'error_after_s': detected or 'none',
             'said': '; '.join(levels.messages[n][:60] for n in detected),
             'done_while_rogue': done_during,
             'then_s': round(time.monotonic() - t_gone, 1)}
    return faults.FaultResult('rogue allocations', complete, _lost(stack),
                              time.monotonic() - t0, notes, held=bool(detected))


def _planner_values(stack) -> dict:
    return stack.planner_diag.last or {}


def _wait_done(stack) -> bool:
    try:
        stack.wait_done()
    except AssertionError:
        return False
    return True


def forged_operator_state(stack) -> faults.FaultResult:
    """Forge a latched operator/state while the mission runs: not believed, not learned."""
    probe, executor = stack.probe, stack.executor
    levels = DiagnosticsLevels(probe)
    stack.start_all()
    stack.wait_started()
    forged = OperatorState(len(faults.AGENTS))
    forged.pins = {0: 0}
    forged.forbidden = {(1, j) for j in range(stack.n_tasks)}
    spoofer = Node('spoofer', context=probe.context)
    spoofer.create_publisher(String, '/operator/state', qos.LATCHED).publish(
        String(data=state_message(forged, faults.AGENTS)))
    executor.add_node(spoofer)
    t0 = time.monotonic()
    try:
        stack.wait(lambda: time.monotonic() - t0 >= FORGE_SECONDS, FORGE_SECONDS + 5.0,
                   'the forged state standing')
        during = dict(_planner_values(stack))
    finally:
        executor.remove_node(spoofer)
        spoofer.destroy_node()
    errors = {n: dt for n, dt in levels.errors_after(t0).items() if dt <= DETECT_WITHIN
              and n.startswith('planner')}
    complete = _wait_done(stack)
    after = _planner_values(stack)
    probe.destroy_subscription(levels.sub)
    believed = bool(during.get('pins')) or during.get('guided_forbids', '0') != '0'
    notes = {'error_after_s': errors or 'none', 'pins_during': during.get('pins', '?'),
             'rejected': after.get('rejected/operator/state:foreign_publisher', '0'),
             'guided_forbids': after.get('guided_forbids', '?')}
    return faults.FaultResult('forged operator state', complete, _lost(stack),
                              time.monotonic() - t0, notes, held=bool(errors) and not believed)


def _flood(stack, publish, until) -> int:
    """Publish at FLOOD_RATE (spinning meanwhile) until ``until()``; return the count."""
    sent, t0 = 0, time.monotonic()
    while not until():
        publish()
        sent += 1
        due = t0 + sent / FLOOD_RATE
        while (left := due - time.monotonic()) > 0:
            stack.executor.spin_once(timeout_sec=left)
        stack.check_alive()
    return sent


def save_flood(stack) -> faults.FaultResult:
    """operator/save_policy at FLOOD_RATE Hz with nothing learned: no file, refusals counted."""
    out = stack.workdir / 'guided'
    stack.planner_args += ['-p', f'guided_policy_dir:={out}']
    stack.start_all()
    stack.wait_started()
    pub = stack.probe.create_publisher(Empty, '/operator/save_policy', qos.RELIABLE)
    t0 = time.monotonic()
    sent = _flood(stack, lambda: pub.publish(Empty()),
                  lambda: time.monotonic() - t0 >= FLOOD_SECONDS)
    stack.probe.destroy_publisher(pub)
    complete = _wait_done(stack)
    values = _planner_values(stack)
    files = sorted(p.name for p in out.glob('*.npz')) if out.is_dir() else []
    refused = int(values.get('guided_save_refusals', 0))
    floods = int(values.get('rejected/operator/save_policy:flood', 0))
    notes = {'sent': sent, 'files': len(files), 'refused_nothing_new': refused,
             'refused_flood': floods}
    return faults.FaultResult('save flood', complete, _lost(stack), time.monotonic() - t0,
                              notes, held=not files and refused + floods >= sent // 2)


def command_flood(stack) -> faults.FaultResult:
    """operator/priority at FLOOD_RATE Hz while an operator sends one command over the CLI."""
    stack.start_all()
    stack.wait_started()
    pub = stack.probe.create_publisher(Float32MultiArray, '/operator/priority', qos.RELIABLE)
    rng = np.random.default_rng(0)
    t0 = time.monotonic()
    half = FLOOD_SECONDS / 2
    sent = _flood(stack, lambda: pub.publish(Float32MultiArray(
        data=[0.0, float(rng.uniform(0.5, 2.0))])), lambda: time.monotonic() - t0 >= half)
    # The operator's command, in the middle of the flood (the CLI spins a context of its own).
    answer = io.StringIO()
    code = send('priority', ['1', '2.0'], 10.0, out=lambda line: print(line, file=answer))
    sent += _flood(stack, lambda: pub.publish(Float32MultiArray(
        data=[0.0, float(rng.uniform(0.5, 2.0))])), lambda: time.monotonic() - t0 >= 2 * half)
    stack.probe.destroy_publisher(pub)
    complete = _wait_done(stack)
    with MissionStore(stack.database) as store:
        logged = store.command_count()
    said = answer.getvalue().strip()
    # What the server did (accepted, rejected with its reason, refused as a flood), never
    # "did not report the command".
    reported = said.startswith(('accepted', 'rejected', 'refused: flood'))
    notes = {'sent': sent, 'operator_said': said[:40], 'exit': code, 'log_rows': logged}
    return faults.FaultResult('command flood', complete, _lost(stack), time.monotonic() - t0,
                              notes, held=reported and logged <= 2 * 2 + LOG_SLACK)


def signals_at_start_up(stack) -> faults.FaultResult:
    """Stop every node while it starts; all exit 0; a restart completes the mission."""
    # A seed of its own per run directory (``<row>_<k>``): other signals at other moments.
    rng = np.random.default_rng([ord(c) for c in stack.workdir.name])
    stack.start_all(together=True)
    t0 = time.monotonic()
    signals = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
    sent = {}
    for name, proc in list(stack.procs.items()):
        if wait_for_handlers(proc):
            time.sleep(float(rng.uniform(0.0, START_SIGNAL_WITHIN)))  # the moment, itself
            sent[name] = signals[int(rng.integers(3))]
            proc.send_signal(sent[name])
    procs = {name: stack.procs.pop(name) for name in list(stack.procs)}
    codes = {}
    for name, proc in procs.items():
        try:
            codes[name] = proc.wait(timeout=20.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            codes[name] = 'hung'
    tracebacks = [n for n in procs if 'Traceback' in Path(stack.logs[n][-1]).read_text(
        errors='replace')]
    clean = set(codes.values()) == {0} and not tracebacks and len(sent) == len(procs)
    stack.start_all()
    complete = _wait_done(stack)
    notes = {'signals': ' '.join(f'{n}:{s.name[3:]}' for n, s in sent.items()),
             'exits': ' '.join(f'{n}:{c}' for n, c in codes.items()),
             'tracebacks': ','.join(tracebacks) or 'none'}
    return faults.FaultResult('signals at start-up', complete, _lost(stack),
                              time.monotonic() - t0, notes, held=clean)


def host_partition_unavailable() -> str:
    """Why the host-partition row cannot run here ('' when it can)."""
    return netns_unavailable()


def host_partition(workdir, seed=0) -> faults.FaultResult:
    """Cut an agent host's link mid-mission, then restore it (``tests/test_multihost.py``).

    Its mission is a fixed one (``seed`` is unused); a failed check is an AssertionError.
    """
    network, procs, made = Network(), Processes(workdir), []

    def hosts(mission, **kwargs):
        made.append(multihost.MultiHostMission(network, procs, workdir, mission, **kwargs))
        return made[-1]

    t0 = time.monotonic()
    try:
        try:
            multihost.test_agent_host_link_down_then_back(hosts)
        except pytest.fail.Exception as exc:  # its waits time out with pytest.fail
            raise AssertionError(str(exc)) from None
        records, _ = made[0].records()
        return faults.FaultResult('host partition', made[0].done(),
                                  sum(not r.done for r in records), time.monotonic() - t0,
                                  {'completed_by': ' '.join(r.completed_by for r in records)})
    finally:
        try:
            procs.stop()
        finally:
            network.close()
