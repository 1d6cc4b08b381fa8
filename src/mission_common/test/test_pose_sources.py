# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Per-agent pose sources: validation, timeouts, conversion of Nav2's amcl_pose."""

import math

from geometry_msgs.msg import PoseWithCovarianceStamped
import pytest

from mission_common.messages import RejectedInput
from mission_common.pose_sources import pose_sources, pose_timeouts, SOURCES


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
