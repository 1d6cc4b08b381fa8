"""Fault and bad-input benchmark: faults survived, tasks lost, malformed messages.

1. **Faults survived**: each fault scenario of ``tests/test_faults.py`` (agent SIGKILL, planner
   SIGKILL + restart, task server SIGKILL + restart on its database), of
   ``tests/test_signals.py`` (SIGINT twice to every node mid-mission, then a restart on the same
   database) and of ``bench/fault_scenarios.py`` (a second task server on the same database, a
   rogue ``allocations`` publisher, an agent host's link down and back: network namespaces,
   root only, else the row is skipped with the reason; a forged ``operator/state``, floods of
   ``operator/save_policy`` and of operator commands, stop signals during start-up),
   ``--runs`` times on seeded random 2 x 3 missions, every node in its own process. A run
   survives when the mission completes and every check of the scenario holds; tasks lost =
   tasks not done at the end.
2. **Malformed messages**: the whole stack in separate processes; this process publishes
   ``--messages`` malformed messages (random categories: NaN/inf poses, empty or wrong frames,
   wrong sizes and layouts, NaN/negative costs, statuses out of range, allocations naming unknown
   tasks or agents, dual allocations; sent as fast as the nodes take them, so floods too) to
   every subscribed topic of every node, then reads each node's per-reason counters from
   ``/diagnostics``, counts the processes that died (crashes), adds a task on ``tasks/add`` and
   checks that the mission, now four tasks, still completes.

Run (17 minutes measured with other jobs on the 2 cores, load 4-7; ``--runs 1`` about a third;
``--only rogue,duplicate`` runs only the rows whose names hold those words)::

    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=94 .venv/bin/python bench/bench_faults.py
"""

import argparse
from collections import Counter
import math
from pathlib import Path
import sys
import tempfile
import time
import traceback

import bench_env  # noqa: F401 (first: source-tree packages, local DDS)
from diagnostic_msgs.msg import DiagnosticArray
import fault_scenarios as scenarios
from geometry_msgs.msg import Pose, PoseArray, PoseStamped
from nav_msgs.msg import Odometry
import numpy as np
from ros_probe import ProbeSession
from std_msgs.msg import (
    Float32MultiArray,
    Int32MultiArray,
    MultiArrayDimension,
    UInt8MultiArray,
)

from mission_common import messages, qos
from ros_helpers import spin_for, spin_until
import test_faults as faults
import test_signals as signals

FRAME = 'map'
WRONG_FRAMES = ['odom', '/odom', 'base_link', 'world', 'MAP', 'map ', 'robot1/map', '/']
NON_FINITE = [math.nan, math.inf, -math.inf]
N_AGENTS, N_TASKS = len(faults.AGENTS), 3

#: Rows on a test_faults Stack: name -> scenario(stack).
SCENARIOS = {
    'agent kill': faults.agent_kill,
    'planner kill/restart': faults.planner_restart,
    'task server kill/restart': faults.task_server_restart,
    'repeated SIGINT + restart': signals.repeated_sigint,
    'duplicate task server': scenarios.duplicate_task_server,
    'rogue allocations': scenarios.rogue_allocations,
    'forged operator state': scenarios.forged_operator_state,
    'save flood': scenarios.save_flood,
    'command flood': scenarios.command_flood,
    'signals at start-up': scenarios.signals_at_start_up,
}
#: Rows with processes of their own: name -> (why it cannot run here or '', scenario(workdir)).
OWN_PROCESS_ROWS = {
    'host partition': (scenarios.host_partition_unavailable, scenarios.host_partition),
}


# -- malformed messages ----------------------------------------------------------------------

def _dim(label, size, stride=None):
    return MultiArrayDimension(label=label, size=size, stride=size if stride is None else stride)


def _bad_pose_fields(rng):
    """``(frame_id, 7 pose values)`` with a bad frame or a non-finite value."""
    values = rng.uniform(0.0, 4.0, 7).tolist()
    kind = rng.integers(3)
    if kind == 0:
        values[rng.integers(7)] = NON_FINITE[rng.integers(3)]
        return FRAME, values
    return ('' if kind == 1 else WRONG_FRAMES[rng.integers(len(WRONG_FRAMES))]), values


def _fill(pose, values):
    p, q = pose.position, pose.orientation
    p.x, p.y, p.z, q.x, q.y, q.z, q.w = values


