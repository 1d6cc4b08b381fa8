# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The TaskBoard's operator side: cancel, pins, forbids, priorities, replay (pure: no ROS)."""

import math
import sqlite3

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

from board_missions import AGENTS, board_mission, board_tasks, FAR
from mission_common.costs import CostWeights
from mission_common.mission import Coupling, Mission, TaskSpec
from mission_common.operator_state import Command, essential_commands
from mission_common.progress import CANCELLED, DONE, IN_PROGRESS, OPEN
from task_server.store import MissionStore, StoreError
from task_server.task_board import BoardChange, Completion, NO_CHANGE, TaskBoard

TASKS = board_tasks(priority=2.0)
MISSION = board_mission(TASKS)
XY = np.array([FAR, (4.0, 4.0)])


def accepted(board, cmd):
    refusal, change = board.command(cmd)
    assert refusal is None, refusal
    assert change.operator_changed
    return change


def test_a_cancelled_task_is_status_3_never_advances_and_counts_as_finished():
    board = TaskBoard(MISSION)
    board.set_allocation([-1, 1])
    board.advance(0.5, 0.5, np.array([FAR, (3.0, 3.0)]), [-1, 1])   # half the dwell done
    assert board.status[1] == IN_PROGRESS
    change = accepted(board, Command('cancel', task=1))
    assert change.status_changed == (1,) and change.changed == (1,)
    assert list(board.status) == [OPEN, CANCELLED, OPEN]
    assert board.record(1).status == CANCELLED and not board.record(1).done
    # Still allocated and at the task: no dwell, no completion, never in progress again.
    assert board.advance(2.0, 1.0, np.array([FAR, (3.0, 3.0)]), [-1, 1]) == NO_CHANGE
    assert board.set_allocation([1, -1]) == NO_CHANGE
    assert board.status[1] == CANCELLED and board.dwell[1] == pytest.approx(0.5)
    assert board.counts()['cancelled'] == 1 and board.counts()['in_progress'] == 0
    assert board.finished.tolist() == [False, True, False] and not board.complete
    # Like a done task: cost 0 for every agent.
    assert not board.costs(XY, 0.0, CostWeights())[:, 1].any()
    board.set_allocation([0, 2])
    board.advance(3.0, 0.1, np.array([(1.0, 1.0), (2.0, 0.5)]), [0, 2])
    assert list(board.status) == [DONE, CANCELLED, DONE] and board.complete
    assert board.done.tolist() == [True, False, True]


def test_rejected_commands_name_the_reason_and_change_nothing():
    board = TaskBoard(MISSION)
    board.set_allocation([0, -1])
    board.advance(1.0, 0.1, np.array([(1.0, 1.0), FAR]), [0, -1])
    accepted(board, Command('cancel', task=1))
    before = board.operator.to_json(), board.records()
    for cmd, reason in [(Command('cancel', task=0), 'task_done'),
                        (Command('assign', 1, 1), 'task_cancelled'),
                        (Command('assign', 2, 2), 'unknown_agent'),
                        (Command('priority', task=3, value=2.0), 'unknown_task'),
                        (Command('priority', task=2, value=-1.0), 'priority_out_of_range'),
                        (Command('assign', 0, -1), 'no_pin')]:
        refusal, change = board.command(cmd)
        assert refusal is not None and refusal[0] == reason, (cmd, refusal)
        assert change == NO_CHANGE
    assert (board.operator.to_json(), board.records()) == before


