# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""What the in-process ROS mission benches share: timed allocations, a mission's time, teardown.

A module of the benches (not a bench itself): ``bench_fleet_ros``, ``bench_maps_ros`` and
``bench_stuck`` run their nodes in one private context and executor.
"""

import math
import time

import numpy as np
import rclpy
from std_msgs.msg import Int32MultiArray

from mission_common import qos
from mission_planner.learning.simulator import count_dual


def record_allocations(probe) -> list:
    """Return the list ``probe`` appends ``(monotonic time, allocation)`` to (latched)."""
    allocs = []
    probe.create_subscription(Int32MultiArray, 'allocations', lambda msg: allocs.append(
        (time.monotonic(), list(msg.data))), qos.LATCHED)
    return allocs


def mission_seconds(allocs, complete: bool, end: float) -> tuple[float, int]:
    """Return ``(seconds from the first allocation of a task to end, dual allocations)``.

    The seconds are nan for a mission that did not complete or never allocated.
    """
    first = next((at for at, a in allocs if any(j >= 0 for j in a)), None)
    dual = sum(int(count_dual(np.asarray(a))) for _, a in allocs)
    return (end - first if complete and first is not None else math.nan), dual


def tear_down(executor, nodes, context) -> None:
    """Remove and destroy ``nodes``, then shut the executor and ``context`` down."""
    for node in nodes:
        executor.remove_node(node)
        node.destroy_node()
    executor.shutdown()
    rclpy.try_shutdown(context=context)
