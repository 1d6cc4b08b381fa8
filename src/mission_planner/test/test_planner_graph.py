# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The planner node's graph checks: other allocations publishers, stale latched task data.

The fake task server and agents are planner_stack.py; the pure rules are
test_graph_sync.py.
"""

import math
import time

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseArray
import numpy as np
import pytest
from rclpy.node import Node
from std_msgs.msg import (
    Float32MultiArray,
    Float64MultiArray,
    Int32MultiArray,
    String,
    UInt8MultiArray,
)

from mission_common import messages, qos
from mission_common.operator_state import OperatorState, state_message
from mission_common.task_windows import windows_msg
from mission_common.testing import spin_until
from planner_helpers import AGENTS, distance_costs
from planner_stack import stack_factory, stamp

# The fake stack of planner_stack.py, as this module's fixture.
stack = pytest.fixture(stack_factory, name='stack')
OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR
#: What a graph check must see within (the issue's bound; checks run once a second), and the
#: bound of every other wait here: on a loaded machine the one executor runs late.
WITHIN_S = 10.0
#: Odometry timeout of the tests that follow one publisher's allocations: longer than any gap
#: a loaded machine puts between two odometry callbacks, so no agent goes stale and the
#: planner never publishes an allocation of its own that the test did not ask for.
STEADY_ODOM_TIMEOUT = 5.0
#: Seconds the executor stalls in the test of another allocations publisher (a loaded machine:
#: longer than the odometry timeout of planner_stack's FAST settings).
STALL_S = 1.0
#: Another mission's tasks: five of them.
OTHER_TASKS = np.array([[0.2, 0.2], [0.4, 3.8], [3.8, 0.4], [2.0, 2.0], [1.0, 3.0]])


class OtherTaskServer(Node):
    """Another mission's task server on the same domain: latched task topics of its own."""

    def __init__(self, task_xy=OTHER_TASKS, topics=('poses', 'costs', 'status'), **kwargs):
        super().__init__('other_task_server', **kwargs)
        m = len(task_xy)
        samples = {
            'poses': (PoseArray, messages.pose_array_msg(task_xy, 'map', stamp())),
            'costs': (Float32MultiArray, messages.cost_matrix_msg(
                distance_costs(((2.0, 2.0), (2.0, 2.0)), task_xy))),
            'status': (UInt8MultiArray, messages.status_msg(np.zeros(m, dtype=np.uint8))),
        }
        self.pubs = []
        for topic in topics:
            msg_type, msg = samples[topic]
            pub = self.create_publisher(msg_type, f'tasks/{topic}', qos.LATCHED)
            pub.publish(msg)
            self.pubs.append(pub)


def level_is(fake, level, text=''):
    diag = fake.last_diag
    return diag.get('_level') == level and text in diag.get('_message', '')


def test_another_allocations_publisher_is_an_error_until_it_goes(stack, executor, capfd):
    planner, fake = stack(livelock_steps=0, odom_timeout=STEADY_ODOM_TIMEOUT)
    assert spin_until(executor, lambda: fake.last_alloc == [0, 1] and level_is(fake, OK), WITHIN_S)
    # A node with the planner's own name: only the endpoint gid tells the two apart.
    rogue = Node('planner', context=planner.context)
    stack.add(rogue)
    rogue.create_publisher(Int32MultiArray, 'allocations', qos.LATCHED).publish(
        messages.allocation_msg([-1, -1]))
    # A loaded machine, as a full suite run makes it: the one executor stalls for a while.
    stall = rogue.create_timer(0.05, lambda: (stall.cancel(), time.sleep(STALL_S)))
    found = '1 other publishers on /allocations (at most 0 expected): /planner'
    assert spin_until(executor, lambda: level_is(fake, ERROR, found), WITHIN_S), fake.last_diag
    assert fake.last_diag['other_allocation_publishers'] == '/planner'
    log = capfd.readouterr().err
    assert log.count(found) == 1, log
    # The task server and the agents follow the last message: the rogue's.
    assert spin_until(executor, lambda: fake.last_alloc == [-1, -1], WITHIN_S)
    stack.stop(rogue)
    assert spin_until(executor, lambda: level_is(fake, OK), WITHIN_S), fake.last_diag
    assert fake.last_diag['other_allocation_publishers'] == ''
    # ... until the planner says its own allocation again (it has not changed, so only the
    # rogue's going makes it publish).
    assert spin_until(executor, lambda: fake.last_alloc == [0, 1], WITHIN_S), fake.last_alloc
    log = capfd.readouterr().err
    assert '/allocations: back to 0 other publishers' in log
    assert 'allocation re-published: the other publishers are gone' in log


def test_a_vanished_latched_publisher_is_resynced_from_the_one_that_remains(
        stack, executor, capfd):
    planner, fake = stack(livelock_steps=0)
    assert spin_until(executor, lambda: fake.last_alloc == [0, 1], WITHIN_S)
    other = OtherTaskServer(context=planner.context)
    stack.add(other)
    # Its latched samples are the newest complete set: the planner takes its five tasks.
    assert spin_until(executor, lambda: planner.core.n_tasks == 5, WITHIN_S)
    stack.stop(other)
    # Nothing the real task server sends changes (nobody moves): only a re-sync brings it back.
    assert spin_until(executor, lambda: planner.core.n_tasks == 3, WITHIN_S), planner.core.n_tasks
    np.testing.assert_array_equal(planner.core.snapshot.xy, fake.task_xy)
    assert spin_until(executor, lambda: fake.last_alloc == [0, 1], WITHIN_S), fake.allocs
    assert spin_until(executor, lambda: int(fake.last_diag.get('task_resyncs', 0)) >= 1, WITHIN_S)
    assert 'other_task_server stopped publishing tasks/' in fake.last_diag['task_resync_reason']
    log = capfd.readouterr().err
    assert 're-synchronising the task topics from the publishers that remain: ' in log, log


