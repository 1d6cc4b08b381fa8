r"""The operator over topics, with outside robots: forbid, assign, cancel, task server SIGKILL.

The issue's bar, measured on ``--missions`` seeded random 2-agent missions (``--tasks`` tasks):
the task server and the planner run as child processes (``tests/test_faults.py``'s Stack: the
same database across a restart), the robots are not this project's agent nodes but
:class:`OutsideRobot` nodes in this process (they read only ``<agent>/goal_pose`` and publish
only ``<agent>/odom``, as ``tests/test_nav2_robot.py``'s robot does with ``amcl_pose``), and the
operator publishes on the command topics from this process (the messages of ``mission-planner
op``, answered on ``operator/state``). Each mission:

1. at the first allocation of robot1 (agent 0), ``operator/forbid [0, k]`` with ``k`` its task;
2. once robot1 left ``k``, ``operator/assign [1, j]``: ``j`` the open task farthest from robot2
   among those nobody is on (else robot1's, else robot2's own), other than ``k``;
3. ``tasks/cancel c``: ``c`` robot1's task now if it may be cancelled, else another open one;
4. the task server is SIGKILLed at once (robot2 still driving to ``j``) and started again on
   its database; the mission must then complete.

Rows (missions passed of N): **forbid**: no allocation received later than
:data:`GRACE_S` after the command's answer puts agent 0 on ``k``, and ``k`` was not done by
robot1; **assign**: agent 1 is on ``j`` within two decision periods of the answer and on no
other task until ``j`` is done (done by robot2); **cancel**: status ``c`` is 3 from then on
(after the restart too), no allocation names ``c``, the mission completes with ``c`` cancelled
(the database says so); **restart**: the restarted server's first ``operator/state`` has the
forbid, the cancel and the pin (unless ``j`` was done at the kill, or robot2, waiting at ``j``,
completed it as the restarted server came up: the pin ends with its task); **complete**: every
task done or cancelled. A row passes when every mission passes it.

Run (about 15 s a mission on the 2 shared cores)::

    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=63 \
        .venv/bin/python bench/bench_operator.py --missions 5
"""

import argparse
import json
import math
import os
from pathlib import Path
import sys
import tempfile
import time
import traceback

import bench_env  # noqa: F401 (first: source-tree packages, local DDS)
from builtin_interfaces.msg import Time
import numpy as np
from rclpy.node import Node
from ros_probe import ProbeSession

from mission_common import messages, topics
from mission_planner.cli.operator import build_message, COMMANDS, reported
from task_server.store import MissionStore
import test_faults as faults

AGENTS = faults.AGENTS
DONE, CANCELLED = 2, 3
#: The planner's decision period (s) in the bench (its ``decision_rate`` is the inverse).
PERIOD = faults.DECISION_PERIOD
#: An allocation received this long after a command's answer must obey it (s): the planner
#: gets ``operator/state`` when this process does and decides at its next input.
GRACE_S = PERIOD
# With Fast DDS's shared-memory transport the outside robots' odometry (published here) at
# times stopped reaching the planner for about 2 s from the task server's SIGKILL, and the
# planner rightly masked both robots out; never with UDP only. The bench measures the
# operator, not the transport's recovery from a killed peer (children inherit the variable).
os.environ.setdefault('FASTDDS_BUILTIN_TRANSPORTS', 'UDPv4')
#: How long a command waits for its answer on ``operator/state`` (s).
ANSWER_TIMEOUT = 5.0
CHECKS = ('forbid', 'assign', 'cancel', 'restart', 'complete')
#: The probe gets the planner's allocation and the task server's status from two publishers, in
#: no guaranteed order: an allocation this long before the status saying ``j`` is done may
#: have been decided on that status (s).
ORDER_SLACK_S = 0.1


