r"""ROS stack benchmarks: sim-to-ROS parity, odometry-to-allocation latency, throughput.

1. **Sim-to-ROS parity**: >= 20 seeded random 2 x 3 missions, each run through the whole ROS
   stack in one process (``mission_main.run_mission``) and in the abstract simulator
   (``MissionSim``, the same policy, the same mission, the wander averaged over several seeds);
   mean decision steps must agree within 15%. ROS steps are the planner's regular decisions
   while a task was open; ``seconds x decision_rate`` is reported beside them.
2. **Odometry-in to allocation-out latency across processes**: the planner runs in its own
   process (``python -m mission_planner.planner_node --executor E``); this process plays task
   server and agents. Per probe it publishes one odometry message and takes the time from just
   before that publish to the DDS source timestamp of the allocations message it causes (the
   moment the planner publishes it; same machine, same system clock), i.e. odometry leaving
   the agent's process to allocation leaving the planner's. The full round trip (until this
   process's callback has it) is reported beside it, and the same probe against a trivial
   echo node (odometry in, Int32MultiArray out, no work) gives the floor of this machine.
   Probes: an agent's odometry resuming after a dropout (an immediate decision in the default
   ``event_decisions:=urgent``) and, with ``event_decisions:=all``, an odometry message that
   moves a cost level (the decided allocation flips between two positions). Targets: median
   <= 1 ms, p99 <= 20 ms.
3. **Odometry throughput**: odometry at ``--rate`` messages/s per agent for ``--seconds`` while
   cost-level probes keep running; the planner must process >= 1000 messages/s (its
   diagnostics count them), keep its decision rate and answer every probe (no backlog: the
   sensor QoS is best effort, depth 5, so a slow reader drops old odometry instead of
   queueing it; the probe latency shows whether it keeps up).

Run (about 5 minutes on 2 cores at --scale 1)::

    PYTHONPATH=src/task_server:src/agent_sim:src/mission_planner \
        ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=92 python bench/bench_ros.py
"""

import argparse
import json
import math
from pathlib import Path
import subprocess
import sys
import time

import bench_env  # noqa: F401 (first: source-tree packages, local DDS)
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray
from nav_msgs.msg import Odometry
import numpy as np
import rclpy
from rclpy.context import Context
from rclpy.node import Node
from std_msgs.msg import Float32MultiArray, Int32MultiArray, UInt8MultiArray

from mission_common import messages, qos
from mission_common.mission import random_mission
from mission_common.node_main import make_executor
from mission_planner.mission_main import run_mission
from mission_planner.planner_core import CoreSettings, PlannerCore
from mission_planner.policies import GreedyPolicy
from mission_planner.policy_file import (
    DEFAULT_ENCODING,
    load_policy,
    shipped_policy_path,
)
from mission_planner.simulator import MissionSim
from ros_helpers import child_env

AGENTS = ('robot1', 'robot2')


def resolve_policy(policy_file):
    path = Path(policy_file) if policy_file else shipped_policy_path(2, 3, DEFAULT_ENCODING)
    if path is None:
        sys.exit(f'no shipped {DEFAULT_ENCODING} policy for 2 x 3; pass --policy-file')
    return path, load_policy(path)


# -- 1. parity --------------------------------------------------------------------------------

def scaled_args(scale):
    return ['-p', f'decision_rate:={2.0 * scale}', '-p', f'speed:={1.48 * scale}',
            '-p', f'odom_rate:={50.0 * scale}', '-p', f'cost_rate:={10.0 * scale}',
            '-p', f'wander_period:={0.5 / scale}', '-p', f'odom_timeout:={1.0 / scale}',
            '-p', f'goal_retry_s:={1.0 / scale}']


