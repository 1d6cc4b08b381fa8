# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The RViz markers (mission_planner.node.markers): built from plain arrays, without rclpy.init.

The last test checks the planner node draws the operator state it mirrors.
"""

import json

from builtin_interfaces.msg import Time
import numpy as np
import pytest
from std_msgs.msg import String
from visualization_msgs.msg import Marker

from mission_common import qos
from mission_common.operator_state import OperatorState, state_message
from mission_common.progress import CANCELLED, DONE
from mission_common.testing import spin_until
from mission_planner.node.markers import dashed_segments, mission_markers
from planner_stack import stack_factory

stack = pytest.fixture(stack_factory, name='stack')

TASKS = np.array([[1.0, 1.0], [3.0, 3.0], [3.0, 1.0]])
AGENTS_XY = np.array([[0.5, 0.5], [3.5, 3.5]])
NAMES = ('robot1', 'robot2')


def build(operator=None, status=(0, 0, 0), agent_xy=AGENTS_XY, frame_id='world'):
    return mission_markers(TASKS, np.array(status), agent_xy, np.array([0, 1]), NAMES,
                           frame_id=frame_id, stamp=Time(), operator=operator).markers


def by_ns(markers, ns):
    return {m.id: m for m in markers if m.ns == ns}


def test_pins_and_forbidden_pairs_are_drawn_in_the_parameter_frame():
    state = OperatorState(2)
    state.pins[1] = 2
    state.forbidden.add((0, 1))
    markers = build(state, frame_id='site_map')
    assert all(m.header.frame_id == 'site_map' for m in markers)
    pins, labels = by_ns(markers, 'pins'), by_ns(markers, 'pin_labels')
    assert pins[0].action == Marker.DELETE and labels[0].action == Marker.DELETE
    line = pins[1]
    assert line.action == Marker.ADD and line.type == Marker.LINE_STRIP
    ends = [(p.x, p.y) for p in line.points]
    assert ends == [(3.5, 3.5), (3.0, 1.0)]
    assert labels[1].text == 'pinned' and labels[1].action == Marker.ADD
    assert (labels[1].pose.position.x, labels[1].pose.position.y) == (3.25, 2.25)
    forbidden = by_ns(markers, 'forbidden')
    assert sorted(forbidden) == list(range(6))  # every pair id: ADD or DELETE
    drawn = [k for k, m in forbidden.items() if m.action == Marker.ADD]
    assert drawn == [0 * 3 + 1]
    cross = forbidden[1]
    assert cross.type == Marker.LINE_LIST and cross.color.r > 0.8 > cross.color.g
    xs = [p.x for p in cross.points]
    assert min(xs) >= 0.5 - 1e-9 and max(xs) <= 3.0 + 1e-9 and len(cross.points) % 2 == 0


def test_released_pins_allowed_pairs_and_finished_tasks_are_deleted():
    state = OperatorState(2)
    state.pins[0] = 0
    state.forbidden |= {(1, 0), (1, 2)}
    markers = build(state, status=(DONE, 0, CANCELLED))
    assert by_ns(markers, 'pins')[0].action == Marker.DELETE
    assert all(m.action == Marker.DELETE for m in by_ns(markers, 'forbidden').values())
    # An agent not seen yet has no line either.
    hidden = build(state, agent_xy=np.array([[np.nan, np.nan], [3.5, 3.5]]))
    assert by_ns(hidden, 'pins')[0].action == Marker.DELETE
    assert by_ns(hidden, 'forbidden')[3].action == Marker.ADD   # robot2, task 0
    # Without an operator state nothing of the operator's is sent.
    assert not {m.ns for m in build()} & {'pins', 'pin_labels', 'forbidden'}


def test_task_labels_carry_the_names_of_tasks_names_where_known():
    markers = mission_markers(TASKS, np.zeros(3), AGENTS_XY, np.array([0, 1]), NAMES,
                              frame_id='map', stamp=Time(), task_names=('dock', 'gate')).markers
    assert [m.text for m in by_ns(markers, 'task_labels').values()] == ['0 dock', '1 gate',
                                                                       'task 2']


def test_cancelled_tasks_have_their_own_colour():
    tasks = by_ns(build(status=(0, DONE, CANCELLED)), 'tasks')
    colours = {j: (m.color.r, m.color.g, m.color.a) for j, m in tasks.items()}
    assert len(set(colours.values())) == 3


def test_dashes_alternate_and_a_cross_marks_the_middle():
    points = dashed_segments((0.0, 0.0), (8.0, 0.0), 0.1, dashes=4)
    dashes, cross = points[:8], points[8:]
    assert [(p.x, p.y) for p in dashes[:4]] == [(0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (3.0, 0.0)]
    assert len(cross) == 4 and all(abs(p.x - 4.0) <= 0.4 + 1e-9 for p in cross)
    assert {round(p.y, 6) for p in cross} == {-0.4, 0.4}


def test_the_planner_draws_the_operator_state_and_explains_with_peer_scores(stack, executor):
    planner, fake = stack(policy='auction_ls')
    assert spin_until(executor, lambda: fake.last_alloc == [0, 1], 3.0)
    explanations = []
    fake.create_subscription(String, 'mission/explanation',
                             lambda m: explanations.append(json.loads(m.data)), qos.LATCHED)
    state = OperatorState(2)
    state.pins[1] = 2
    state.forbidden.add((0, 1))
    pub = fake.create_publisher(String, 'operator/state', qos.LATCHED)
    pub.publish(String(data=state_message(state, ('robot1', 'robot2'))))

    def drawn():
        if not fake.markers:
            return set()
        return {(m.ns, m.id) for m in fake.markers[-1].markers if m.action == Marker.ADD}

    assert spin_until(executor, lambda: {('pins', 1), ('forbidden', 1)} <= drawn(), 3.0)
    assert ('pins', 0) not in drawn()
    assert spin_until(executor, lambda: explanations and explanations[-1]['agents'][1][
        'why'] == 'pinned', 3.0)
    last = explanations[-1]
    assert last['score_kind'] == 'makespan' and last['top_actions'][0]['alloc'][1] == 2


def test_planned_paths_are_line_strips_from_the_agent_along_its_route():
    routes = {0: np.array([[1.0, 3.0], [2.0, 3.0]])}
    markers = mission_markers(np.array([[2.0, 3.0]]), np.array([1]),
                              np.array([[1.0, 1.0], [3.0, 1.0]]), np.array([0, -1]),
                              ['robot1', 'robot2'], frame_id='map', stamp=Time(),
                              routes=routes).markers
    paths = {m.id: m for m in markers if m.ns == 'paths'}
    assert paths[0].type == Marker.LINE_STRIP and paths[0].action == Marker.ADD
    assert [(p.x, p.y) for p in paths[0].points] == [(1.0, 1.0), (1.0, 3.0), (2.0, 3.0)]
    assert paths[1].action == Marker.DELETE
    plain = mission_markers(np.array([[2.0, 3.0]]), np.array([1]), np.array([[1.0, 1.0]]),
                            np.array([0]), ['robot1'], frame_id='map', stamp=Time()).markers
    assert not [m for m in plain if m.ns == 'paths']
    cut = mission_markers(np.array([[2.0, 3.0], [1.0, 2.0]]), np.array([0, 0]),
                          np.array([[1.0, 1.0]]), np.array([-1]), ['robot1'], frame_id='map',
                          stamp=Time(), unreachable={1}).markers
    labels = {m.id: m.text for m in cut if m.ns == 'task_labels'}
    assert labels == {0: 'task 0', 1: 'task 1 (unreachable)'}
