# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The planner's task inputs (mission_planner.core.snapshot, fleet_odometry).

The consistent snapshot of the three task topics, costs advanced by odometry, the inputs a
policy decides from, and who is available.
"""

import math

import numpy as np
import pytest

from mission_planner.core.odometry import FleetOdometry
from mission_planner.core.planner_core import check_allocation, PlannerCore
from mission_planner.core.snapshot import (
    KEEP_SIZES,
    live_costs,
    policy_inputs,
    Snapshot,
    SnapshotAssembler,
)
from mission_planner.policy.protocol import DecidedBy
from planner_helpers import AGENTS, distance_costs, ready_core, TASKS

NO_POSITION = np.full((2, 2), np.nan)


# -- through the core ------------------------------------------------------------------------

def test_not_ready_until_poses_costs_and_status_agree():
    core = PlannerCore(AGENTS)
    core.set_policy(3, None, DecidedBy.GREEDY)
    assert core.decide(0.0) is None and core.poll(0.0) is None
    core.set_tasks(TASKS)
    core.set_costs(np.ones((2, 3)))
    assert not core.ready and core.decide(0.0) is None
    core.set_status([0, 0, 0])
    assert core.ready and core.n_tasks == 3


def test_a_message_of_the_wrong_size_never_replaces_the_last_good_snapshot():
    core = ready_core()
    good = core.snapshot
    core.set_tasks(np.zeros((5, 2)))  # 5 poses: no costs or status agree
    core.set_status([0, 0])  # 2 statuses: neither
    assert core.snapshot is good and core.n_tasks == 3
    # The server republishes costs for 3 tasks: the snapshot follows with the 3-task poses.
    core.set_costs(np.full((2, 3), 2.0))
    assert core.n_tasks == 3 and core.snapshot.costs[0, 0] == 2.0
    np.testing.assert_array_equal(core.snapshot.xy, TASKS)
    with pytest.raises(ValueError):
        core.set_costs(np.ones((3, 3)))  # rows must be the agents (the node rejects it first)


def test_an_added_task_is_used_once_all_three_topics_have_it():
    core = ready_core()
    core.decide(0.1)
    xy4 = np.vstack([TASKS, [[0.2, 3.8]]])
    core.set_tasks(xy4)
    core.set_status([0, 0, 0, 0])
    assert core.n_tasks == 3
    core.set_costs(distance_costs(core.odom_xy, xy4))
    assert core.n_tasks == 4
    assert not core.has_policy_for(4)
    d = core.decide(0.2)
    assert d.decided_by == DecidedBy.GREEDY_NO_POLICY  # the node resolves a policy per count
    check_allocation(d.alloc, 2, core.live_costs(), core.snapshot.done)


def test_costs_received_before_odometry_use_the_first_odometry_as_reference():
    core = PlannerCore(AGENTS)
    core.set_tasks(TASKS)
    core.set_costs(distance_costs(np.array([[0.5, 0.5], [3.5, 3.5]])))
    core.set_status([0, 0, 0])
    core.set_odom(0, (0.5, 0.5), 0.0)
    core.set_odom(1, (3.5, 3.5), 0.0)
    core.set_odom(0, (1.0, 0.5), 0.1)
    assert core.live_costs()[0, 0] == pytest.approx(0.5)


def test_live_costs_advance_with_odometry_keeping_inf_and_done():
    core = ready_core(status=(0, 0, 2))
    costs = distance_costs(core.odom_xy)
    costs[0, 1] = math.inf
    costs[:, 2] = 0.0
    core.set_costs(costs)
    core.set_odom(0, (1.0, 0.5), 0.1)  # robot1 moves 0.5 m toward task 0
    live = core.live_costs()
    assert live[0, 0] == pytest.approx(0.5)
    assert live[0, 1] == math.inf and (live[:, 2] == 0).all()
    np.testing.assert_allclose(live[1], costs[1])
    core.set_odom(0, (1.0, 1.0), 0.2)  # on the task: never negative
    assert core.live_costs()[0, 0] == pytest.approx(0.0)


# -- SnapshotAssembler -----------------------------------------------------------------------

def test_the_assembler_reports_task_count_changes_only():
    tasks = SnapshotAssembler(2)
    assert not tasks.add_poses(TASKS) and not tasks.add_costs(np.ones((2, 3)), NO_POSITION)
    assert tasks.snapshot is None
    assert tasks.add_status([0, 0, 0])  # the first snapshot is a change
    assert not tasks.add_status([0, 2, 0])  # same count: a new snapshot, no change
    assert tasks.snapshot.done.tolist() == [False, True, False]
    assert not tasks.add_status([0, 2, 0, 0]) and tasks.snapshot.n_tasks == 3
    assert not tasks.add_poses(np.vstack([TASKS, [[2.0, 2.0]]]))
    assert tasks.add_costs(np.ones((2, 4)), NO_POSITION) and tasks.snapshot.n_tasks == 4


def test_the_most_recently_completed_task_count_wins():
    tasks = SnapshotAssembler(2)
    for m in (3, 4):
        tasks.add_poses(np.zeros((m, 2)))
        tasks.add_costs(np.ones((2, m)), NO_POSITION)
        tasks.add_status([0] * m)
    assert tasks.snapshot.n_tasks == 4
    tasks.add_status([1, 0, 0])  # completes 3 again, later than 4
    assert tasks.snapshot.n_tasks == 3 and tasks.snapshot.status[0] == 1


def test_only_the_last_few_task_counts_are_remembered_per_topic():
    tasks = SnapshotAssembler(1)
    tasks.add_poses(np.zeros((1, 2)))
    for m in range(2, KEEP_SIZES + 2):  # KEEP_SIZES newer pose counts push out 1 task
        tasks.add_poses(np.zeros((m, 2)))
    tasks.add_costs(np.ones((1, 1)), np.zeros((1, 2)))
    tasks.add_status([0])
    assert tasks.snapshot is None  # the 1-task poses were forgotten before the others came
    tasks.add_poses(np.zeros((1, 2)))
    assert tasks.snapshot.n_tasks == 1


def test_the_assembler_checks_cost_rows_and_copies_the_reference():
    tasks = SnapshotAssembler(2)
    with pytest.raises(ValueError, match='for 2 agents'):
        tasks.add_costs(np.ones((3, 3)), NO_POSITION)
    with pytest.raises(ValueError):
        tasks.add_costs(np.ones(3), NO_POSITION)
    ref = np.zeros((2, 2))
    tasks.add_poses(TASKS)
    tasks.add_costs(np.ones((2, 3)), ref)
    tasks.add_status([0, 0, 0])
    ref[0] = 9.0
    assert (tasks.snapshot.ref_xy == 0).all()


def test_the_first_position_of_an_agent_becomes_the_reference_of_earlier_costs():
    tasks = SnapshotAssembler(2)
    tasks.add_poses(TASKS)
    tasks.add_costs(np.ones((2, 3)), np.array([[0.5, 0.5], [np.nan, np.nan]]))
    tasks.add_status([0, 0, 0])
    tasks.adopt_first_position(1, (3.0, 2.0))
    tasks.adopt_first_position(0, (9.0, 9.0))  # robot1 had a position: kept
    np.testing.assert_array_equal(tasks.snapshot.ref_xy, [[0.5, 0.5], [3.0, 2.0]])


# -- live_costs, policy_inputs ---------------------------------------------------------------

def snapshot(costs, status=(0, 0, 0), ref_xy=((0.5, 0.5), (3.5, 3.5))):
    return Snapshot(TASKS, np.asarray(costs, dtype=float), np.array(status),
                    np.array(ref_xy, dtype=float))


def test_live_costs_leave_unseen_agents_and_scale():
    snap = snapshot(distance_costs(np.array([[0.5, 0.5], [3.5, 3.5]])))
    agent_xy = np.array([[1.0, 0.5], [np.nan, np.nan]])
    live = live_costs(snap, agent_xy, scale=0.25)
    assert live[0, 0] == pytest.approx(0.5 * 0.25)
    np.testing.assert_allclose(live[1], snap.costs[1] * 0.25)
    empty = Snapshot(np.zeros((0, 2)), np.zeros((2, 0)), np.zeros(0, dtype=int), np.zeros((2, 2)))
    assert live_costs(empty, agent_xy).shape == (2, 0)


def test_policy_inputs_mask_unavailable_agents_and_done_tasks():
    snap = snapshot(np.full((2, 3), 2.0), status=(2, 0, 0))
    ins = policy_inputs(snap, np.array([0, 1]), snap.ref_xy, np.array([True, True]), 4.0)
    assert ins.alloc.tolist() == [-1, 1]  # task 0 is done
    np.testing.assert_allclose(ins.costs, 0.5)  # unit-square units
    ins = policy_inputs(snap, np.array([1, 2]), snap.ref_xy, np.array([True, False]), 4.0)
    assert ins.alloc.tolist() == [1, -1] and ins.available.tolist() == [True, False]
    assert ins.done is snap.done


# -- FleetOdometry ---------------------------------------------------------------------------

def test_fleet_odometry_tracks_positions_freshness_and_counts():
    fleet = FleetOdometry(2)
    assert fleet.available(0.0, 1.0).tolist() == [False, False]
    assert math.isnan(fleet.distance(0, (1.0, 1.0)))
    fleet.update(0, (1.0, 2.0), 0.0)
    fleet.update(0, (1.0, 1.0), 0.5)
    fleet.update(1, (4.0, 5.0), 0.2)
    assert fleet.count.tolist() == [2, 1]
    assert fleet.available(1.2, 1.0).tolist() == [True, True]  # robot2 is just 1.0 s old
    assert fleet.available(1.5, 1.0).tolist() == [True, False]
    assert fleet.available(1.6, 1.0).tolist() == [False, False]
    assert fleet.distance(1, (1.0, 1.0)) == pytest.approx(5.0)


def test_fleet_odometry_reports_drop_outs_and_rejoins_once():
    fleet = FleetOdometry(2)
    assert fleet.changes(0.0, 1.0) == []  # nobody seen yet: nothing to say
    fleet.update(0, (1.0, 1.0), 0.0)
    first = fleet.changes(0.1, 1.0)
    assert [(c.agent, c.available, c.first) for c in first] == [(0, True, True)]
    assert fleet.changes(0.2, 1.0) == []  # said once
    fleet.update(1, (2.0, 2.0), 0.5)
    assert [(c.agent, c.first) for c in fleet.changes(0.6, 1.0)] == [(1, True)]
    fleet.update(1, (2.0, 2.0), 1.5)
    (drop,) = fleet.changes(1.6, (1.0, 1.0))  # robot1 is 1.6 s old: dropped out
    assert (drop.agent, drop.available, drop.first) == (0, False, False)
    assert drop.silent_s == pytest.approx(1.6)
    assert fleet.changes(2.0, 1.0) == []
    fleet.update(0, (1.0, 1.0), 4.0)
    fleet.update(1, (2.0, 2.0), 3.9)
    (back,) = fleet.changes(4.0, 1.0)
    assert (back.agent, back.available, back.first) == (0, True, False)
    assert back.silent_s == pytest.approx(4.0)  # from its last pose before it dropped out
    # Per-agent timeouts (an amcl_pose agent's own).
    assert [c.agent for c in fleet.changes(5.4, (10.0, 1.0))] == [1]
    assert fleet.changes(5.4, (10.0, 1.0)) == []


def test_the_core_says_who_dropped_out_and_rejoined_as_log_lines():
    core = ready_core(odom_timeout=(0.5, 1.0))
    assert core.availability_news(0.1) == [
        (False, 'robot1 available: first pose received'),
        (False, 'robot2 available: first pose received')]
    core.set_odom(0, (0.5, 0.5), 0.9)
    assert core.availability_news(1.2) == [
        (True, 'robot2 dropped out: no pose for 1.20 s (timeout 1 s); masked out, its task '
               'goes back to the others')]
    core.set_odom(1, (3.5, 3.5), 3.0)
    assert core.availability_news(3.0) == [
        (True, 'robot1 dropped out: no pose for 2.10 s (timeout 0.5 s); masked out, its task '
               'goes back to the others'),
        (False, 'robot2 rejoined: its pose resumed after 3.0 s')]


# -- re-synchronising the task topics ----------------------------------------------------------

def test_latest_counts_follow_each_topic_and_forgetting_keeps_the_snapshot():
    asm = SnapshotAssembler(2)
    assert asm.latest_counts() == (None, None, None)
    asm.add_poses(TASKS)
    asm.add_costs(distance_costs(((0.5, 0.5), (3.5, 3.5))), NO_POSITION)
    asm.add_status([0, 0, 0])
    asm.add_poses(TASKS[:2])  # a task count only tasks/poses has
    assert asm.latest_counts() == (2, 3, 3)
    assert asm.snapshot.n_tasks == 3
    asm.add_poses(TASKS)  # the 3 again: re-inserted, so the latest
    assert asm.latest_counts() == (3, 3, 3)
    kept = asm.snapshot
    asm.forget_messages()
    assert asm.latest_counts() == (None, None, None) and asm.snapshot is kept
    # What arrives next is assembled from scratch: poses and status alone complete nothing.
    assert not asm.add_poses(TASKS[:2]) and not asm.add_status([0, 0])
    assert asm.snapshot is kept
    assert asm.add_costs(distance_costs(((0.5, 0.5), (3.5, 3.5)), TASKS[:2]), NO_POSITION)
    assert asm.snapshot.n_tasks == 2


def test_the_core_resyncs_its_task_inputs():
    core = ready_core()
    assert core.task_topic_counts() == (3, 3, 3)
    core.resync_tasks()
    assert core.task_topic_counts() == (None, None, None) and core.n_tasks == 3
