# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The page's command requests and the task server's answers to them (pure, no rclpy.init)."""

import pytest

from mission_dashboard.commands import (
    Answer,
    OperatorRequest,
    parse_request,
    PendingAnswers,
    RequestError,
)

AGENTS = ('robot1', 'robot2')
BOUNDS = (0.0, 0.0, 4.0, 4.0)


def parse(body, n_tasks=3):
    return parse_request(body, AGENTS, n_tasks, BOUNDS)


def test_requests_resolve_names_and_check_values():
    assert parse({'kind': 'cancel', 'task': 2}) == OperatorRequest('cancel', task=2)
    assert parse({'kind': 'assign', 'agent': 'robot2', 'task': 0}) == OperatorRequest(
        'assign', agent=1, task=0)
    assert parse({'kind': 'assign', 'agent': 0, 'task': 1}).agent == 0
    assert parse({'kind': 'release', 'agent': 'robot1'}) == OperatorRequest('release', agent=0)
    assert parse({'kind': 'priority', 'task': 1, 'value': 4}) == OperatorRequest(
        'priority', task=1, value=4.0)
    assert parse({'kind': 'add', 'x': 1.5, 'y': 3.25}) == OperatorRequest('add', x=1.5, y=3.25)
    assert OperatorRequest('release', agent=1).reported() == {'kind': 'assign', 'agent': 1,
                                                               'task': -1}
    assert OperatorRequest('forbid', 1, 2).topic == 'operator/forbid'
    assert OperatorRequest('assign', 1, 2).describe(AGENTS) == 'pin robot2 to task 2'


@pytest.mark.parametrize(('body', 'reason'), [
    ([], 'malformed'),
    ({'kind': 'launch'}, 'unknown_command'),
    ({'kind': 'cancel'}, 'malformed'),
    ({'kind': 'cancel', 'task': 3}, 'unknown_task'),
    ({'kind': 'cancel', 'task': -1}, 'unknown_task'),
    ({'kind': 'cancel', 'task': '1'}, 'unknown_task'),
    ({'kind': 'cancel', 'task': True}, 'unknown_task'),
    ({'kind': 'assign', 'agent': 'robot3', 'task': 0}, 'unknown_agent'),
    ({'kind': 'assign', 'agent': 2, 'task': 0}, 'unknown_agent'),
    ({'kind': 'priority', 'task': 0, 'value': 'high'}, 'not_a_number'),
    ({'kind': 'priority', 'task': 0, 'value': float('nan')}, 'not_a_number'),
    ({'kind': 'add', 'x': 5.0, 'y': 1.0}, 'outside_world'),
    ({'kind': 'add', 'x': 1.0}, 'malformed'),
])
def test_bad_requests_are_refused_with_a_reason(body, reason):
    with pytest.raises(RequestError) as err:
        parse(body)
    assert err.value.reason == reason


def test_an_answer_is_the_next_state_reporting_the_same_command():
    pending = PendingAnswers()
    pending.on_operator_state({'seq': 4, 'command': {'kind': 'cancel', 'agent': -1, 'task': 0},
                               'accepted': True, 'reason': ''})
    pending.sent(OperatorRequest('cancel', task=1), 'a')
    pending.sent(OperatorRequest('release', agent=0), 'b')
    # An older report of the same command, and another command: no answer.
    assert pending.on_operator_state({'seq': 4, 'command': {'kind': 'cancel', 'task': 1},
                                      'accepted': True}) == []
    assert pending.on_operator_state({'seq': 5, 'command': {'kind': 'cancel', 'agent': -1,
                                                            'task': 2},
                                      'accepted': True, 'reason': ''}) == []
    assert pending.on_operator_state({'seq': 6, 'command': {'kind': 'assign', 'agent': 0,
                                                            'task': -1},
                                      'accepted': False, 'reason': 'agent 0 has no pin'}) == [
        ('b', Answer(False, 'agent 0 has no pin'))]
    assert pending.on_operator_state({'seq': 7, 'command': {'kind': 'cancel', 'agent': -1,
                                                            'task': 1},
                                      'accepted': True, 'reason': ''}) == [('a', Answer(True))]
    assert len(pending) == 0
    assert pending.on_operator_state(None) == []


def test_an_added_task_is_answered_by_the_poses_or_a_rejection_counter():
    pending = PendingAnswers()
    pending.on_task_count(3)
    pending.on_add_rejections({'outside_world': 1})
    pending.sent(OperatorRequest('add', x=1.0, y=1.0), 'a')
    pending.sent(OperatorRequest('add', x=2.0, y=2.0), 'b')
    assert pending.on_task_count(3) == []
    assert pending.on_task_count(4) == [('a', Answer(True, task=3))]
    assert pending.on_add_rejections({'outside_world': 1}) == []
    assert pending.on_add_rejections({'outside_world': 1, 'too_many_tasks': 1}) == [
        ('b', Answer(False, 'the task server refused it: too_many_tasks'))]
    pending.sent(OperatorRequest('add', x=2.0, y=2.0), 'c')
    pending.forget('c')
    assert pending.on_task_count(5) == [] and len(pending) == 0
