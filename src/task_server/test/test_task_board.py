# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The task server's TaskBoard (pure: no ROS)."""

import numpy as np
import pytest

from board_missions import AGENTS, board_mission, board_tasks, FAR
from mission_common.costs import cost_matrix, CostWeights, coupling_costs
from mission_common.mission import Coupling, Mission, TaskSpec
from mission_common.progress import DONE, IN_PROGRESS, OPEN
from task_server.store import MissionStore, TaskRecord
from task_server.task_board import BoardChange, Completion, NO_CHANGE, TaskBoard

TASKS = board_tasks(window_open=5.0)
MISSION = board_mission(TASKS)


def at(*xy):
    """Return agent positions as the board takes them."""
    return np.array(xy, dtype=float)


def test_a_new_board_holds_the_mission_tasks_open_and_unallocated():
    board = TaskBoard(MISSION)
    assert len(board) == 3 and board.tasks == TASKS
    assert board.agent_names == ('robot1', 'robot2')
    assert list(board.status) == [OPEN] * 3
    assert list(board.allocation) == [-1, -1]
    assert [r.source for r in board.records()] == ['mission'] * 3
    assert board.counts() == {'tasks': 3, 'open': 3, 'in_progress': 0, 'done': 0,
                              'cancelled': 0, 'tasks_added': 0}
    np.testing.assert_array_equal(board.arrays.xy, MISSION.task_arrays().xy)


def test_views_are_read_only():
    board = TaskBoard(MISSION)
    for view in (board.done, board.dwell, board.status):
        with pytest.raises(ValueError):
            view[0] = 1


def test_add_appends_an_open_task_and_returns_its_index():
    board = TaskBoard(MISSION)
    spec = TaskSpec('task3', 0.5, 3.5, radius=0.05)
    assert board.add(spec, 'added') == 3
    assert len(board) == 4 and board.tasks[3] == spec
    assert board.record(3) == TaskRecord(3, spec, 'added')
    assert board.arrays.xy.shape == (4, 2) and tuple(board.arrays.xy[3]) == (0.5, 3.5)
    assert list(board.status) == [OPEN] * 4 and len(board.done) == len(board.dwell) == 4
    assert board.counts()['tasks_added'] == 1
    assert board.mission.tasks == (*TASKS, spec)
    assert board.costs(at(FAR, FAR), 0.0, CostWeights()).shape == (2, 4)
    with pytest.raises(ValueError, match='source'):
        board.add(spec, 'planner')


def test_allocation_sets_in_progress_and_back_to_open():
    board = TaskBoard(MISSION)
    change = board.set_allocation([0, 2])
    assert change == BoardChange(status_changed=(0, 2))
    assert list(board.status) == [IN_PROGRESS, OPEN, IN_PROGRESS]
    assert board.set_allocation([0, 2]) == NO_CHANGE
    assert board.set_allocation([-1, 2]).status_changed == (0,)
    assert list(board.status) == [OPEN, OPEN, IN_PROGRESS]
    assert list(board.allocation) == [-1, 2]
    with pytest.raises(ValueError):
        board.set_allocation([0])


def test_completion_is_credited_to_the_agent_at_the_task():
    board = TaskBoard(MISSION)
    board.set_allocation([2, 0])
    # robot2 sits on task 0; robot1 is far from task 2.
    change = board.advance(1.5, 0.1, at(FAR, (1.0, 1.0)), [2, 0])
    assert change.completed == (Completion(0, 'robot2', 1.5),)
    assert change.progressed == (0,) and change.status_changed == (0,)
    assert change.changed == (0,)
    record = board.record(0)
    assert (record.done, record.completed_by, record.completed_at, record.status) == (
        True, 'robot2', 1.5, DONE)
    assert not board.done[2] and board.record(2).completed_by == ''
    assert board.counts()['done'] == 1
    # A done task earns nothing more.
    assert board.advance(1.6, 0.1, at(FAR, (1.0, 1.0)), [-1, 0]) == NO_CHANGE


def test_an_agent_that_is_not_working_earns_nothing():
    board = TaskBoard(MISSION)
    assert board.advance(1.0, 0.1, at((1.0, 1.0), FAR), [-1, -1]) == NO_CHANGE
    # At its task, but before the task's window opens.
    board.set_allocation([2, -1])
    assert board.advance(4.9, 0.1, at((2.0, 0.5), FAR), [2, -1]) == NO_CHANGE
    change = board.advance(5.0, 0.1, at((2.0, 0.5), FAR), [2, -1])
    assert change.completed == (Completion(2, 'robot1', 5.0),)
    assert TaskBoard(Mission(AGENTS, ())).advance(1.0, 0.1, at(FAR, FAR), [0, -1]) == NO_CHANGE


def test_dwell_is_kept_when_the_agent_leaves_and_resumes():
    board = TaskBoard(MISSION)
    board.set_allocation([1, -1])
    change = board.advance(0.4, 0.4, at((3.0, 3.0), FAR), [1, -1])
    assert change.progressed == (1,) and not change.completed and not change.status_changed
    assert board.dwell[1] == pytest.approx(0.4) and not board.done[1]
    # The agent leaves and is deallocated: the dwell done stays, so the task stays in progress.
    assert board.advance(0.8, 0.4, at((2.0, 2.0), FAR), [1, -1]) == NO_CHANGE
    assert board.set_allocation([-1, -1]) == NO_CHANGE
    assert board.status[1] == IN_PROGRESS and board.dwell[1] == pytest.approx(0.4)
    board.set_allocation([-1, 1])
    assert not board.advance(2.0, 0.5, at(FAR, (3.0, 3.0)), [-1, 1]).completed
    change = board.advance(2.1, 0.1, at(FAR, (3.0, 3.0)), [-1, 1])
    assert change.completed == (Completion(1, 'robot2', 2.1),)
    assert board.status[1] == DONE and board.dwell[1] == pytest.approx(1.0)


