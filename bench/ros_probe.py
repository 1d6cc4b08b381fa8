"""Shared by the ROS benchmarks: a planner in its own process and a player node that times it.

:class:`Player` plays task server and agents for a planner in another process (latched task
topics, odometry) and records what the planner publishes (allocations with their DDS source
timestamps, every ``/diagnostics`` status). :class:`Session` runs one planner process (or the
trivial echo node, the floor of this machine) beside a player on an executor of this process.
:func:`probe` times one odometry message to the allocations message it causes.

Used by ``bench_ros.py`` and ``bench_odom_throughput.py``; ``python bench/ros_probe.py
--echo-node events`` is the echo node those start.
"""

import argparse
import os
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
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import Float32MultiArray, Int32MultiArray, UInt8MultiArray

from mission_common import messages, qos
from mission_common.node_main import make_executor
from ros_helpers import child_env

PACKAGES = ('mission_common', 'task_server', 'agent_sim', 'mission_planner')


def distance_costs(agent_xy, tasks):
    """Return the ``(n, m)`` distances from the agents at ``agent_xy`` to ``tasks``."""
    d = np.asarray(agent_xy, dtype=float)[:, None, :] - np.asarray(tasks)[None, :, :]
    return np.sqrt((d * d).sum(-1))


class Player(Node):
    """Task server and agents for a planner in another process; times probes.

    :param agents: agent names (the planner's ``agents``), in cost-matrix row order.
    :param tasks: ``(m, 2)`` task positions.
    :param own_odom: subscribe to the agents' odometry too (``True``: all, or the names of
        some), for the DDS source timestamps of probe odometry this node publishes.
    """

    def __init__(self, context, agents, tasks, own_odom=True):
        super().__init__('bench_player', context=context)
        self.agents = tuple(agents)
        self.tasks = np.asarray(tasks, dtype=float)
        self._pub_poses = self.create_publisher(PoseArray, 'tasks/poses', qos.LATCHED)
        self._pub_costs = self.create_publisher(Float32MultiArray, 'tasks/costs', qos.LATCHED)
        self._pub_status = self.create_publisher(UInt8MultiArray, 'tasks/status', qos.LATCHED)
        self._pub_odom = [self.create_publisher(Odometry, f'{a}/odom', qos.SENSOR)
                          for a in self.agents]
        self.alloc = None
        self.alloc_at = 0.0
        self.alloc_source_ns = 0
        self.allocs = 0
        self.diag = {}
        #: every planner status received: ``(header stamp in s, {key: value})``.
        self.diag_log = []
        self._subs = [
            self.create_subscription(Int32MultiArray, 'allocations', self._on_alloc,
                                     qos.LATCHED),
            self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag,
                                     qos.RELIABLE)]
        self.sent = [0] * len(self.agents)
        #: stamp.sec of the next odometry published (0 = background); its DDS source timestamp.
        self.tag = 0
        self.tag_source_ns = {}
        if own_odom:  # DDS source timestamps of our own probe odometry
            mine = self.agents if own_odom is True else tuple(own_odom)
            self._subs += [self.create_subscription(Odometry, f'{a}/odom', self._on_own_odom,
                                                    qos.SENSOR) for a in mine]

    def _on_own_odom(self, msg, info):
        if msg.header.stamp.sec:
            self.tag_source_ns[msg.header.stamp.sec] = info['source_timestamp']

    def _on_alloc(self, msg, info):
        if len(msg.data) != len(self.agents):
            return  # another planner (a test on the same ROS_DOMAIN_ID)
        self.alloc_at = time.perf_counter()
        self.alloc_source_ns = info['source_timestamp']
        self.alloc = tuple(msg.data)
        self.allocs += 1

    def _on_diag(self, msg):
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if (status.name.startswith('planner')
                    and len(values.get('allocation', '').split()) == len(self.agents)):
                self.diag = values
                self.diag_log.append((stamp, values))

    def publish_tasks(self, agent_xy):
        """Publish the task topics, costs as distances from the agents at ``agent_xy``."""
        m = len(self.tasks)
        self._pub_poses.publish(messages.pose_array_msg(self.tasks, 'map', Time()))
        self._pub_costs.publish(messages.cost_matrix_msg(distance_costs(agent_xy, self.tasks)))
        self._pub_status.publish(messages.status_msg(np.zeros(m, dtype=np.uint8)))

    def odom(self, i, xy):
        self._pub_odom[i].publish(messages.odometry_msg(xy[0], xy[1], 0.0, 0.0, 'map',
                                                        'base_link', Time(sec=self.tag)))
        self.tag = 0
        self.sent[i] += 1