def bad_odometry(rng):
    frame, values = _bad_pose_fields(rng)
    msg = Odometry()
    msg.header.frame_id = frame
    msg.child_frame_id = 'base_link'
    _fill(msg.pose.pose, values)
    return msg


def bad_pose_stamped(rng):
    frame, values = _bad_pose_fields(rng)
    msg = PoseStamped()
    msg.header.frame_id = frame
    _fill(msg.pose, values)
    return msg


def bad_pose_array(rng):
    frame, values = _bad_pose_fields(rng)
    msg = PoseArray()
    msg.header.frame_id = frame
    for k in range(N_TASKS):
        pose = Pose()
        _fill(pose, values if k == 0 else rng.uniform(0.0, 4.0, 7).tolist())
        msg.poses.append(pose)
    return msg


def bad_allocation(rng):
    """Bad for every subscriber (server and agents): agents do not know the task count."""
    kind = rng.integers(4)
    msg = Int32MultiArray()
    if kind == 0:  # unknown agents: wrong length
        msg.data = [-1] * int(rng.choice([0, 1, 3, 4, 7]))
    elif kind == 1:  # unknown task
        msg.data = [int(rng.integers(-2 ** 31, -1)), -1]
    elif kind == 2:  # dual allocation
        j = int(rng.integers(0, N_TASKS))
        msg.data = [j, j]
    else:  # wrong layout
        msg.data = [0, 1]
        msg.layout.dim = [_dim(['tasks', '', 'agent'][rng.integers(3)], 2)]
    return msg


def bad_costs(rng):
    kind = rng.integers(5)
    msg = Float32MultiArray()
    data = rng.uniform(0.0, 5.0, N_AGENTS * N_TASKS).tolist()
    msg.layout.dim = [_dim('agents', N_AGENTS, N_AGENTS * N_TASKS), _dim('tasks', N_TASKS)]
    if kind == 0:
        data[rng.integers(len(data))] = math.nan
    elif kind == 1:
        data[rng.integers(len(data))] = -float(rng.uniform(1e-3, 10.0))
    elif kind == 2:
        msg.layout.dim = [_dim('tasks', N_TASKS), _dim('agents', N_AGENTS)]
    elif kind == 3:
        msg.layout.dim[0].size = N_AGENTS + 1
    else:
        data = data[:-1]
    msg.data = data
    return msg


def bad_status(rng):
    kind = rng.integers(3)
    values = rng.integers(0, 3, N_TASKS)
    msg = messages.status_msg(values)
    if kind == 0:
        values[rng.integers(N_TASKS)] = rng.integers(3, 256)
        msg.data = bytes(values.astype(np.uint8).tolist())
    elif kind == 1:
        msg.layout.dim = [_dim('agents', N_TASKS)]
    else:
        msg.layout.data_offset = int(rng.integers(1, 100))
    return msg


#: topic -> (message type, QoS, generator, [(node diagnostics name, the node's counter key)])
TOPICS = {
    **{f'/{a}/odom': (Odometry, qos.SENSOR, bad_odometry,
                      [('task_server', f'{a}/odom'), ('planner', f'{a}/odom')])
       for a in faults.AGENTS},
    '/allocations': (Int32MultiArray, qos.LATCHED, bad_allocation,
                     [('task_server', 'allocations')] + [(f'agent {a}', 'allocations')
                                                         for a in faults.AGENTS]),
    '/tasks/add': (PoseStamped, qos.RELIABLE, bad_pose_stamped, [('task_server', 'tasks/add')]),
    **{f'/{a}/goal_pose': (PoseStamped, qos.RELIABLE, bad_pose_stamped,
                           [(f'agent {a}', 'goal_pose')]) for a in faults.AGENTS},
    '/tasks/poses': (PoseArray, qos.LATCHED, bad_pose_array, [('planner', 'tasks/poses')]),
    '/tasks/costs': (Float32MultiArray, qos.LATCHED, bad_costs, [('planner', 'tasks/costs')]),
    '/tasks/status': (UInt8MultiArray, qos.LATCHED, bad_status, [('planner', 'tasks/status')]),
}


