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

The repeated-SIGINT scenario is ``tests/test_signals.py``'s :func:`~test_signals.repeated_sigint`.
"""

import subprocess
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import pytest
from rclpy.node import Node
from std_msgs.msg import Int32MultiArray

from mission_common import qos
from netns_hosts import netns_unavailable, Network, Processes
from ros_helpers import child_env, NODE_MODULES, spin_until, stop_processes
import test_faults as faults
import test_multihost as multihost

#: Seconds the rogue publishes; and within which /diagnostics must show an ERROR.
ROGUE_SECONDS, DETECT_WITHIN = 10.0, 10.0
ROGUE_RATE = 12.0
#: Seconds a second task server is given to refuse before it counts as running.
REFUSE_WITHIN = 15.0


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