def planner_command(executor_kind, params):
    """Return the command line of a planner process with ``params`` (name -> value)."""
    args = [sys.executable, '-m', 'mission_planner.node.planner_node', '--executor', executor_kind,
            '--ros-args']
    for k, v in params.items():
        args += ['-p', f'{k}:={v}']
    return args


def echo_command(executor_kind):
    """Return the command line of the echo node (odometry in, allocations out, no work)."""
    return [sys.executable, str(Path(__file__).resolve()), '--echo-node', executor_kind]


def start_process(args, log_path, src=None):
    """Start ``args`` with the source-tree environment, output to ``log_path``.

    :param src: another ``src`` directory whose packages come first (a patched copy).
    """
    env = child_env()
    if src:
        paths = [str(Path(src) / p) for p in PACKAGES]
        env['PYTHONPATH'] = os.pathsep.join([*paths, env['PYTHONPATH']])
    out = open(log_path, 'w')
    return subprocess.Popen(args, env=env, stdin=subprocess.DEVNULL, stdout=out,
                            stderr=subprocess.STDOUT), out


class ProbeSession:
    """A private context, its SingleThreadedExecutor and a probe node on it (the fault benches').

    :meth:`close` destroys the probe and shuts the executor and the context down.
    """

    def __init__(self, name: str):
        self.context = Context()
        rclpy.init(context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.probe = Node(name, context=self.context)
        self.executor.add_node(self.probe)

    def close(self) -> None:
        self.executor.remove_node(self.probe)
        self.probe.destroy_node()
        self.executor.shutdown()
        rclpy.try_shutdown(context=self.context)


class Session:
    """A planner process (``command``) and the player node on one executor of this process."""

    def __init__(self, command, log_path, agents, tasks, player_executor='single',
                 own_odom=True, src=None):
        # The player takes message infos (DDS source timestamps): SingleThreadedExecutor (the
        # EventsExecutor of this rclpy has no message-info callbacks).
        self.context = Context()
        rclpy.init(context=self.context)
        self.player = Player(self.context, agents, tasks, own_odom)
        self.executor = make_executor(player_executor, self.context)
        self.executor.add_node(self.player)
        self.proc, self.log = start_process(command, log_path, src)

    def spin_for(self, seconds, every=None, period=0.02):
        """Spin ``seconds``; call ``every()`` each ``period`` (background odometry).

        Without ``every`` it waits for messages up to ``period`` at a time (less CPU).
        """
        end = time.perf_counter() + seconds
        next_at = time.perf_counter()
        step = 0.002 if every is not None else period
        while (now := time.perf_counter()) < end:
            if every is not None and now >= next_at:
                every()
                next_at = now + period
            self.executor.spin_once(timeout_sec=min(step, max(end - now, 0.0)))

    def wait(self, condition, timeout, every=None, step=0.002):
        """Spin until ``condition()``; False after ``timeout`` or when the process ended.

        ``step``: how long one spin may wait for a message (without ``every``).
        """
        end = time.perf_counter() + timeout
        while not condition():
            if time.perf_counter() > end or self.proc.poll() is not None:
                return False
            if every is None:
                self.spin_for(step, period=step)
            else:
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


def echo_node(executor_kind):
    """Answer every robot1/odom with an allocations message, nothing else."""
    rclpy.init()
    node = Node('echo')
    pub = node.create_publisher(Int32MultiArray, 'allocations', qos.LATCHED)
    count = [0]

    def on_odom(msg):
        count[0] += 1
        pub.publish(Int32MultiArray(data=[count[0], 0]))

    node.create_subscription(Odometry, 'robot1/odom', on_odom, qos.SENSOR)
    return spin_node(node, executor_kind)


def spin_node(node, executor_kind: str) -> int:
    """Spin ``node`` (a benchmark's child process) until shutdown or Ctrl-C; return 0."""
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


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--echo-node', choices=('events', 'single'),
                        help='run the echo node on this executor')
    args = parser.parse_args(argv)
    if args.echo_node:
        return echo_node(args.echo_node)
    print('ros_probe.py: helpers of bench_ros.py and bench_odom_throughput.py; nothing to run')
    return 0


if __name__ == '__main__':
    sys.exit(main())