class DiagnosticsTap:
    """The latest ``/diagnostics`` key values of each node, by status name prefix."""

    PREFIXES = ('task_server', 'planner', *[f'agent {a}' for a in faults.AGENTS])

    def __init__(self, node):
        self.values = {}
        self.sub = node.create_subscription(DiagnosticArray, '/diagnostics', self._on,
                                            qos.RELIABLE)

    def _on(self, msg):
        for status in msg.status:
            for prefix in self.PREFIXES:
                if status.name.startswith(prefix):
                    self.values[prefix] = {kv.key: kv.value for kv in status.values}

    def rejected(self, node, key):
        """Count ``reason -> n`` of ``node`` on its topic ``key``."""
        out = Counter()
        for k, v in self.values.get(node, {}).items():
            if k.startswith(f'rejected/{key}:'):
                out[k.rsplit(':', 1)[1]] += int(v)
        return out


def malformed(executor, probe, workdir, per_topic, rate, seed, log):
    stack = faults.Stack(executor, probe, workdir, seed=seed, planner_args=faults.PLANNER_ARGS)
    tap = DiagnosticsTap(probe)
    rng = np.random.default_rng(seed)
    pubs = {t: probe.create_publisher(msg_type, t, q) for t, (msg_type, q, _, _) in
            TOPICS.items()}
    stack.extra_publishers = dict.fromkeys(pubs, 1)
    try:
        stack.start_all()
        stack.wait_started()
        stack.wait(lambda: all(p.get_subscription_count() >= len(TOPICS[t][3])
                               for t, p in pubs.items()), faults.START_TIMEOUT,
                   'every subscriber of every topic')
        log(f'stack up; sending {per_topic} malformed messages to each of {len(TOPICS)} topics')
        sent = Counter()
        t0 = time.monotonic()
        burst = 1
        while min(sent[t] for t in TOPICS) < per_topic:
            for topic, (_, _, make, _) in TOPICS.items():
                for _ in range(min(burst, per_topic - sent[topic])):
                    pubs[topic].publish(make(rng))
                    sent[topic] += 1
            # Paced at `rate` messages/s in all, spinning meanwhile.
            due = t0 + sum(sent.values()) / rate
            while (left := due - time.monotonic()) > 0:
                executor.spin_once(timeout_sec=left)
        elapsed = time.monotonic() - t0
        for topic, pub in pubs.items():
            probe.destroy_publisher(pub)
        pubs = {}
        # Counters settle (each node publishes diagnostics every second or faster).
        spin_for(executor, 2.5)
        crashes = len(stack.procs) - len(stack.alive())
        rows = []
        for topic, (_, _, _, readers) in TOPICS.items():
            counted = {node: tap.rejected(node, key) for node, key in readers}
            rows.append((topic, sent[topic], counted))
        # A normal mission still completes: a new task (4 tasks: a shipped policy covers it),
        # then every task done.
        adder = probe.create_publisher(PoseStamped, '/tasks/add', qos.RELIABLE)
        spin_until(executor, lambda: adder.get_subscription_count() > 0, faults.START_TIMEOUT)
        adder.publish(messages.pose_stamped_msg(0.5, 3.5, FRAME,
                                                probe.get_clock().now().to_msg()))
        n = N_TASKS + 1
        complete = spin_until(executor, lambda: stack.status.last == [faults.DONE] * n,
                              faults.MISSION_TIMEOUT)
        crashes = len(stack.procs) - len(stack.alive())
        probe.destroy_publisher(adder)
        return rows, elapsed, crashes, complete, n
    finally:
        for pub in pubs.values():
            probe.destroy_publisher(pub)
        probe.destroy_subscription(tap.sub)
        stack.close()


# -- main ------------------------------------------------------------------------------------

def _one_run(name, run, n_tasks):
    """Run one scenario; return ``(survived, tasks lost, detail)``."""
    try:
        result = run()
        detail = ', '.join(f'{k}={v}' for k, v in result.notes.items())
        return result.survived, result.lost, detail
    except AssertionError as exc:
        return False, n_tasks(), str(exc).splitlines()[0][:300]
    except Exception:
        return False, n_tasks(), traceback.format_exc(limit=2)