def parity(policy_name, policy, policy_args, missions, scale, sim_runs, log):
    rows = []
    for seed in range(missions):
        mission = random_mission(np.random.default_rng(seed), 2, 3, world_size=4.0,
                                 radius=0.05, speed=1.48 * scale, agent_names=list(AGENTS))
        sim = MissionSim(dt=0.5 / scale)
        sim_steps = [sim.run_episode(policy, mission, np.random.default_rng(1000 + k)).steps
                     for k in range(sim_runs)]
        result = run_mission(['--ros-args', *scaled_args(scale), *policy_args,
                              '-p', f'seed:={seed}'], timeout=60.0 / scale + 20.0, echo=None)
        if not result.complete:
            log(f'  mission {seed}: ROS run did not complete (exit {result.exit_code})')
        rows.append({'seed': seed, 'ros_steps': result.steps,
                     'ros_time_steps': result.seconds * result.decision_rate,
                     'sim_steps': float(np.mean(sim_steps)), 'complete': result.complete,
                     'fallbacks': result.greedy_fallbacks})
        log(f'  {policy_name} mission {seed:2d}: ROS {result.steps:2d} steps '
            f'({result.seconds * result.decision_rate:5.2f} by time), sim '
            f'{np.mean(sim_steps):5.2f}')
    ros = np.mean([r['ros_steps'] for r in rows])
    ros_t = np.mean([r['ros_time_steps'] for r in rows])
    sim = np.mean([r['sim_steps'] for r in rows])
    out = {'policy': policy_name, 'missions': missions, 'scale': scale,
           'ros_mean_steps': ros, 'ros_mean_time_steps': ros_t, 'sim_mean_steps': sim,
           'diff_pct': 100.0 * (ros - sim) / sim, 'diff_time_pct': 100.0 * (ros_t - sim) / sim,
           'complete': sum(r['complete'] for r in rows), 'rows': rows}
    out['pass'] = bool(abs(out['diff_pct']) <= 15.0 and out['complete'] == missions)
    return out


# -- 2./3. the planner in another process -------------------------------------------------------

TASKS = np.array([[1.0, 1.0], [3.0, 3.0], [3.0, 1.0]])
ROBOT2 = (2.0, 3.6)


def distance_costs(agent_xy):
    d = np.asarray(agent_xy)[:, None, :] - TASKS[None, :, :]
    return np.sqrt((d * d).sum(-1))


def find_flip(policy):
    """Find two positions of robot1 whose decided allocations differ (robot2 fixed).

    The decisions are the planner's, from one cost matrix advanced by odometry.
    """
    grid = [(x, y) for x in np.linspace(0.3, 3.7, 12) for y in np.linspace(0.3, 3.7, 12)]
    base = grid[0]

    def decide(xy):
        core = PlannerCore(AGENTS, CoreSettings(events='none'))
        core.set_policy(3, policy)
        core.set_odom(0, base, 0.0)
        core.set_odom(1, ROBOT2, 0.0)
        core.set_tasks(TASKS)
        core.set_costs(distance_costs([base, ROBOT2]))
        core.set_status([0, 0, 0])
        core.set_odom(0, xy, 0.0)
        return tuple(core.decide(0.0, 'probe').alloc.tolist())

    first = decide(base)
    for xy in grid[1:]:
        other = decide(xy)
        if other != first:
            return base, first, tuple(float(v) for v in xy), other
    raise RuntimeError('no two positions of robot1 lead to different allocations')


class Player(Node):
    """Task server and agents for a planner in another process; times probes."""

    def __init__(self, context, own_odom=True):
        super().__init__('bench_player', context=context)
        self._pub_poses = self.create_publisher(PoseArray, 'tasks/poses', qos.LATCHED)
        self._pub_costs = self.create_publisher(Float32MultiArray, 'tasks/costs', qos.LATCHED)
        self._pub_status = self.create_publisher(UInt8MultiArray, 'tasks/status', qos.LATCHED)
        self._pub_odom = [self.create_publisher(Odometry, f'{a}/odom', qos.SENSOR)
                          for a in AGENTS]
        self.alloc = None
        self.alloc_at = 0.0
        self.alloc_source_ns = 0
        self.allocs = 0
        self.diag = {}
        self._subs = [
            self.create_subscription(Int32MultiArray, 'allocations', self._on_alloc,
                                     qos.LATCHED),
            self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag,
                                     qos.RELIABLE)]
        self.sent = [0, 0]
        #: stamp.sec of the next odometry published (0 = background); its DDS source timestamp.
        self.tag = 0
        self.tag_source_ns = {}
        if own_odom:  # DDS source timestamps of our own probe odometry
            self._subs += [self.create_subscription(Odometry, f'{a}/odom', self._on_own_odom,
                                                    qos.SENSOR) for a in AGENTS]

    def _on_own_odom(self, msg, info):
        if msg.header.stamp.sec:
            self.tag_source_ns[msg.header.stamp.sec] = info['source_timestamp']

    def _on_alloc(self, msg, info):
        self.alloc_at = time.perf_counter()
        self.alloc_source_ns = info['source_timestamp']
        self.alloc = tuple(msg.data)
        self.allocs += 1

    def _on_diag(self, msg):
        for status in msg.status:
            if status.name.startswith('planner'):
                self.diag = {kv.key: kv.value for kv in status.values}

    def publish_tasks(self, xy):
        self._pub_poses.publish(messages.pose_array_msg(TASKS, 'map', Time()))
        self._pub_costs.publish(messages.cost_matrix_msg(distance_costs(xy)))
        self._pub_status.publish(messages.status_msg(np.zeros(3, dtype=np.uint8)))

    def odom(self, i, xy):
        self._pub_odom[i].publish(messages.odometry_msg(xy[0], xy[1], 0.0, 0.0, 'map',
                                                        'base_link', Time(sec=self.tag)))
        self.tag = 0
        self.sent[i] += 1