def test_forbid_is_inf_allow_undoes_it_and_priority_divides_the_cost():
    board = TaskBoard(MISSION)
    weights = CostWeights()
    plain = board.costs(XY, 0.0, weights)
    assert accepted(board, Command('forbid', 0, 2)) == BoardChange(operator_changed=True)
    costs = board.costs(XY, 0.0, weights)
    assert math.isinf(costs[0, 2]) and np.isfinite(np.delete(costs.ravel(), 2)).all()
    accepted(board, Command('allow', 0, 2))
    np.testing.assert_array_equal(board.costs(XY, 0.0, weights), plain)
    # Task 2's own priority is 2; the operator's 8 replaces it: a quarter of the cost.
    accepted(board, Command('priority', task=2, value=8.0))
    costs = board.costs(XY, 0.0, weights)
    np.testing.assert_allclose(costs[:, 2], plain[:, 2] / 4.0)
    np.testing.assert_array_equal(costs[:, :2], plain[:, :2])
    # A task added later has its own priority until the operator gives one.
    board.add(TaskSpec('d', 0.5, 0.5, radius=0.1))
    assert board.costs(XY, 0.0, weights).shape == (2, 4)
    np.testing.assert_allclose(board.costs(XY, 0.0, weights)[:, 2], plain[:, 2] / 4.0)


def test_a_pin_is_released_when_its_task_is_done():
    board = TaskBoard(MISSION)
    accepted(board, Command('assign', 1, 0))
    assert board.operator.pinned(3).tolist() == [-1, 0]
    board.set_allocation([-1, 0])
    change = board.advance(1.0, 0.1, np.array([FAR, (1.0, 1.0)]), [-1, 0])
    assert change.completed == (Completion(0, 'robot2', 1.0),) and change.operator_changed
    assert board.operator.pins == {}
    # Progress without a pin to release does not touch the operator state.
    board.set_allocation([-1, 1])
    change = board.advance(1.5, 0.4, np.array([FAR, (3.0, 3.0)]), [-1, 1])
    assert change.progressed == (1,) and not change.operator_changed


def test_replay_validates_each_command_at_its_own_time(tmp_path):
    # Pinned to task 0, which is then done at t=2 (the pin released), then forbidden: at the
    # end the forbid would be refused while pinned, so replay must release the pin first.
    board = TaskBoard(MISSION)
    log = [(1.0, Command('assign', 0, 0)), (1.5, Command('priority', task=2, value=3.0)),
           (2.5, Command('forbid', 0, 0)), (3.0, Command('cancel', task=1))]
    for at, cmd in log[:2]:
        accepted(board, cmd)
    board.set_allocation([0, -1])
    board.advance(2.0, 0.1, np.array([(1.0, 1.0), FAR]), [0, -1])
    for at, cmd in log[2:]:
        accepted(board, cmd)
    path = str(tmp_path / 'm.db')
    with MissionStore(path) as store:
        store.add_tasks(enumerate(TASKS))
        store.update_progress(board.records())
        for at, cmd in log:
            store.append_command(at, cmd)
    with MissionStore(path) as store:
        assert store.commands() == log
        records = store.tasks()
    resumed = TaskBoard(MISSION, records)
    assert resumed.replay(log) == []
    assert resumed.operator.to_json() == board.operator.to_json()
    assert list(resumed.status) == [DONE, CANCELLED, OPEN]
    assert resumed.changed_since(records) == ()
    np.testing.assert_array_equal(resumed.costs(XY, 0.0, CostWeights()),
                                  board.costs(XY, 0.0, CostWeights()))
    # A command that no longer applies is skipped with its reason, the others still apply.
    fresh = TaskBoard(MISSION, records)
    assert fresh.replay([(0.5, Command('assign', 5, 0)), *log]) == [
        (0.5, Command('assign', 5, 0), 'unknown agent 5 (the mission has 2 agents)')]
    assert fresh.operator.to_json() == board.operator.to_json()


def test_the_command_log_and_the_records_it_changed_are_one_transaction(tmp_path):
    path = str(tmp_path / 'm.db')
    board = TaskBoard(MISSION)
    _, change = board.command(Command('cancel', task=2))
    with MissionStore(path) as store:
        store.add_tasks(enumerate(TASKS))
        store.append_command(4.0, Command('cancel', task=2), board.records(change.changed))
        # A write that fails half-way leaves neither the command nor the records.
        with pytest.raises(AttributeError):
            store.append_command(5.0, Command('cancel', task=0),
                                 [board.record(0), 'not a record'])
        assert store.commands() == [(4.0, Command('cancel', task=2))]
        assert [r.status for r in store.tasks()] == [0, 0, CANCELLED]


