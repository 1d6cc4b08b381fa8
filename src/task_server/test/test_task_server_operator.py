# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The task server's operator commands over topics, in process.

Each command accepted and reflected in ``tasks/status``, ``tasks/costs`` and ``operator/state``;
each rejection with its reason, a counter and the state's ``last``. Restarts are in
test_task_server_restart.py.
"""

import math

from diagnostic_msgs.msg import DiagnosticArray
from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest
from std_msgs.msg import Float32MultiArray, Int32, Int32MultiArray

from mission_common import qos
from mission_common.costs import CostWeights
from mission_common.messages import RejectedInput
from mission_common.mission import AgentSpec, load_mission, Mission, TaskSpec
from mission_common.operator_state import CANCELLED, OperatorState
from mission_common.testing import overrides, send_until_counted, spin_for, spin_until
from task_server.operator_topics import command_from_msg
from task_server.task_board import TaskBoard
from task_server.task_server_node import TaskServer
from task_server_support import (
    expected_costs,
    FakeFleet,
    latest,
    Operator,
    operator_state,
    wait_costs,
    wait_status,
    write_plain_mission,
)

XY = [(0.0, 0.0), (4.0, 4.0)]


@pytest.fixture
def plain_mission(tmp_path):
    return write_plain_mission(tmp_path)


@pytest.fixture
def stack(spawn, plain_mission):
    """Return the fleet (idle at XY), a task server on the plain mission and an operator."""
    fleet = spawn(FakeFleet, agents=['robot1', 'robot2'], xy=XY)
    server = spawn(TaskServer, parameter_overrides=overrides(mission_file=plain_mission))
    return fleet, server, spawn(Operator)


def test_the_state_is_latched_from_the_start_with_the_agent_names(stack, executor):
    _, _, operator = stack
    assert operator_state(executor, operator) == {
        'agents': ['robot1', 'robot2'], 'cancelled': [], 'pins': [], 'forbidden': [],
        'priorities': [], 'last': None, 'floods': 0, 'flooded': []}


def test_one_publisher_of_the_state(stack, executor):
    """``ros2 topic info operator/state`` shows the task server's one publisher."""
    _, server, operator = stack
    # The state and the diagnostics publishers are made in one start-up: once the graph has
    # both, it has every one of the server's.
    assert spin_until(executor, lambda: all(
        operator.get_publishers_info_by_topic(f'/{name}') for name in ('operator/state',
                                                                       'diagnostics')))
    infos = operator.get_publishers_info_by_topic('/operator/state')
    assert [(i.node_namespace, i.node_name) for i in infos] == [('/', server.get_name())], infos


def test_cancel_publishes_status_3_zero_costs_and_the_state(stack, executor):
    fleet, server, operator = stack
    fleet.allocate([-1, 1])
    assert wait_status(executor, operator, lambda s: s == [0, 1, 0]) == [0, 1, 0]
    state = operator.send(executor, 'cancel', 1)
    assert state['cancelled'] == [1]
    assert state['last'] == {'seq': 1, 'accepted': True, 'reason': '',
                             'command': {'kind': 'cancel', 'agent': -1, 'task': 1,
                                         'value': 1.0}}
    assert wait_status(executor, operator, lambda s: s[1] == CANCELLED) == [0, CANCELLED, 0]
    costs = wait_costs(executor, operator, lambda c: not c[:, 1].any())
    assert costs[:, [0, 2]].all()
    # Still allocated, and the agent arrives: the task stays cancelled, nothing is credited
    # (while robot1 completes task 0 meanwhile, so odometry is being credited).
    fleet.xy.update(robot1=(1.0, 1.0), robot2=(3.0, 3.0))
    fleet.allocate([0, 1])
    assert wait_status(executor, operator, lambda s: s[0] == 2) == [2, CANCELLED, 0]
    spin_for(executor, 0.2)    # 20 more odometry messages of robot2 at the task
    record = server.board.record(1)
    assert (record.done, record.dwell_done, record.status) == (False, 0.0, CANCELLED)
    assert not server.board.complete