def run_faults(executor, probe, runs, workdir, log, only=()):
    """Run every row (``only``: the rows whose name holds one of these); return name -> runs.

    Each run is ``(survived, tasks lost)``; a row that cannot run here maps to its reason.
    """
    results = {}
    wanted = [n for n in [*SCENARIOS, *OWN_PROCESS_ROWS] if not only or any(o in n for o in only)]
    for name in wanted:
        if name in OWN_PROCESS_ROWS:
            unavailable, scenario = OWN_PROCESS_ROWS[name]
            reason = unavailable()
            if reason:
                results[name] = reason
                log(f'  {name}: skipped ({reason})')
                continue
        results[name] = []
        for k in range(runs):
            path = Path(workdir) / f'{name.replace(" ", "_").replace("/", "_")}_{k}'
            path.mkdir(parents=True)
            if name in OWN_PROCESS_ROWS:
                ok, lost, detail = _one_run(name, lambda: scenario(path, seed=k),
                                            lambda: N_TASKS)
            else:
                n_tasks = faults.RESTART_TASKS if name == 'planner kill/restart' else N_TASKS
                stack = faults.Stack(executor, probe, path, seed=k, n_tasks=n_tasks,
                                     planner_args=faults.PLANNER_ARGS)
                try:
                    ok, lost, detail = _one_run(name, lambda: SCENARIOS[name](stack), lambda: (
                        stack.n_tasks - sum(v == faults.DONE for v in stack.status.last or [])))
                finally:
                    stack.close()
            results[name].append((ok, lost))
            log(f'  {name} run {k + 1}/{runs} (seed {k}): '
                f'{"survived" if ok else "FAILED"}, {lost} tasks lost; {detail}')
    return results


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--runs', type=int, default=3, help='runs of each fault scenario')
    parser.add_argument('--messages', type=int, default=1200,
                        help=f'malformed messages per topic ({len(TOPICS)} topics)')
    parser.add_argument('--rate', type=float, default=2000.0,
                        help='malformed messages per second, all topics together')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--skip-faults', action='store_true')
    parser.add_argument('--skip-malformed', action='store_true')
    parser.add_argument('--only', default='',
                        help='comma-separated parts of the fault rows to run (default: all)')
    args = parser.parse_args(argv)

    def log(line):
        print(line, flush=True)

    session = ProbeSession('bench_faults')
    executor, probe = session.executor, session.probe
    status = 0
    try:
        with tempfile.TemporaryDirectory(prefix='bench_faults_') as workdir:
            if not args.skip_faults:
                log(f'== faults ({args.runs} runs each, every node in its own process)')
                only = [o for o in args.only.split(',') if o]
                results = run_faults(executor, probe, args.runs, workdir, log, only)
                log(f'{"fault":<26} {"runs":>5} {"survived":>9} {"tasks lost":>11}')
                for name, runs in results.items():
                    if isinstance(runs, str):
                        log(f'{name:<26} {"-":>5} {"skipped":>9} {"-":>11}  ({runs})')
                        continue
                    survived = sum(ok for ok, _ in runs)
                    lost = sum(lost for _, lost in runs)
                    log(f'{name:<26} {len(runs):>5} {survived:>9} {lost:>11}')
                    status |= survived != len(runs) or lost != 0
            if not args.skip_malformed:
                log('== malformed messages (every subscribed topic of every node)')
                path = Path(workdir) / 'malformed'
                path.mkdir()
                rows, elapsed, crashes, complete, n = malformed(
                    executor, probe, path, args.messages, args.rate, args.seed, log)
                total = sum(sent for _, sent, _ in rows)
                log(f'{"topic":<20} {"sent":>6}  rejected as counted by each subscriber '
                    '(reason: count)')
                for topic, sent, counted in rows:
                    parts = []
                    for node, reasons in counted.items():
                        text = ', '.join(f'{r} {c}' for r, c in sorted(reasons.items()))
                        parts.append(f'{node}: {sum(reasons.values())} ({text})')
                    log(f'{topic:<20} {sent:>6}  ' + '; '.join(parts))
                counted = sum(sum(r.values()) for _, _, c in rows for r in c.values())
                deliveries = sum(sent * len(c) for _, sent, c in rows)
                log(f'total sent {total} in {elapsed:.1f} s ({total / elapsed:.0f}/s); '
                    f'{counted} of {deliveries} deliveries ({len(TOPICS)} topics, 1-3 '
                    f'subscribers each) counted as rejected, the rest dropped by QoS depth; '
                    f'crashes {crashes}; mission of {n} tasks afterwards: '
                    f'{"complete" if complete else "NOT complete"}')
                status |= crashes != 0 or not complete or total < 10_000
    finally:
        session.close()
    return int(status)


if __name__ == '__main__':
    sys.exit(main())
