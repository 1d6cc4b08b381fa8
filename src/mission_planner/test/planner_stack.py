# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The planner node's test stack: a fake task server and agents, and the planner under test.

A fake stack node stands in for the task server and the agents: it publishes the latched task
topics and odometry for every live agent at 50 Hz from positions the test sets, and records
what the planner publishes (allocations, goal poses, markers, diagnostics). Rates are high
(decision_rate 20 Hz) so every test takes a fraction of a second of ROS time.

A test module makes its fixtures of :func:`stack_factory` and :func:`policy_for_tests`.
"""

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray, PoseStamped
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Float32MultiArray, Int32MultiArray, UInt8MultiArray
from visualization_msgs.msg import MarkerArray

from mission_common import messages, qos
from mission_planner.learning.policy_file import DEFAULT_ENCODING, save_policy, shipped_policy_path
from mission_planner.node.planner_node import Planner
from planner_helpers import AGENTS, distance_costs, TASKS

FAST = {'decision_rate': 20.0, 'odom_timeout': 0.3, 'goal_retry_s': 0.3, 'policy': 'greedy'}


def overrides(**values):
    return [Parameter(k, value=v) for k, v in {**FAST, **values}.items()]


def stamp():
    return Time()


def odom(x, y, frame='map'):
    return messages.odometry_msg(x, y, 0.0, 0.0, frame, 'base_link', stamp())


class FakeStack(Node):
    """Task topics (latched), odometry of the live agents at 50 Hz, and recorders."""

    def __init__(self, agents=AGENTS, **kwargs):
        super().__init__('fake_stack', **kwargs)
        self.agents = list(agents)
        self.xy = {a: None for a in self.agents}
        self.live = set(self.agents)
        self.task_xy = TASKS
        self._pub_poses = self.create_publisher(PoseArray, 'tasks/poses', qos.LATCHED)
        self._pub_costs = self.create_publisher(Float32MultiArray, 'tasks/costs', qos.LATCHED)
        self._pub_status = self.create_publisher(UInt8MultiArray, 'tasks/status', qos.LATCHED)
        self._pub_odom = {a: self.create_publisher(Odometry, f'{a}/odom', qos.SENSOR)
                          for a in self.agents}
        self.allocs, self.goals, self.diags, self.markers = [], {a: [] for a in agents}, [], []
        self._subs = [
            self.create_subscription(Int32MultiArray, 'allocations',
                                     lambda m: self.allocs.append(list(m.data)), qos.LATCHED),
            self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag,
                                     qos.RELIABLE),
            self.create_subscription(MarkerArray, 'mission/markers', self.markers.append,
                                     qos.RELIABLE),
        ] + [self.create_subscription(PoseStamped, f'{a}/goal_pose',
                                      lambda m, a=a: self.goals[a].append(m), qos.RELIABLE)
             for a in self.agents]
        self._odom_timer = self.create_timer(0.02, self._tick)

    def _on_diag(self, msg):
        for status in msg.status:
            if status.name.startswith('planner'):
                self.diags.append({kv.key: kv.value for kv in status.values} | {
                    '_level': status.level, '_message': status.message})

    def _tick(self):
        for a in self.live:
            if self.xy[a] is not None:
                self._pub_odom[a].publish(odom(*self.xy[a]))

    def send_odom(self, agent, msg):
        self._pub_odom[agent].publish(msg)

    def publish_tasks(self, task_xy=TASKS, status=None, costs=None):
        self.task_xy = np.asarray(task_xy, dtype=float)
        m = len(self.task_xy)
        self._pub_poses.publish(messages.pose_array_msg(self.task_xy, 'map', stamp()))
        self.publish_status([0] * m if status is None else status)
        self.publish_costs(costs)

    def publish_costs(self, costs=None):
        if costs is None:
            costs = distance_costs([self.xy[a] for a in self.agents], self.task_xy)
        self._pub_costs.publish(messages.cost_matrix_msg(np.asarray(costs, dtype=float)))

    def publish_status(self, status):
        self._pub_status.publish(messages.status_msg(np.asarray(status, dtype=np.uint8)))

    def raw(self, topic, msg):
        pub = {'tasks/poses': self._pub_poses, 'tasks/costs': self._pub_costs,
               'tasks/status': self._pub_status}[topic]
        pub.publish(msg)

    def move(self, agent, xy, costs=True):
        self.xy[agent] = tuple(float(v) for v in xy)
        if costs and all(self.xy[a] is not None for a in self.agents):
            self.publish_costs()

    @property
    def last_alloc(self):
        return self.allocs[-1] if self.allocs else None

    @property
    def last_diag(self):
        return self.diags[-1] if self.diags else {}


def no_dual(alloc):
    taken = [j for j in alloc if j >= 0]
    return len(taken) == len(set(taken))


def stack_factory(ros_context, executor):
    """Yield ``stack(planner_overrides..., positions=...)`` -> (planner, fake).

    The ``stack`` fixture of the planner node's tests: every node is destroyed afterwards,
    and no allocation a fake stack saw may be a dual allocation.
    """
    made = []

    def factory(positions=((0.5, 0.5), (3.5, 3.5)), tasks=TASKS, publish=True, start=True,
                **params):
        fake = FakeStack(context=ros_context)
        executor.add_node(fake)
        made.append(fake)
        for a, xy in zip(AGENTS, positions):
            fake.move(a, xy, costs=False)
        if publish:
            fake.publish_tasks(tasks)
        planner = None
        if start:
            planner = Planner(context=ros_context, parameter_overrides=overrides(**params))
            executor.add_node(planner)
            made.append(planner)
        return planner, fake

    def stop(node):
        made.remove(node)
        executor.remove_node(node)
        node.destroy_node()

    factory.stop = stop
    factory.add = lambda node: (executor.add_node(node), made.append(node))
    try:
        yield factory
    finally:
        fakes = [n for n in made if isinstance(n, FakeStack)]
        for node in reversed(made):
            executor.remove_node(node)
            node.destroy_node()
        for fake in fakes:
            assert all(no_dual(a) for a in fake.allocs), fake.allocs


def policy_for_tests(tmp_path_factory):
    """Return the path of the shipped 2 x 3 policy, or of one trained here if none is shipped."""
    path = shipped_policy_path(2, 3, DEFAULT_ENCODING)
    if path is not None:
        return path
    # Deferred: the trainer is only needed (and slow to import) when no policy is shipped.
    from mission_planner.learning.qlearning import QLearningConfig, train
    cfg = QLearningConfig(n_agents=2, n_tasks=3, encoding=DEFAULT_ENCODING,
                          total_steps=300_000, mask_idle=True)
    out = tmp_path_factory.mktemp('policy') / f'{DEFAULT_ENCODING}_2x3.npz'
    return save_policy(out, train(cfg).policy(), training=cfg.to_dict())