def test_forbid_allow_and_priority_change_the_published_costs(stack, executor, plain_mission):
    _, _, operator = stack
    plain = expected_costs(load_mission(plain_mission), XY)
    wait_costs(executor, operator, lambda c: np.allclose(c, plain))
    assert operator.send(executor, 'forbid', 0, 2)['forbidden'] == [[0, 2]]
    costs = wait_costs(executor, operator, lambda c: math.isinf(c[0, 2]))
    assert np.isinf(costs).sum() == 1
    assert operator.send(executor, 'allow', 0, 2)['forbidden'] == []
    wait_costs(executor, operator, lambda c: np.allclose(c, plain))
    assert operator.send(executor, 'priority', 2, 4.0)['priorities'] == [[2, 4.0]]
    costs = wait_costs(executor, operator, lambda c: np.allclose(c[:, 2], plain[:, 2] / 4))
    np.testing.assert_allclose(costs[:, :2], plain[:, :2])


def test_a_pin_is_kept_then_released_when_its_task_is_done(stack, executor):
    fleet, server, operator = stack
    state = operator.send(executor, 'assign', 1, 0)
    assert state['pins'] == [[1, 0]] and state['last']['accepted']
    assert list(server.board.operator.pinned(3)) == [-1, 0]
    fleet.xy['robot2'] = (1.0, 1.0)
    fleet.allocate([-1, 0])
    state = operator_state(executor, operator, lambda s: s['pins'] == [])
    assert state['last']['seq'] == 1     # a release by completion is no command
    assert wait_status(executor, operator, lambda s: s[0] == 2)[0] == 2
    # Releasing a pin by hand: assign the agent to task -1.
    assert operator.send(executor, 'assign', 0, 1)['pins'] == [[0, 1]]
    assert operator.send(executor, 'assign', 0, -1)['pins'] == []


REJECTIONS = [
    ('cancel', (7,), 'tasks/cancel:unknown_task', 'unknown task 7 (the mission has 3 tasks)'),
    ('cancel', (0,), 'tasks/cancel:task_cancelled', 'task 0 (task0) is cancelled'),
    ('assign', (2, 1), 'operator/assign:unknown_agent',
     'unknown agent 2 (the mission has 2 agents)'),
    ('assign', (0, 0), 'operator/assign:task_cancelled', 'task 0 (task0) is cancelled'),
    ('assign', (0, 2), 'operator/assign:forbidden_pair', 'robot1 is forbidden task 2 (task2)'),
    ('assign', (0, 1), 'operator/assign:task_pinned', 'task 1 (task1) is pinned to robot2'),
    ('assign', (0, -1), 'operator/assign:no_pin', 'robot1 has no pin'),
    ('forbid', (1, 1), 'operator/forbid:pair_pinned',
     'robot2 is pinned to task 1 (task1): release the pin first'),
    ('allow', (-1, 0), 'operator/allow:unknown_agent',
     'unknown agent -1 (the mission has 2 agents)'),
    ('priority', (1, 0.0), 'operator/priority:priority_out_of_range',
     'priority must be in (0, 1000], got 0.0'),
    ('priority', (0, 2.0), 'operator/priority:task_cancelled',
     'task 0 (task0) is cancelled'),
    ('priority', (1.5, 2.0), 'operator/priority:not_an_index',
     'not_an_index: task 1.5 in [task, priority]'),
    ('forbid', (0, 1, 2), 'operator/forbid:wrong_size',
     'wrong_size: 3 values (offset 0), expected [agent, task]'),
    ('priority', (1.0,), 'operator/priority:wrong_size',
     'wrong_size: 1 values (offset 0), expected [task, priority]'),
]