def start_planner(executor_kind, params, policy_path, log_path):
    env = child_env()
    if policy_path is None:  # the echo node: the floor of this machine
        args = [sys.executable, str(Path(__file__).resolve()), '--echo-node', executor_kind]
    else:
        args = [sys.executable, '-m', 'mission_planner.planner_node', '--executor',
                executor_kind, '--ros-args', '-p', f'policy_file:={policy_path}']
    for k, v in params.items():
        args += ['-p', f'{k}:={v}']
    out = open(log_path, 'w')
    return subprocess.Popen(args, env=env, stdin=subprocess.DEVNULL, stdout=out,
                            stderr=subprocess.STDOUT), out


class Session:
    """A planner process and the player node on one executor of this process."""

    def __init__(self, executor_kind, params, policy_path, log_path, player_executor='single',
                 own_odom=True):
        # The player takes message infos (DDS source timestamps): SingleThreadedExecutor (the
        # EventsExecutor of this rclpy has no message-info callbacks).
        self.context = Context()
        rclpy.init(context=self.context)
        self.player = Player(self.context, own_odom)
        self.executor = make_executor(player_executor, self.context)
        self.executor.add_node(self.player)
        self.proc, self.log = start_planner(executor_kind, params, policy_path, log_path)

    def spin_for(self, seconds, every=None, period=0.02):
        """Spin ``seconds``; call ``every()`` each ``period`` (background odometry)."""
        end = time.perf_counter() + seconds
        next_at = time.perf_counter()
        while (now := time.perf_counter()) < end:
            if every is not None and now >= next_at:
                every()
                next_at = now + period
            self.executor.spin_once(timeout_sec=min(0.002, max(end - now, 0.0)))

    def wait(self, condition, timeout, every=None):
        end = time.perf_counter() + timeout
        while not condition():
            if time.perf_counter() > end or self.proc.poll() is not None:
                return False
            self.spin_for(0.002, every)
        return True

    def close(self):
        self.proc.terminate()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        self.log.close()
        self.executor.shutdown()
        self.player.destroy_node()
        rclpy.try_shutdown(context=self.context)


def summarize(samples):
    """Summarise ``samples``, (one-way ms, round-trip ms) pairs."""
    a = np.asarray(samples, dtype=float).reshape(-1, 2)
    if not len(a):
        return {'n': 0}
    return {'n': int(len(a)), 'median_ms': float(np.median(a[:, 0])),
            'p99_ms': float(np.percentile(a[:, 0], 99)), 'max_ms': float(a[:, 0].max()),
            'rtt_median_ms': float(np.median(a[:, 1])),
            'rtt_p99_ms': float(np.percentile(a[:, 1], 99))}