def test_disagreeing_task_topics_warn_and_resync_after_the_timeout(stack, executor, capfd):
    planner, fake = stack(resync_timeout=0.5, livelock_steps=0)
    assert spin_until(executor, lambda: fake.last_alloc == [0, 1] and level_is(fake, OK), WITHIN_S)
    # Only poses of four tasks: the topics disagree, the snapshot stays the consistent one.
    other = OtherTaskServer(OTHER_TASKS[:4], topics=('poses',), context=planner.context)
    stack.add(other)
    assert spin_until(executor, lambda: level_is(fake, WARN, 'task topics disagree: '
                                                             'tasks/poses 4, tasks/costs 3'),
                      WITHIN_S), fake.last_diag
    assert 'tasks/poses has 2 publishers' in fake.last_diag['_message']
    assert planner.core.n_tasks == 3
    assert spin_until(executor, lambda: 'disagree' in fake.last_diag.get('task_resync_reason',
                                                                         ''), WITHIN_S)
    assert 'for more than 0.5 s' in fake.last_diag['task_resync_reason']
    assert 'task topics disagree' in capfd.readouterr().err
    stack.stop(other)
    assert spin_until(executor, lambda: level_is(fake, OK), WITHIN_S), fake.last_diag
    assert planner.core.n_tasks == 3 and planner.core.task_topic_counts() == (3, 3, 3)


def test_a_forged_operator_state_and_windows_are_rejected_while_their_publisher_is_there(
        stack, executor, capfd):
    """A second publisher of the latched operator/state or tasks/windows is not believed.

    The forged state pins robot1 to task 0 and forbids robot2 every task; the forged windows
    start the mission at 0 with every deadline at 1 s (every task late).
    """
    planner, fake = stack(livelock_steps=0, odom_timeout=STEADY_ODOM_TIMEOUT)
    assert spin_until(executor, lambda: fake.last_alloc == [0, 1] and level_is(fake, OK),
                      WITHIN_S)
    # The task server's state and windows: nothing commanded, no deadlines, started now.
    server = Node('task_server', context=planner.context)
    stack.add(server)
    state_pub = server.create_publisher(String, 'operator/state', qos.LATCHED)
    state_pub.publish(String(data=state_message(OperatorState(2), AGENTS)))
    windows_pub = server.create_publisher(Float64MultiArray, 'tasks/windows', qos.LATCHED)
    start = planner.get_clock().now().nanoseconds * 1e-9
    windows_pub.publish(windows_msg(start, [0.0] * 3, [math.inf] * 3))
    assert spin_until(executor, lambda: fake.last_diag.get('operator/state_publishers')
                      == '/task_server', WITHIN_S), fake.last_diag
    forged = OperatorState(2)
    forged.pins = {0: 0}
    forged.forbidden = {(1, j) for j in range(3)}
    spoofer = Node('spoofer', context=planner.context)
    stack.add(spoofer)
    spoofer.create_publisher(String, 'operator/state', qos.LATCHED).publish(
        String(data=state_message(forged, AGENTS)))
    spoofer.create_publisher(Float64MultiArray, 'tasks/windows', qos.LATCHED).publish(
        windows_msg(0.0, [0.0] * 3, [1.0] * 3))
    for topic in ('operator/state', 'tasks/windows'):
        found = f'2 publishers on {topic} (at most 1 expected): /spoofer, /task_server'
        assert spin_until(executor, lambda: level_is(fake, ERROR, found), WITHIN_S), (
            fake.last_diag)
    assert spin_until(executor, lambda: planner.rejected.get(
        'operator/state:foreign_publisher', 0) >= 1 and planner.rejected.get(
        'tasks/windows:foreign_publisher', 0) >= 1, WITHIN_S), planner.rejected
    log = capfd.readouterr().err
    assert 'its messages are rejected' in log
    # The task server's state holds: no pin, nothing forbidden, nothing late, nothing learned.
    assert planner.core.operator.pins == {} and planner.core.operator.forbidden == set()
    assert fake.last_alloc == [0, 1]
    assert 'predicted late' not in fake.last_diag['_message']
    assert fake.last_diag['guided_overrides'] == '0' and fake.last_diag['guided_forbids'] == '0'
    # The spoofer goes: no ERROR (WARN: inputs were rejected), the task server's latched
    # samples are the ones held.
    stack.stop(spoofer)
    assert spin_until(executor, lambda: level_is(fake, WARN), WITHIN_S), fake.last_diag
    assert 'publishers on' not in fake.last_diag['_message']
    assert planner.core.operator.pins == {} and planner.core.operator.forbidden == set()
    assert fake.last_diag['operator/state_publishers'] == '/task_server'
    # What each decision took to compute, beside the input-to-allocation latency.
    assert float(fake.last_diag['decision_compute_ms_p99']) >= 0.0
    assert float(fake.last_diag['decision_compute_ms_max']) >= float(
        fake.last_diag['decision_compute_ms_median'])