def test_merged_changes_keep_both_calls():
    first = BoardChange(progressed=(2,), status_changed=(0,))
    later = BoardChange(progressed=(1, 2), completed=(Completion(1, 'robot1', 3.0),),
                        status_changed=(1,))
    merged = first.merged(later)
    assert merged == BoardChange((1, 2), (Completion(1, 'robot1', 3.0),), (0, 1))
    assert merged.changed == (0, 1, 2)
    assert NO_CHANGE.merged(NO_CHANGE) == NO_CHANGE and NO_CHANGE.changed == ()


def test_costs_are_the_core_cost_model_with_done_tasks_at_zero():
    board = TaskBoard(MISSION)
    board.set_allocation([0, -1])
    board.advance(1.0, 0.1, at((1.0, 1.0), FAR), [0, -1])
    weights = CostWeights(wait=0.5, dwell=0.2)
    xy = at((1.0, 1.0), (4.0, 4.0))
    want = cost_matrix(xy, MISSION.task_arrays(), np.array([True, False, False]), t=1.0,
                       dwell_done=np.zeros(3), coupling=coupling_costs(MISSION),
                       weights=weights)
    np.testing.assert_allclose(board.costs(xy, 1.0, weights), want)
    assert not board.costs(xy, 1.0, weights)[:, 0].any()


def test_records_round_trip_through_the_store():
    board = TaskBoard(MISSION)
    board.set_allocation([1, 0])
    board.advance(0.5, 0.5, at((3.0, 3.0), (1.0, 1.0)), [1, 0])
    board.add(TaskSpec('task3', 0.5, 3.5), 'added')
    with MissionStore() as store:
        store.add_tasks(((r.index, r.spec) for r in board.records()[:3]), 'mission')
        store.add_tasks([(3, board.tasks[3])], 'added')
        store.update_progress(board.records())
        stored = store.tasks()
    assert stored == board.records()
    # On a restart nobody is allocated: task 1 keeps its dwell, so it stays in progress...
    board.set_allocation([1, -1])
    resumed = TaskBoard(MISSION, board.records())
    assert list(resumed.status) == [DONE, IN_PROGRESS, OPEN, OPEN]
    assert resumed.changed_since(board.records()) == ()
    # ...and task 2, in progress only because it was allocated, is open again.
    board.set_allocation([1, 2])
    assert board.status[2] == IN_PROGRESS
    resumed = TaskBoard(MISSION, board.records())
    assert resumed.changed_since(board.records()) == (2,)
    assert resumed.record(0) == board.record(0)
    assert resumed.record(0).completed_by == 'robot2'
    assert resumed.record(1).dwell_done == pytest.approx(0.5)


def test_stored_specs_replace_the_mission_tasks():
    moved = TaskSpec('a', 0.5, 0.5, radius=0.1)
    board = TaskBoard(MISSION, [TaskRecord(0, moved), TaskRecord(1, TASKS[1], 'added')])
    assert board.tasks == (moved, TASKS[1])
    assert board.counts()['tasks_added'] == 1


def test_records_must_be_indexed_from_zero():
    with pytest.raises(ValueError, match='0..m-1'):
        TaskBoard(MISSION, [TaskRecord(1, TASKS[0])])
    with pytest.raises(ValueError, match='source'):
        TaskBoard(MISSION, [TaskRecord(0, TASKS[0], 'unknown')])


def test_refusal_of_a_new_task_names_the_reason():
    board = TaskBoard(MISSION)   # a 4 m world
    ok = TaskSpec('task3', 4.04, 0.0, radius=0.05)
    assert board.refusal(ok, max_tasks=100) is None
    for spec in (TaskSpec('far', 1e30, 1e30, radius=0.05), TaskSpec('edge', 4.1, 1.0, 0.05),
                 TaskSpec('below', 1.0, -0.06, radius=0.05)):
        reason, detail = board.refusal(spec, max_tasks=100)
        assert reason == 'outside_world' and 'outside the world [0, 4]^2' in detail, spec
    assert board.refusal(ok, max_tasks=3) == ('too_many_tasks', '3 tasks, max_tasks is 3')
    nobody = TaskSpec('nobody', 1.0, 1.0, coupling=Coupling(forbidden=('robot1', 'robot2')))
    assert board.refusal(nobody, max_tasks=100)[0] == 'forbidden_for_all'
    assert len(board) == 3  # refusal changes nothing


def test_problems_of_a_loaded_board_include_stored_tasks():
    lidar = TaskSpec('lidar', 1.0, 1.0, coupling=Coupling(required_capability='lidar'))
    stored = [TaskRecord(0, TASKS[0]), TaskRecord(1, lidar),
              TaskRecord(2, TaskSpec('task2', 1e30, 1e30), 'added')]
    board = TaskBoard(MISSION, stored)
    assert [(p.index, p.reason) for p in board.problems()] == [(1, 'no_capable_agent'),
                                                              (2, 'outside_world')]
    assert TaskBoard(MISSION).problems() == ()
