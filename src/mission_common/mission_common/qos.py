# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The QoS profiles of every topic in the stack, defined once (used by :mod:`.topics`)."""

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    qos_profile_sensor_data,
    QoSProfile,
    ReliabilityPolicy,
)

#: Task poses, cost matrix, task status, allocations: a late joiner gets the last value.
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Odometry: best effort, matches both best-effort and reliable publishers (Nav2 robots).
SENSOR = qos_profile_sensor_data
#: Goal poses, added tasks, markers, diagnostics: reliable and volatile, like Nav2's goal_pose
#: and RViz's default subscription.
RELIABLE = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)

#: Profile name -> profile, as docs/design.md names them.
PROFILES = {'latched': LATCHED, 'sensor': SENSOR, 'reliable': RELIABLE}
