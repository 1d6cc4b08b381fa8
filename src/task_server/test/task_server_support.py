# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Test support for the task server node: a fake fleet, mission files and topic readers.

A :class:`FakeFleet` node stands in for the agents and the planner: it publishes odometry for
every agent at 100 Hz from positions the test sets, allocations (latched) and tasks/add.
"""

from dataclasses import replace
from pathlib import Path

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.node import Node
from std_msgs.msg import Int32MultiArray, UInt8MultiArray

from mission_common import messages, qos
from mission_common.costs import cost_matrix, CostWeights, coupling_costs
from mission_common.mission import Mission, mission_from_dict, save_mission
from mission_common.testing import wait_for_message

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