class OutsideRobot(Node):
    """A robot that is not this project's agent: ``goal_pose`` in, ``odom`` out.

    Drives straight to its latest goal at ``speed`` and publishes its odometry (map frame) at
    ``rate``, moving or not (the planner marks an agent without fresh odometry unavailable).
    """

    def __init__(self, name, xy, speed=1.48, rate=20.0, **kwargs):
        super().__init__('outside_robot', namespace=name, **kwargs)
        self.xy = np.array(xy, dtype=float)
        self.goal = None
        self._step = speed / rate
        self._pub = self.create_publisher(topics.ODOM.msg_type, topics.ODOM.name,
                                          topics.ODOM.qos)
        self.create_subscription(topics.GOAL_POSE.msg_type, topics.GOAL_POSE.name,
                                 self._on_goal, topics.GOAL_POSE.qos)
        self.create_timer(1.0 / rate, self._tick)

    def _on_goal(self, msg):
        self.goal = np.array([msg.pose.position.x, msg.pose.position.y])

    def _tick(self):
        if self.goal is not None:
            d = self.goal - self.xy
            dist = math.hypot(d[0], d[1])
            if dist > 0.0:
                self.xy = (self.goal.copy() if dist <= self._step
                           else self.xy + d * self._step / dist)
        self._pub.publish(messages.odometry_msg(self.xy[0], self.xy[1], 0.0, 0.0, 'map',
                                                'base_link', Time()))


class OperatorLink:
    """Operator commands from ``node``: ``mission-planner op``'s messages, their answers.

    :ivar state: every ``operator/state`` received (parsed), a :class:`~test_faults.Timeline`.
    """

    def __init__(self, node):
        self.node = node
        self.state = faults.Timeline()
        self.sub = node.create_subscription(
            topics.OPERATOR_STATE.msg_type, topics.OPERATOR_STATE.name,
            lambda m: self.state.add(json.loads(m.data)), topics.OPERATOR_STATE.qos)
        self.pubs = {}
        for topic, _ in COMMANDS.values():
            if topic.name not in self.pubs:
                self.pubs[topic.name] = node.create_publisher(topic.msg_type, topic.name,
                                                              topic.qos)

    def send(self, stack, command, *args):
        """Publish one command; return ``(accepted, reason, when answered)`` (monotonic)."""
        msg = build_message(command, [str(a) for a in args], list(AGENTS))
        pub = self.pubs[COMMANDS[command][0].name]
        stack.wait(lambda: pub.get_subscription_count() > 0 and self.state.last is not None,
                   faults.START_TIMEOUT, f'the task server subscribed to {command}')
        last = self.state.last['last']
        seq = -1 if last is None else int(last['seq'])
        mine = reported(command, msg)
        pub.publish(msg)

        def answered():
            latest = self.state.last['last']
            return latest is not None and int(latest['seq']) > seq and all(
                latest['command'].get(k) == v for k, v in mine.items())

        stack.wait(answered, ANSWER_TIMEOUT, f'the answer to {command} {args}')
        latest = self.state.last['last']
        return bool(latest['accepted']), latest.get('reason', ''), time.monotonic()

    def close(self):
        self.node.destroy_subscription(self.sub)
        for pub in self.pubs.values():
            self.node.destroy_publisher(pub)


def _open(status):
    return [t for t, s in enumerate(status) if s < DONE]


def _finished(status, n_tasks):
    return status is not None and len(status) == n_tasks and all(s >= DONE for s in status)


def _first(timeline, since, predicate):
    """Return ``(time, value)`` of the first entry since ``since`` that satisfies it, or None."""
    return next(((at, v) for at, v in timeline.since(since) if predicate(v)), None)