def test_each_rejection_says_why_counts_and_changes_nothing(stack, executor, capfd):
    _, server, operator = stack
    for kind, values in [('cancel', (0,)), ('forbid', (0, 2)), ('assign', (1, 1))]:
        assert operator.send(executor, kind, *values)['last']['accepted']
    before = operator_state(executor, operator)
    costs = server.costs()
    for seq, (kind, values, key, reason) in enumerate(REJECTIONS, start=4):
        state = operator.send(executor, kind, *values)
        assert state['last']['seq'] == seq
        assert (state['last']['accepted'], state['last']['reason']) == (False, reason), key
        assert server.rejected[key] == 1, key
        assert {k: state[k] for k in ('cancelled', 'pins', 'forbidden', 'priorities')} == {
            k: before[k] for k in ('cancelled', 'pins', 'forbidden', 'priorities')}
    np.testing.assert_array_equal(server.costs(), costs)
    log = capfd.readouterr().err
    assert ('rejected operator/assign: forbidden_pair (robot1 is forbidden task 2 (task2)); '
            '1 so far') in log
    keys = [f'rejected/{key}' for _, _, key, _ in REJECTIONS]

    def values(msg):
        return {kv.key: kv.value for s in msg.status if s.name.startswith('task_server')
                for kv in s.values}

    msg = latest(executor, operator, DiagnosticArray, '/diagnostics',
                 lambda m: all(k in values(m) for k in keys), 4.0, qos.RELIABLE)
    got = values(msg)
    assert got['operator_commands'] == str(3 + len(REJECTIONS))
    assert (got['cancelled'], got['pins'], got['forbidden']) == ('1', '1:1', '0:2')


def test_a_command_flood_is_cut_at_max_command_rate(spawn, executor, plain_mission):
    server = spawn(TaskServer, parameter_overrides=overrides(mission_file=plain_mission,
                                                             max_command_rate=2.0))
    operator = spawn(Operator)
    msg = Float32MultiArray(data=[0.0, 2.0])
    send_until_counted(executor, server, 'operator/priority:flood',
                       lambda: [operator.pubs['priority'].publish(msg) for _ in range(20)])
    assert server.board.operator.priorities == {0: 2.0}


def test_an_int_multiarray_with_an_offset_is_malformed(stack, executor):
    _, server, operator = stack
    msg = Int32MultiArray(data=[0, 1])
    msg.layout.data_offset = 1
    state = operator.send(executor, 'assign', msg=msg)
    assert state['last']['reason'].startswith('wrong_size') and state['pins'] == []
    assert server.rejected['operator/assign:wrong_size'] == 1


INT32 = st.integers(-2 ** 31, 2 ** 31 - 1)
FLOAT32 = st.floats(width=32) | st.sampled_from([0.0, 1.0, 2.5, -1.0, 1e3, 1e38])
MESSAGES = st.one_of(
    st.tuples(st.just('cancel'), INT32.map(lambda v: Int32(data=v))),
    st.tuples(st.sampled_from(['assign', 'forbid', 'allow']),
              st.lists(st.integers(-2, 3) | INT32, max_size=3).map(
                  lambda v: Int32MultiArray(data=v))),
    st.tuples(st.just('priority'), st.lists(st.integers(-1, 3).map(float) | FLOAT32,
                                            max_size=3).map(
        lambda v: Float32MultiArray(data=v))))


#: The plain mission (task_server_support.write_plain_mission) as the board holds it.
PLAIN = Mission((AgentSpec('robot1', 0.0, 0.0), AgentSpec('robot2', 4.0, 4.0)),
                tuple(TaskSpec(f'task{j}', x, y, radius=0.05)
                      for j, (x, y) in enumerate([(1.0, 1.0), (3.0, 3.0), (2.0, 0.5)])),
                world_size=4.0)


@settings(max_examples=200, deadline=None, database=None)
@given(st.lists(MESSAGES, min_size=1, max_size=8))
def test_any_command_message_is_a_command_or_a_rejection(sequence):
    board = TaskBoard(PLAIN)
    for kind, msg in sequence:
        try:
            cmd = command_from_msg(kind, msg)
        except RejectedInput as exc:
            assert exc.reason in ('wrong_size', 'not_an_index')
            continue
        refusal, _ = board.command(cmd)
        assert refusal is None or refusal[1]
    costs = board.costs(np.array(XY), 0.0, CostWeights())
    assert not np.isnan(costs).any() and (costs >= 0).all()
    assert set(board.status.tolist()) <= {0, CANCELLED}
    state = OperatorState.from_json(board.operator.to_json(), 2)
    assert state.to_json() == board.operator.to_json()
