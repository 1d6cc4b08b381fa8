"""Soak: back-to-back missions in one process, memory and decision timing.

Runs the one-process stack of ``mission`` (task server, one agent per name, planner, from
``config/mission.yaml``) on a new seeded random mission (seed 0, 1, 2, ...) again and again for
``--minutes`` (default 10), each mission in a fresh rclpy context with fresh nodes, all in this
one process. It reports, per minute and at the end:

- peak RSS (``VmRSS`` of ``/proc/self/status``, sampled every second) of each minute: minute 1
  against the last minute should be flat;
- decisions missed: the planner publishes ``/diagnostics`` at every regular (timer) decision,
  stamped with the node clock; an interval of more than two decision periods between two of
  them is a decision timer late by more than one period, and ``interval / period - 1`` decisions
  are counted missed. The count of regular decisions is also compared with the number of
  decision periods in the planners' lifetimes;
- missions completed (every task done within ``--timeout``) out of missions started.

Run::

    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=95 .venv/bin/python bench/soak.py
    .venv/bin/python bench/soak.py --minutes 1 --ros-args -p policy:=greedy
"""

import argparse
import math
import sys
import time

import bench_env  # noqa: F401 (first: source-tree packages, local DDS)
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.logging import LoggingSeverity
from rclpy.task import Future

from mission_common import qos
from mission_planner.node.mission_main import find_config, running_stack


def rss_mb() -> float:
    """Resident set size of this process (MB), from /proc/self/status."""
    with open('/proc/self/status') as f:
        for line in f:
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024.0
    return math.nan


class Soak:
    """Per-minute peaks of RSS and the decision timing, over many missions."""

    def __init__(self, minutes: float, log):
        self.t0 = time.monotonic()
        self.minutes = minutes
        self.log = log
        self.peak = {}  # minute index (0-based) -> peak RSS MB
        self.late = {}  # minute -> late timer decisions
        self.missed = {}  # minute -> decisions missed
        self.done = {}  # minute -> missions completed
        self.started = 0
        self.completed = 0
        self.ticks = 0  # regular decisions seen on /diagnostics
        self.expected_ticks = 0  # periods of the planners' decision timers
        self.reported = 0

    def minute(self) -> int:
        """Return the minute (0-based); the end of the last mission counts in the last one."""
        last = max(math.ceil(self.minutes) - 1, 0)
        return min(int((time.monotonic() - self.t0) // 60), last)

    def sample(self):
        k = self.minute()
        self.peak[k] = max(self.peak.get(k, 0.0), rss_mb())
        while self.reported < k:
            self.report_minute(self.reported)
            self.reported += 1

    def report_minute(self, k):
        self.log(f'minute {k + 1:>3}: peak RSS {self.peak.get(k, math.nan):7.1f} MB, missions '
                 f'completed {self.done.get(k, 0):>3}, late decisions {self.late.get(k, 0)}, '
                 f'decisions missed {self.missed.get(k, 0)}')

    def over(self) -> bool:
        return time.monotonic() - self.t0 >= self.minutes * 60.0


def run_one(soak: Soak, seed: int, ros_args, params_file, executor_kind, timeout):
    """One mission in a fresh context; returns whether every task was done."""
    args = ['soak', '--ros-args', '--log-level', 'warn', '--params-file', str(params_file),
            '-p', f'seed:={seed}', *ros_args]
    ticks = []
    with running_stack(args, executor_kind) as (stack, ex):
        nodes, planner, monitor = stack.nodes, stack.planner, stack.monitor
        created = stack.planner_created  # its decision timer started then (system-time clock)
        for node in nodes:
            node.get_logger().set_level(LoggingSeverity.WARN)

        def on_diag(msg):
            for s in msg.status:
                if s.name.startswith('planner'):
                    ticks.append(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)

        monitor.create_subscription(DiagnosticArray, '/diagnostics', on_diag, qos.RELIABLE)
        deadline = time.monotonic() + timeout
        finished = stack.finished
        while not finished.done():
            left = deadline - time.monotonic()
            if left <= 0:
                break
            ex.spin_until_future_complete(finished, timeout_sec=min(1.0, left))
            soak.sample()
        end = time.time()
        # Ticks up to `end` may still be in flight: take them in, count only those.
        ex.spin_until_future_complete(Future(), timeout_sec=0.1)
        complete = monitor.finished.done()
        period = 1.0 / planner.config.decision_rate
    ticks = [t for t in ticks if t <= end]
    lifetime = end - created
    k = soak.minute()
    gaps = [b - a for a, b in zip(ticks, ticks[1:])]
    late = [g for g in gaps if g > 2.0 * period]
    soak.late[k] = soak.late.get(k, 0) + len(late)
    soak.missed[k] = soak.missed.get(k, 0) + sum(round(g / period) - 1 for g in late)
    soak.ticks += len(ticks)
    soak.expected_ticks += math.floor(lifetime / period)
    soak.started += 1
    if complete:
        soak.completed += 1
        soak.done[k] = soak.done.get(k, 0) + 1
    return complete


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_args = argv[argv.index('--ros-args') + 1:] if '--ros-args' in argv else []
    own = argv[:argv.index('--ros-args')] if '--ros-args' in argv else argv
    parser = argparse.ArgumentParser(
        description=__doc__.split('\n\n')[0],
        epilog='ROS arguments after --ros-args apply to every node of every mission.')
    parser.add_argument('--minutes', type=float, default=10.0,
                        help='soak duration in minutes (default 10 = 600 s)')
    parser.add_argument('--timeout', type=float, default=60.0,
                        help='seconds one mission may take')
    parser.add_argument('--executor', choices=('single', 'events'), default='single')
    parser.add_argument('--params-file', default=str(find_config('mission.yaml')))
    args = parser.parse_args(own)

    def log(line):
        print(line, flush=True)

    log(f'soak: back-to-back missions for {args.minutes:g} min, {args.executor} executor, '
        f'{args.params_file} {" ".join(ros_args)}')
    soak = Soak(args.minutes, log)
    soak.sample()
    seed = 0
    while not soak.over():
        if not run_one(soak, seed, ros_args, args.params_file, args.executor, args.timeout):
            log(f'mission seed {seed} NOT complete within {args.timeout:g} s')
        seed += 1
        soak.sample()
    last = max(soak.peak)
    for k in range(soak.reported, last + 1):
        soak.report_minute(k)
    first_mb, last_mb = soak.peak[0], soak.peak[last]
    missed = sum(soak.missed.values())
    log(f'peak RSS minute 1: {first_mb:.1f} MB, minute {last + 1} (the end): {last_mb:.1f} MB '
        f'({last_mb - first_mb:+.1f} MB, {100.0 * (last_mb - first_mb) / first_mb:+.1f}%)')
    log(f'decisions missed: {missed} ({sum(soak.late.values())} timer decisions late by more '
        f'than one period); regular decisions {soak.ticks} of {soak.expected_ticks} timer '
        f'periods of {soak.started} planners')
    log(f'missions completed: {soak.completed}/{soak.started} in '
        f'{time.monotonic() - soak.t0:.0f} s')
    return 0 if soak.completed == soak.started and missed == 0 else 1


if __name__ == '__main__':
    sys.exit(main())
