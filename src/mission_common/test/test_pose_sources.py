# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Per-agent pose sources: validation, timeouts, conversion of Nav2's amcl_pose, raw odometry."""

import math

from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import Odometry
import pytest

from mission_common import messages, qos
from mission_common.input_guard import InputGuard
from mission_common.messages import RejectedInput
from mission_common.pose_sources import pose_sources, pose_timeouts, SOURCES, subscribe_poses
from mission_common.testing import spin_until


def test_empty_means_odom_for_every_agent():
    assert [s.name for s in pose_sources((), 3)] == ['odom'] * 3
    assert [s.topic.of('/robot1') for s in pose_sources(('odom', 'amcl_pose'), 2)] == [
        '/robot1/odom', '/robot1/amcl_pose']


@pytest.mark.parametrize('names', [('odom',), ('odom', 'odom', 'odom'), ('odom', 'tf')])
def test_wrong_count_or_unknown_source_is_refused(names):
    with pytest.raises(ValueError, match='pose.source'):
        pose_sources(names, 2)


def test_amcl_agents_have_their_own_timeout():
    sources = pose_sources(('odom', 'amcl_pose'), 2)
    assert pose_timeouts(sources, 1.0, 5.0).tolist() == [1.0, 5.0]
    assert pose_timeouts(sources, 1.0, 0.0).tolist() == [1.0, math.inf]


def test_amcl_pose_is_converted_and_checked():
    msg = PoseWithCovarianceStamped()
    msg.header.frame_id = 'map'
    msg.pose.pose.position.x, msg.pose.pose.position.y = 1.5, -2.0
    msg.pose.pose.orientation.w = 1.0
    assert SOURCES['amcl_pose'].convert(msg, 'map') == (1.5, -2.0)
    with pytest.raises(RejectedInput, match='wrong_frame_id'):
        SOURCES['amcl_pose'].convert(msg, 'odom')
    msg.pose.pose.position.x = math.nan
    with pytest.raises(RejectedInput, match='non_finite_pose'):
        SOURCES['amcl_pose'].convert(msg, 'map')


class Lines:
    def __init__(self):
        self.lines = []

    def warning(self, text):
        self.lines.append(text)


def test_odometry_is_taken_raw_and_bad_bytes_are_counted(make_node, executor):
    node = make_node('pose_reader')
    sender = make_node('odom_sender')
    guard = InputGuard(Lines())
    got = []

    def on_pose(i, msg):
        got.append((i, type(msg), guard.check(topics[i], sources[i].convert, msg, 'map')))

    sources = pose_sources(('odom', 'amcl_pose'), 2)
    topics = subscribe_poses(node, ('/r1', '/r2'), sources, on_pose)
    assert topics == ['/r1/odom', '/r2/amcl_pose']
    pub = sender.create_publisher(Odometry, '/r1/odom', qos.RELIABLE)
    assert spin_until(executor, lambda: pub.get_subscription_count() > 0, 5.0)
    # A real message (rclpy serialises it), then bytes a raw publisher may send.
    pub.publish(messages.odometry_msg(1.5, 2.5, 0.3, 1.0, 'map', 'base_link',
                                      Time(sec=3, nanosec=4)))
    assert spin_until(executor, lambda: got, 5.0)
    assert got == [(0, bytes, (1.5, 2.5))]
    pub.publish(b'\x00\x01\x00\x00not odometry at all')
    assert spin_until(executor, lambda: len(got) == 2, 5.0)
    assert got[1] == (0, bytes, None)
    assert guard.rejected == {'/r1/odom:malformed_message': 1}