def run_mission(stack, link, robots_of, log=print) -> dict:
    """Run the commands of one mission (module docstring); return check -> (passed, detail)."""
    alloc, status = stack.alloc, stack.status
    for name in ('task_server', 'planner'):
        stack.start(name)
    stack.wait(lambda: None not in (status.last, stack.poses.last, alloc.last, link.state.last),
               faults.START_TIMEOUT, 'task server and planner')
    robots = robots_of(stack.mission)
    stack.wait(lambda: alloc.last[0] >= 0 and status.last[alloc.last[0]] < DONE,
               faults.START_TIMEOUT, 'robot1 on an open task')
    k = alloc.last[0]
    forbid_ok, reason, t_forbid = link.send(stack, 'forbid', 0, k)
    wall_forbid = time.time()
    stack.wait(lambda: alloc.last[0] != k, ANSWER_TIMEOUT, f'robot1 off task {k}')
    # Preferably a task nobody is on (robot1 could finish its own before the pin reaches the
    # planner), else one robot1 is on, else robot2's own.
    open_now = [t for t in _open(status.last) if t != k]
    choice = ([t for t in open_now if t not in alloc.last]
              or [t for t in open_now if t != alloc.last[1]] or open_now)
    task_xy = stack.mission.task_arrays().xy
    j = max(choice, key=lambda t: np.hypot(*(task_xy[t] - robots[1].xy)))
    assign_ok, assign_reason, t_assign = link.send(stack, 'assign', 1, j)
    on_already = alloc.last[1] == j   # the planner chose it itself before the pin reached it
    log(f'    forbid [0, {k}] {reason or "accepted"}, assign [1, {j}] '
        f'{assign_reason or "accepted"} at status {status.last}')
    stack.wait(lambda: _first(alloc, t_assign, lambda a: a[1] == j) is not None,
               4 * PERIOD + ANSWER_TIMEOUT, f'robot2 on task {j}')
    t_on = t_assign if on_already else _first(alloc, t_assign, lambda a: a[1] == j)[0]
    rest = [t for t in _open(status.last) if t not in (j, k)] or \
        [t for t in _open(status.last) if t != j]
    c = alloc.last[0] if alloc.last[0] in rest else rest[0]
    cancel_ok, cancel_reason, t_cancel = link.send(stack, 'cancel', c)
    others = [t for t in _open(status.last) if t != j]
    if not cancel_ok and status.last[c] >= DONE and others:   # c was done as the command went
        c = others[0]
        cancel_ok, cancel_reason, t_cancel = link.send(stack, 'cancel', c)
    stack.kill('task_server')
    at_kill = stack.records()
    wall_restart = time.time()
    stack.start('task_server')
    t_restart = time.monotonic()
    stack.wait(lambda: link.state.since(t_restart) and status.since(t_restart),
               faults.START_TIMEOUT, 'the restarted task server')
    back_at, restarted = link.state.since(t_restart)[0]
    n = stack.n_tasks
    stack.wait(lambda: _finished(status.last, n), faults.MISSION_TIMEOUT,
               'every task done or cancelled')
    records = stack.records()
    with MissionStore(stack.database) as store:
        t0 = store.start_time()  # the task server's clock (system time) at the mission start
    log(f'    cancel {c} {cancel_reason or "accepted"}; task server killed at status '
        f'{[r.status for r in at_kill]}; completed by {[r.completed_by for r in records]}')

    checks = {}
    late = [a for _, a in alloc.since(t_forbid + GRACE_S)]
    on_k = [a for a in late if a[0] == k]
    # robot1 may reach k before the forbid reaches the planner (a start next to it): only a
    # completion later than GRACE_S after the answer breaks the forbid.
    done_by_1 = records[k].completed_by == AGENTS[0] and (
        records[k].completed_at is None or t0 + records[k].completed_at > wall_forbid + GRACE_S)
    checks['forbid'] = (forbid_ok and not on_k and not done_by_1,
                        f'{len(on_k)} of {len(late)} allocations on it',
                        {'allocations': len(late), 'on k': len(on_k)})
    j_done = _first(status, t_on, lambda s: s[j] == DONE)
    until = j_done[0] - ORDER_SLACK_S if j_done else math.inf
    off = [(round(at - t_restart, 2), a) for at, a in alloc.since(t_on)
           if at < until and a[1] != j]
    latency = t_on - t_assign
    checks['assign'] = (assign_ok and latency <= 2 * PERIOD and not off and j_done is not None
                        and records[j].completed_by == AGENTS[1],
                        f'on it after {latency:.2f} s, {len(off)} allocations off it'
                        + (f' (s after the restart, allocation: {off[:3]})' if off else ''),
                        {'max s to j': latency, 'allocations off j': len(off)})
    statuses = [s for _, s in status.since(t_cancel + GRACE_S)]
    named = [a for _, a in alloc.since(t_cancel + GRACE_S) if c in a]
    checks['cancel'] = (cancel_ok and all(s[c] == CANCELLED for s in statuses) and not named
                        and records[c].status == CANCELLED and not records[c].done,
                        f'{sum(s[c] != CANCELLED for s in statuses)} of {len(statuses)} '
                        f'statuses not 3, {len(named)} allocations name it',
                        {'statuses': len(statuses),
                         'not 3': sum(s[c] != CANCELLED for s in statuses),
                         'allocations naming c': len(named)})
    # The pin is in the restarted state unless the restarted server has just completed j
    # (robot2 waited at j while no server ran): then it was released, by robot2's work.
    pin_open = not at_kill[j].done
    done_after = (records[j].completed_by == AGENTS[1] and records[j].completed_at is not None
                  and t0 + records[j].completed_at >= wall_restart)
    pin_kept = [1, j] in restarted['pins'] or not pin_open or done_after
    commands = [0, k] in restarted['forbidden'] and c in restarted['cancelled']
    kept = commands and pin_kept
    shown = json.dumps({x: restarted[x] for x in ('cancelled', 'pins', 'forbidden')})
    checks['restart'] = (kept, f'back after {back_at - t_restart:.1f} s, state {shown}; pin '
                               f'open at the kill: {pin_open}, j done after the restart: '
                               f'{done_after}',
                         {'forbid+cancel in state': int(commands),
                          'pin in state': int([1, j] in restarted['pins']),
                          'pin ended by j done': int([1, j] not in restarted['pins']
                                                     and done_after)})
    checks['complete'] = (_finished(status.last, n) and all(r.status >= DONE for r in records),
                          f'status {status.last}',
                          {'tasks done': sum(v == DONE for v in status.last),
                           'cancelled': sum(v == CANCELLED for v in status.last)})
    return checks


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--missions', type=int, default=5, help='seeded missions')
    parser.add_argument('--tasks', type=int, default=4, help='tasks per mission')
    parser.add_argument('--seed', type=int, default=500, help='seed of the first mission')
    parser.add_argument('--policy', default='learned', help="the planner's policy")
    parser.add_argument('--speed', type=float, default=0.74,
                        help="the robots' speed (m/s; the planner's model: 1.48)")
    args = parser.parse_args(argv)
    planner_args = ('-p', f'policy:={args.policy}', '-p', f'decision_rate:={1 / PERIOD}',
                    '-p', f'odom_timeout:={faults.ODOM_TIMEOUT}')

    def log(line):
        print(line, flush=True)

    session = ProbeSession('bench_operator')
    context, executor, probe = session.context, session.executor, session.probe
    results = {name: [] for name in CHECKS}
    totals = {name: {} for name in CHECKS}
    try:
        with tempfile.TemporaryDirectory(prefix='bench_operator_') as workdir:
            for m in range(args.missions):
                seed = args.seed + m
                path = Path(workdir) / f'mission_{m}'
                path.mkdir()
                stack = faults.Stack(executor, probe, path, seed=seed, n_tasks=args.tasks,
                                     planner_args=planner_args)
                link = OperatorLink(probe)
                robots = []

                def robots_of(mission):
                    for name, xy in zip(AGENTS, mission.agent_xy()):
                        robots.append(OutsideRobot(name, xy, args.speed, context=context))
                        executor.add_node(robots[-1])
                    return robots

                log(f'mission {m + 1}/{args.missions} (seed {seed})')
                try:
                    checks = run_mission(stack, link, robots_of, log)
                except Exception as exc:  # a wait timed out: every check of it fails
                    detail = (str(exc).splitlines() or [repr(exc)])[0][:200]
                    if not isinstance(exc, AssertionError):
                        detail = traceback.format_exc(limit=3)
                    checks = {name: (False, detail, {}) for name in CHECKS}
                finally:
                    for robot in robots:
                        executor.remove_node(robot)
                        robot.destroy_node()
                    link.close()
                    stack.close()
                for name, (ok, detail, counts) in checks.items():
                    results[name].append(ok)
                    for key, value in counts.items():
                        total = totals[name].get(key, 0)
                        totals[name][key] = max(total, value) if key.startswith('max') \
                            else total + value
                    log(f'  {name:<9} {"ok" if ok else "FAILED"}: {detail}')
    finally:
        session.close()
    log(f'\n{"check":<10} {"missions":>8} {"passed":>7}  result  counts over the missions '
        f'({args.tasks} tasks, policy {args.policy}, decision period {PERIOD} s)')
    failed = False
    for name, oks in results.items():
        verdict = 'PASS' if oks and all(oks) else 'FAIL'
        failed |= verdict == 'FAIL'
        counts = ', '.join(f'{key} {value:.2f}' if isinstance(value, float) else
                           f'{key} {value}' for key, value in totals[name].items())
        log(f'{name:<10} {len(oks):>8} {sum(oks):>7}  {verdict}    {counts}')
    return int(failed)


if __name__ == '__main__':
    sys.exit(main())