def probe(session, send, arrived, every=None, timeout=1.0):
    """Publish one odometry message with ``send()``; (one-way ms, round-trip ms) or None.

    One way: from the probe odometry's DDS source timestamp (when this process wrote it; the
    moment before ``publish`` when not recorded) to the allocations' (when the planner wrote
    it). Round trip: from before ``publish`` to this process's allocations callback.
    """
    player = session.player
    before = player.allocs
    probe.count = getattr(probe, 'count', 0) + 1
    tag = player.tag = probe.count
    t0 = time.perf_counter()
    ns0 = time.time_ns()
    send()
    if session.wait(lambda: player.allocs > before and arrived(player.alloc), timeout, every):
        start = player.tag_source_ns.pop(tag, ns0)
        return ((player.alloc_source_ns - start) * 1e-6, (player.alloc_at - t0) * 1e3)
    return None


def latency_cost_probes(session, flip, probes, spacing, background=None):
    """Alternate robot1 between the two flip positions; time odometry -> allocation."""
    p, alloc_p, q, alloc_q = flip
    player = session.player
    state = {'xy': p}

    def keep_alive():
        player.odom(0, state['xy'])
        player.odom(1, ROBOT2)
        if background is not None:
            background()

    samples, missed = [], 0
    target = {p: alloc_p, q: alloc_q}
    for k in range(probes):
        xy = q if state['xy'] == p else p
        session.spin_for(spacing, keep_alive)
        state['xy'] = xy
        sample = probe(session, lambda: player.odom(0, xy), lambda a: a == target[xy],
                       keep_alive)
        if sample is None:
            missed += 1
        else:
            samples.append(sample)
    return samples, missed


def setup_session(executor_kind, params, policy_path, workdir, flip, log, own_odom=True):
    session = Session(executor_kind, params, policy_path,
                      workdir / f'planner_{executor_kind}_{params["event_decisions"]}.log',
                      own_odom=own_odom)
    p = flip[0]
    session.player.publish_tasks([p, ROBOT2])

    def alive():
        session.player.odom(0, p)
        session.player.odom(1, ROBOT2)

    if not session.wait(lambda: session.player.alloc == flip[1], 30.0, alive):
        session.close()
        raise RuntimeError(f'planner ({executor_kind}) never published {flip[1]}; see '
                           f'{workdir}')
    return session


def inside(session):
    """Return the planner's own odometry-callback to allocations-publish time."""
    d = session.player.diag
    return {k.replace('input_to_allocation_ms_', 'inside_'): float(v) for k, v in d.items()
            if k.startswith('input_to_allocation_ms_')}


def echo_floor(executor_kind, probes, workdir):
    """Run the same probe against a node that only answers odometry with an Int32MultiArray."""
    session = Session(executor_kind, {}, None, workdir / f'echo_{executor_kind}.log')
    player = session.player
    try:
        if not session.wait(lambda: player.alloc is not None, 30.0,
                            lambda: player.odom(0, (0.0, 0.0))):
            raise RuntimeError('the echo node never answered')
        samples, missed = [], 0
        for _ in range(probes):
            session.spin_for(0.05)
            sample = probe(session, lambda: player.odom(0, (0.0, 0.0)), lambda a: True)
            if sample is None:
                missed += 1
            else:
                samples.append(sample)
        return {**summarize(samples), 'missed': missed}
    finally:
        session.close()


def echo_node(executor_kind):
    """``--echo-node``: answer every robot1/odom with an allocations message, nothing else."""
    rclpy.init()
    node = Node('echo')
    pub = node.create_publisher(Int32MultiArray, 'allocations', qos.LATCHED)
    count = [0]

    def on_odom(msg):
        count[0] += 1
        pub.publish(Int32MultiArray(data=[count[0], 0]))

    node.create_subscription(Odometry, 'robot1/odom', on_odom, qos.SENSOR)
    executor = make_executor(executor_kind)
    executor.add_node(node)
    try:
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.5)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        rclpy.try_shutdown()
    return 0