def test_a_corrupt_stored_command_is_a_store_error(tmp_path):
    path = str(tmp_path / 'm.db')
    MissionStore(path).close()
    conn = sqlite3.connect(path)
    with conn:
        conn.execute("INSERT INTO operator_commands (at, command) VALUES (1.0, '{\"agent\": 0}')")
    conn.close()
    with MissionStore(path) as store, pytest.raises(StoreError, match='operator command 1 is '
                                                                       'corrupt'):
        store.commands()


def test_the_forbid_that_would_leave_a_task_to_nobody_is_refused_with_the_reason():
    """Forbidding an open task to its last allowed agent is refused.

    The mission could never complete; the operator cancels the task instead (or allows someone
    first).
    """
    coupled = Mission(AGENTS, TASKS[:2] + (TaskSpec('c', 2.0, 0.5, radius=0.1,
                                                    coupling=Coupling(forbidden=('robot1',))),),
                      world_size=4.0)
    board = TaskBoard(coupled)
    accepted(board, Command('forbid', agent=0, task=0))
    refusal, change = board.command(Command('forbid', agent=1, task=0))
    assert change == NO_CHANGE and refusal is not None
    reason, detail = refusal
    assert reason == 'forbidden_for_all'
    assert 'task 0' in detail and 'cancel' in detail, detail
    assert board.operator.forbidden == {(0, 0)}
    assert np.isfinite(board.costs(XY, 0.0, CostWeights())[1, 0])
    # The mission's coupling already forbids robot1 task 2: robot2 is its last agent.
    assert board.command(Command('forbid', agent=1, task=2))[0][0] == 'forbidden_for_all'
    # Allowing someone first, or a finished task: accepted.
    accepted(board, Command('allow', agent=0, task=0))
    accepted(board, Command('forbid', agent=1, task=0))
    board.set_allocation([-1, 1])
    board.advance(1.0, 1.0, np.array([FAR, (3.0, 3.0)]), [-1, 1])
    assert board.status[1] == DONE
    accepted(board, Command('forbid', agent=0, task=1))
    accepted(board, Command('forbid', agent=1, task=1))
    accepted(board, Command('cancel', task=0))
    accepted(board, Command('forbid', agent=0, task=0))


COMMANDS = st.one_of(
    st.builds(Command, st.just('cancel'), st.just(-1), st.integers(0, 2)),
    st.builds(Command, st.sampled_from(['assign', 'forbid', 'allow']), st.integers(0, 1),
              st.integers(-1, 2)),
    st.builds(Command, st.just('priority'), st.just(-1), st.integers(0, 2),
              st.sampled_from([0.5, 2.0, 4.0])))
#: A step of a mission: an operator command, or an agent completing a task.
STEPS = st.lists(st.one_of(COMMANDS, st.tuples(st.integers(0, 1), st.integers(0, 2))),
                 max_size=60)


@settings(max_examples=150, deadline=None, database=None)
@given(STEPS)
def test_the_essential_commands_replay_to_the_same_state_as_the_whole_log(steps):
    board = TaskBoard(MISSION)
    log, t = [], 0.0
    for step in steps:
        t += 0.5
        if isinstance(step, Command):
            if board.command(step)[0] is None:
                log.append((t, step))
            continue
        agent, task = step
        alloc = [-1, -1]
        alloc[agent] = task
        xy = np.array([FAR, (4.0, 4.0)])
        xy[agent] = TASKS[task].x, TASKS[task].y
        board.set_allocation(alloc)
        board.advance(t, 2.0, xy, alloc)
        board.set_allocation([-1, -1])
    essential = essential_commands(log, board.operator)
    assert len(essential) <= (len(board.operator.cancelled) + len(board.operator.forbidden)
                              + len(board.operator.pins) + len(board.operator.priorities))
    assert all(entry in log for entry in essential)
    records = board.records()
    whole, compact = TaskBoard(MISSION, records), TaskBoard(MISSION, records)
    assert whole.replay(log) == [] and compact.replay(essential) == []
    assert compact.operator.to_json() == whole.operator.to_json() == board.operator.to_json()
    assert list(compact.status) == list(whole.status)
