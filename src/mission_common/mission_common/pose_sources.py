# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Where each agent's map pose comes from: its odometry, or Nav2's localisation.

``odom`` is ``<agent>/odom`` (nav_msgs/Odometry, its pose already in the map frame: the
simulated agents, or a relay). ``amcl_pose`` is ``<agent>/amcl_pose``
(geometry_msgs/PoseWithCovarianceStamped in the map frame), what a Nav2 robot publishes. AMCL
publishes only when the robot has moved, so an ``amcl_pose`` agent has a timeout of its own
(:func:`pose_timeouts`); its QoS is Nav2's (reliable, transient local), so the last pose of a
robot standing still arrives too.
"""

from dataclasses import dataclass
import math
from typing import Callable

import numpy as np

from mission_common.fleet import per_agent_choices
from mission_common.messages import xy_from_odometry, xy_from_pose_with_covariance
from mission_common.node_params import param
from mission_common.topics import AMCL_POSE, ODOM, Topic


@dataclass(frozen=True)
class PoseSource:
    """A kind of pose input: its topic and the conversion ``convert(msg, frame_id) -> (x, y)``."""

    name: str
    topic: Topic
    convert: Callable


SOURCES = {source.name: source for source in (
    PoseSource('odom', ODOM, xy_from_odometry),
    PoseSource('amcl_pose', AMCL_POSE, xy_from_pose_with_covariance),
)}


def pose_sources(names, n_agents: int) -> tuple[PoseSource, ...]:
    """Return the source of each agent: ``names`` one per agent, or empty for all ``odom``.

    :raises ValueError: a wrong count or an unknown source name.
    """
    names = per_agent_choices(names, n_agents, 'odom', SOURCES, 'pose source', 'pose_sources')
    return tuple(SOURCES[name] for name in names)


def pose_timeouts(sources, odom_timeout: float, amcl_pose_timeout: float) -> np.ndarray:
    """``(n,)`` seconds after which each agent's last pose is stale (0 for amcl = never)."""
    amcl = amcl_pose_timeout if amcl_pose_timeout > 0 else math.inf
    return np.array([amcl if s.name == 'amcl_pose' else odom_timeout for s in sources])


def subscribe_poses(node, agents, sources, callback) -> list[str]:
    """Subscribe ``callback(i, msg)`` to every agent's pose topic; return the topic names.

    Odometry is taken raw: ``msg`` is then the message's CDR bytes, which the source's
    ``convert`` (:func:`~mission_common.messages.xy_from_odometry`) reads without building the
    Python message (odometry is the stack's one high-rate input: this more than doubles the
    messages a node takes in per second). ``amcl_pose`` arrives as the message.
    """
    topics = [source.topic.of(agent) for agent, source in zip(agents, sources)]
    for i, (topic, source) in enumerate(zip(topics, sources)):
        node.create_subscription(source.topic.msg_type, topic,
                                 lambda msg, i=i: callback(i, msg), source.topic.qos,
                                 raw=source.topic is ODOM)
    return topics


def pose_sources_param():
    """Declare the ``pose_sources`` parameter field (every node that reads agent poses has it)."""
    return param((), "per agent, in agents order: 'odom' (nav_msgs/Odometry in the map frame) "
                 "or 'amcl_pose' (Nav2's PoseWithCovarianceStamped); empty = odom for all",
                 read_only=True)


def amcl_pose_timeout_param():
    """Declare the ``amcl_pose_timeout`` parameter field (see :func:`pose_timeouts`)."""
    return param(0.0, 'seconds after which an amcl_pose agent without a new pose is stale; '
                 '0 = never (AMCL publishes only when the robot moves: an idle robot is silent; '
                 "one with a goal that sends no pose is stuck after the planner's "
                 'stuck_timeout_s)')