def latency(executor_kind, policy_path, flip, probes, workdir, log):
    out = {'echo_floor': echo_floor(executor_kind, probes, workdir)}
    # (a) event_decisions:=all, odometry moving a cost level.
    params = {'decision_rate': 10.0, 'event_decisions': 'all', 'livelock_steps': 0,
              'odom_timeout': 1.0}
    session = setup_session(executor_kind, params, policy_path, workdir, flip, log)
    try:
        samples, missed = latency_cost_probes(session, flip, probes, 0.15)
        session.spin_for(0.3)
        out['cost_level'] = {**summarize(samples), 'missed': missed, **inside(session)}
    finally:
        session.close()
    # (b) default event_decisions:=urgent, robot2's odometry resuming after a dropout.
    params = {'decision_rate': 10.0, 'event_decisions': 'urgent', 'livelock_steps': 0,
              'odom_timeout': 0.15}
    session = setup_session(executor_kind, params, policy_path, workdir, flip, log)
    player = session.player
    try:
        samples, missed = [], 0
        for _ in range(max(20, probes // 4)):
            session.spin_for(0.05, lambda: (player.odom(0, flip[0]), player.odom(1, ROBOT2)))
            # robot2 falls silent: the planner takes it out (seen on robot1's odometry).
            if not session.wait(lambda: player.alloc is not None and player.alloc[1] == -1, 2.0,
                                lambda: player.odom(0, flip[0])):
                missed += 1
                continue
            session.spin_for(0.02, lambda: player.odom(0, flip[0]))
            sample = probe(session, lambda: player.odom(1, ROBOT2), lambda a: a[1] != -1)
            if sample is None:
                missed += 1
            else:
                samples.append(sample)
        session.spin_for(0.3)
        out['rejoin'] = {**summarize(samples), 'missed': missed, **inside(session)}
    finally:
        session.close()
    return out


def throughput(policy_path, flip, rate, seconds, workdir, log):
    params = {'decision_rate': 10.0, 'event_decisions': 'all', 'livelock_steps': 0,
              'odom_timeout': 1.0}
    session = setup_session('events', params, policy_path, workdir, flip, log, own_odom=False)
    player = session.player
    try:
        # Wait for a diagnostics message, then flood both agents' odometry.
        session.wait(lambda: 'odom_received' in player.diag, 10.0,
                     lambda: (player.odom(0, flip[0]), player.odom(1, ROBOT2)))
        received0 = int(player.diag['odom_received'])
        timer0 = int(player.diag['timer_decisions'])
        sent0 = sum(player.sent)
        state = {'next': time.perf_counter(), 'xy': flip[0]}

        def flood():
            now = time.perf_counter()
            due = int((now - state['next']) * rate) + 1
            if due <= 0:
                return
            for _ in range(min(due, 50)):
                player.odom(1, ROBOT2)
                player.odom(0, player_xy['xy'])
            state['next'] += due / rate

        player_xy = {'xy': flip[0]}
        t_start = time.perf_counter()
        samples, missed = [], 0
        p, alloc_p, q, alloc_q = flip
        target = {p: alloc_p, q: alloc_q}
        while time.perf_counter() - t_start < seconds:
            session.spin_for(0.15, flood, period=0.001)
            xy = q if player_xy['xy'] == p else p
            player_xy['xy'] = xy
            sample = probe(session, lambda: player.odom(0, xy), lambda a: a == target[xy],
                           flood)
            if sample is None:
                missed += 1
            else:
                samples.append(sample)
        elapsed = time.perf_counter() - t_start
        sent = sum(player.sent) - sent0
        # Let the last diagnostics (published at every regular decision) arrive.
        session.spin_for(0.5, lambda: None)
        received = int(player.diag['odom_received']) - received0
        timer = int(player.diag['timer_decisions']) - timer0
        return {'rate_per_agent': rate, 'seconds': elapsed, 'sent': sent,
                'sent_per_s': sent / elapsed, 'processed': received,
                'processed_per_s': received / elapsed,
                'processed_pct': 100.0 * received / max(sent, 1),
                'timer_decisions': timer, 'expected_timer_decisions': 10.0 * (elapsed + 0.5),
                'rejected_flood': int(player.diag.get('rejected/robot1/odom:flood', 0)),
                'probe_latency': {**summarize(samples), 'missed': missed}}
    finally:
        session.close()


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--missions', type=int, default=20)
    parser.add_argument('--sim-runs', type=int, default=20,
                        help='simulator runs (wander seeds) per mission')
    parser.add_argument('--scale', type=float, default=1.0,
                        help='time scale of the parity runs (1 = the real defaults)')
    parser.add_argument('--probes', type=int, default=200)
    parser.add_argument('--rate', type=float, default=1000.0,
                        help='odometry messages/s per agent in the throughput run')
    parser.add_argument('--seconds', type=float, default=5.0)
    parser.add_argument('--policy-file', default='')
    parser.add_argument('--skip', nargs='*', default=(),
                        choices=('parity', 'greedy', 'latency', 'throughput'))
    parser.add_argument('--json', default='')
    parser.add_argument('--workdir', default='/tmp/bench_ros')
    parser.add_argument('--echo-node', choices=('events', 'single'), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.echo_node:
        return echo_node(args.echo_node)
    workdir = Path(args.workdir)
    workdir.mkdir(parents=True, exist_ok=True)

    def log(line):
        print(line, flush=True)

    policy_path, policy = resolve_policy(args.policy_file)
    report = {'policy_file': str(policy_path)}
    log(f'policy {policy_path}')
    if 'parity' not in args.skip:
        log(f'== parity: {args.missions} missions, time scale {args.scale}')
        runs = [('learned', policy, ['-p', f'policy_file:={policy_path}'])]
        if 'greedy' not in args.skip:
            runs.append(('greedy', GreedyPolicy(), ['-p', 'policy:=greedy']))
        report['parity'] = []
        for name, pol, extra in runs:
            res = parity(name, pol, extra, args.missions, args.scale, args.sim_runs, log)
            report['parity'].append(res)
            log(f'parity {name}: ROS {res["ros_mean_steps"]:.2f} steps '
                f'({res["ros_mean_time_steps"]:.2f} by time), sim {res["sim_mean_steps"]:.2f}: '
                f'{res["diff_pct"]:+.1f}% ({res["diff_time_pct"]:+.1f}% by time), '
                f'{res["complete"]}/{res["missions"]} complete -> '
                f'{"PASS" if res["pass"] else "FAIL"} (<= 15%)')
    flip = find_flip(policy)
    log(f'flip: robot1 at {flip[0]} -> {flip[1]}, at {tuple(round(v, 2) for v in flip[2])} '
        f'-> {flip[3]}')
    if 'latency' not in args.skip:
        report['latency'] = {}
        for kind in ('events', 'single'):
            res = latency(kind, policy_path, flip, args.probes, workdir, log)
            report['latency'][kind] = res
            for name, s in res.items():
                ok = s.get('n') and s['median_ms'] <= 1.0 and s['p99_ms'] <= 20.0
                log(f'latency executor={kind:6s} {name:10s}: n={s.get("n", 0)} odom-in to '
                    f'allocation-out median {s.get("median_ms", math.nan):.3f} ms, p99 '
                    f'{s.get("p99_ms", math.nan):.3f} ms, max {s.get("max_ms", math.nan):.2f} '
                    f'ms (round trip median {s.get("rtt_median_ms", math.nan):.3f} ms, p99 '
                    f'{s.get("rtt_p99_ms", math.nan):.3f} ms), missed {s["missed"]}'
                    + (f'; inside the planner median {s["inside_median"]:.3f} ms, p99 '
                       f'{s["inside_p99"]:.3f} ms' if 'inside_median' in s else '')
                    + ('' if name == 'echo_floor' else f' -> {"PASS" if ok else "FAIL"}'))
    if 'throughput' not in args.skip:
        res = throughput(policy_path, flip, args.rate, args.seconds, workdir, log)
        report['throughput'] = res
        lat = res['probe_latency']
        ok = (res['processed_per_s'] >= 1000.0 and lat['missed'] == 0
              and res['timer_decisions'] >= 0.9 * res['expected_timer_decisions'])
        log(f'throughput: sent {res["sent"]} odom in {res["seconds"]:.1f} s '
            f'({res["sent_per_s"]:.0f}/s), planner processed {res["processed"]} '
            f'({res["processed_per_s"]:.0f}/s, {res["processed_pct"]:.1f}%; best-effort sensor '
            f'QoS drops the rest), {res["timer_decisions"]} regular decisions '
            f'(expected ~{res["expected_timer_decisions"]:.0f}), probe latency median '
            f'{lat.get("median_ms", math.nan):.3f} ms p99 {lat.get("p99_ms", math.nan):.3f} ms '
            f'(n={lat.get("n", 0)}, missed {lat["missed"]}) -> {"PASS" if ok else "FAIL"}')
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2, default=float))
    return 0


if __name__ == '__main__':
    sys.exit(main())
