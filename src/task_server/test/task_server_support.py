# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Test support for the task server node: a fake fleet, an operator, mission files, readers.

A :class:`FakeFleet` node stands in for the agents and the planner: it publishes odometry for
every agent at 100 Hz from positions the test sets, allocations (latched) and tasks/add. An
:class:`Operator` node publishes operator commands and reads what the server made of them.
"""

from dataclasses import replace
import json
from pathlib import Path

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.node import Node
from std_msgs.msg import Float32MultiArray, Int32, Int32MultiArray, String, UInt8MultiArray

from mission_common import messages, qos
from mission_common.costs import cost_matrix, CostWeights, coupling_costs
from mission_common.mission import Mission, mission_from_dict, save_mission
from mission_common.testing import spin_until, wait_for_message
from mission_common.topics import OPERATOR_STATE
from task_server.operator_topics import COMMAND_TOPICS

# The package's own config folder (colcon runs the tests from the package's source folder).
CONFIG = Path(__file__).resolve().parents[1] / 'config'
MISSIONS = CONFIG / 'missions'


class FakeFleet(Node):
    """Agents' odometry (100 Hz, from ``xy``) and the planner's allocations, for tests."""

    def __init__(self, agents, xy, frame_id='map', **kwargs):
        super().__init__('fake_fleet', **kwargs)
        self.agents = list(agents)
        self.xy = {name: tuple(p) for name, p in zip(agents, xy)}
        self.frame = frame_id
        self.running = True
        self.odom_pubs = {a: self.create_publisher(Odometry, f'{a}/odom', qos.SENSOR)
                          for a in agents}
        self.alloc_pub = self.create_publisher(Int32MultiArray, 'allocations', qos.LATCHED)
        self.add_pub = self.create_publisher(PoseStamped, 'tasks/add', qos.RELIABLE)
        self.create_timer(0.01, self.tick)

    def tick(self):
        if self.running:
            for a in self.agents:
                self.send_odom(a, *self.xy[a])

    def send_odom(self, agent, x, y, frame=None):
        self.odom_pubs[agent].publish(messages.odometry_msg(
            x, y, 0.0, 0.0, self.frame if frame is None else frame, 'base_link',
            self.get_clock().now().to_msg()))

    def allocate(self, alloc):
        self.alloc_pub.publish(messages.allocation_msg(alloc))


def write_mission(path, agents, tasks, world_size=4.0):
    save_mission(mission_from_dict({'world_size': world_size, 'agents': agents,
                                    'tasks': tasks}), path)
    return str(path)


def expected_costs(mission: Mission, agent_xy, *, radius=0.05, done=None, t=0.0,
                   dwell_done=None, weights=CostWeights()):
    """Compute the core cost model for a mission as the server sees it (minimum radius)."""
    mission = mission.with_tasks(replace(k, radius=max(k.radius, radius))
                                 for k in mission.tasks)
    m = len(mission.tasks)
    done = np.zeros(m, bool) if done is None else np.asarray(done)
    return cost_matrix(np.asarray(agent_xy, float), mission.task_arrays(), done, t=t,
                       dwell_done=dwell_done, coupling=coupling_costs(mission), weights=weights)


def costs_of(msg):
    n, m = msg.layout.dim[0].size, msg.layout.dim[1].size
    return np.asarray(msg.data, dtype=float).reshape(n, m)


def status_of(msg):
    return list(bytes(msg.data))


def latest(executor, node, msg_type, topic, predicate=None, timeout_sec=5.0, q=qos.LATCHED):
    msg = wait_for_message(executor, node, msg_type, topic, q, predicate, timeout_sec)
    assert msg is not None, f'no {topic} message' + (' matching' if predicate else '')
    return msg


def wait_status(executor, node, predicate, timeout_sec=5.0):
    return status_of(latest(executor, node, UInt8MultiArray, 'tasks/status',
                            lambda m: predicate(status_of(m)), timeout_sec))


def write_plain_mission(folder: Path) -> str:
    """Write a two-agent, three-task mission without constraints; return its path."""
    return write_mission(folder / 'plain.yaml',
                         [{'name': 'robot1', 'x': 0.0, 'y': 0.0},
                          {'name': 'robot2', 'x': 4.0, 'y': 4.0}],
                         [{'x': 1.0, 'y': 1.0}, {'x': 3.0, 'y': 3.0}, {'x': 2.0, 'y': 0.5}])


class Operator(Node):
    """Publishes operator commands (one publisher per command topic) for tests."""

    def __init__(self, **kwargs):
        super().__init__('operator', **kwargs)
        self.pubs = {kind: self.create_publisher(topic.msg_type, topic.name, topic.qos)
                     for topic, kind in COMMAND_TOPICS}

    def message(self, kind, *values):
        """Return the message of ``kind`` carrying ``values`` (as the topic table says)."""
        if kind == 'cancel':
            return Int32(data=int(values[0]))
        if kind == 'priority':
            return Float32MultiArray(data=[float(v) for v in values])
        return Int32MultiArray(data=[int(v) for v in values])

    def send(self, executor, kind, *values, msg=None):
        """Publish one command once the server subscribes; return the state that reports it.

        The server reports every command on the latched ``operator/state``: wait for the
        report of this one (the next ``seq``).
        """
        pub = self.pubs[kind]
        assert spin_until(executor, lambda: pub.get_subscription_count() > 0)
        state = operator_state(executor, self)
        seq = 0 if state['last'] is None else state['last']['seq']
        pub.publish(self.message(kind, *values) if msg is None else msg)
        return operator_state(executor, self, lambda s: s['last'] is not None
                              and s['last']['seq'] == seq + 1)


def operator_state(executor, node, predicate=None, timeout_sec=5.0) -> dict:
    """Return the next ``operator/state`` (parsed JSON) that satisfies ``predicate``."""
    msg = latest(executor, node, String, OPERATOR_STATE.name,
                 None if predicate is None else lambda m: predicate(json.loads(m.data)),
                 timeout_sec)
    return json.loads(msg.data)


def wait_costs(executor, node, predicate, timeout_sec=5.0):
    """Return the next ``tasks/costs`` matrix that satisfies ``predicate``."""
    return costs_of(latest(executor, node, Float32MultiArray, 'tasks/costs',
                           lambda m: predicate(costs_of(m)), timeout_sec))
