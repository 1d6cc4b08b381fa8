# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The operator's commands: validation, effect on costs and allocations, the JSON form."""

import math

import numpy as np
import pytest

from mission_common.operator_state import (
    CANCELLED,
    Command,
    CommandResult,
    finished,
    OperatorState,
    parse_state_message,
    pin_allocation,
    state_message,
)

OPEN_3 = np.array([0, 0, 0])


def test_cancel_marks_the_task_and_releases_its_pin():
    state = OperatorState(2)
    assert state.apply(Command('assign', 1, 2), OPEN_3) is None
    assert state.apply(Command('cancel', task=2), OPEN_3) is None
    assert state.cancelled == {2}
    assert state.pins == {}
    assert state.apply(Command('cancel', task=2), np.array([0, 0, CANCELLED])) == \
        'task 2 is cancelled'
    assert finished([0, 2, CANCELLED]).tolist() == [False, True, True]


@pytest.mark.parametrize('cmd, status, reason', [
    (Command('assign', 5, 0), OPEN_3, 'unknown agent 5 (the mission has 2 agents)'),
    (Command('assign', 0, 3), OPEN_3, 'unknown task 3 (the mission has 3 tasks)'),
    (Command('assign', 0, 1), np.array([0, 2, 0]), 'task 1 is done'),
    (Command('assign', 0, -1), OPEN_3, 'agent 0 has no pin'),
    (Command('forbid', -1, 0), OPEN_3, 'unknown agent -1 (the mission has 2 agents)'),
    (Command('priority', task=0, value=0.0), OPEN_3, 'priority must be in (0, 1000], got 0.0'),
    (Command('priority', task=0, value=math.nan), OPEN_3,
     'priority must be in (0, 1000], got nan'),
    (Command('explode', task=0), OPEN_3, "unknown command 'explode' "
                                         '(one of cancel, assign, forbid, allow, priority)'),
])
def test_rejected_commands_say_why_and_change_nothing(cmd, status, reason):
    state = OperatorState(2)
    before = state.to_json()
    assert state.apply(cmd, status) == reason
    assert state.to_json() == before


def test_a_forbidden_pair_cannot_be_pinned_and_a_pinned_pair_cannot_be_forbidden():
    state = OperatorState(2)
    assert state.apply(Command('forbid', 0, 1), OPEN_3) is None
    assert state.apply(Command('assign', 0, 1), OPEN_3) == 'agent 0 is forbidden task 1'
    assert state.apply(Command('assign', 1, 1), OPEN_3) is None
    assert state.apply(Command('forbid', 1, 1), OPEN_3) == \
        'agent 1 is pinned to task 1: release the pin first'
    assert state.apply(Command('assign', 0, 2), OPEN_3) is None
    assert state.apply(Command('assign', 1, 2), OPEN_3) == 'task 2 is pinned to agent 0'
    assert state.apply(Command('allow', 0, 1), OPEN_3) is None
    assert state.forbidden == set()


def test_coupling_priority_and_pins_shape_what_the_planner_sees():
    state = OperatorState(2)
    for cmd in (Command('forbid', 0, 1), Command('priority', task=2, value=4.0),
                Command('assign', 1, 0)):
        assert state.apply(cmd, OPEN_3) is None
    assert state.coupling(3).tolist() == [[0.0, math.inf, 0.0], [0.0, 0.0, 0.0]]
    assert state.priority([1.0, 2.0, 1.0]).tolist() == [1.0, 2.0, 4.0]
    assert state.pinned(3).tolist() == [-1, 0]
    state.release_finished(np.array([2, 0, 0]))
    assert state.pinned(3).tolist() == [-1, -1]


def test_pin_allocation_moves_the_pinned_agent_and_clears_the_task_elsewhere():
    assert pin_allocation([2, 0, -1], [-1, -1, 2]).tolist() == [-1, 0, 2]
    assert pin_allocation([1, 0], [-1, -1]).tolist() == [1, 0]


def test_json_round_trip_and_malformed_state():
    state = OperatorState(3)
    for cmd in (Command('cancel', task=4), Command('assign', 2, 1), Command('forbid', 0, 3),
                Command('priority', task=0, value=2.5)):
        assert state.apply(cmd, np.zeros(5, dtype=int)) is None
    back = OperatorState.from_json(state.to_json(), 3)
    assert back.to_json() == state.to_json()
    assert (back.cancelled, back.pins, back.forbidden, back.priorities) == (
        {4}, {2: 1}, {(0, 3)}, {0: 2.5})
    for text in ('{', '{"cancelled": []}', '{"cancelled":[],"pins":[[7,0]],"forbidden":[],'
                 '"priorities":[]}'):
        with pytest.raises(ValueError, match='malformed operator state'):
            OperatorState.from_json(text, 3)


def test_command_dict_round_trip():
    cmd = Command('priority', task=3, value=2.0)
    assert Command.from_dict(cmd.to_dict()) == cmd
    with pytest.raises(ValueError, match='malformed operator command'):
        Command.from_dict({'agent': 1})


def test_state_message_carries_agent_names_and_the_latest_result():
    state = OperatorState(2)
    cmd = Command('assign', 0, 7)
    reason = state.apply(cmd, OPEN_3)
    text = state_message(state, ['robot1', 'robot2'], CommandResult(4, cmd, reason))
    back, agents, last = parse_state_message(text)
    assert agents == ['robot1', 'robot2']
    assert back.pins == {}
    assert last == {'seq': 4, 'command': cmd.to_dict(), 'accepted': False,
                    'reason': 'unknown task 7 (the mission has 3 tasks)'}
    with pytest.raises(ValueError, match='malformed operator state'):
        parse_state_message('{"cancelled": []}')
