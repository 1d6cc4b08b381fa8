# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Goal poses: sent on an allocation change, sent again without progress (goal_tracker)."""

import math

import numpy as np

from mission_planner.core.goals import GoalTracker
from planner_helpers import ready_core, TASKS

BOTH = np.array([True, True])
TOL = 0.05
RETRY = {'retry_s': 1.0, 'progress_eps': 0.01, 'arrive_tol': TOL}


# -- through the core ------------------------------------------------------------------------

def test_goals_are_sent_on_change_and_resent_only_without_progress():
    core = ready_core(goal_retry_s=1.0)
    d = core.decide(0.0)
    assert set(d.goals) == {0, 1}
    assert core.goal_xy(0) == (1.0, 1.0)
    assert core.goals_due(0.5) == []
    core.set_odom(0, (0.8, 0.8), 0.9)  # robot1 progresses, robot2 does not move
    core.set_odom(1, (3.5, 3.5), 0.9)
    assert core.goals_due(0.9) == []
    assert core.goals_due(1.0) == [1]  # no progress for goal_retry_s: sent again
    assert core.goals_due(1.1) == []  # counts as sent at 1.0
    core.set_odom(0, (0.8, 0.8), 1.8)
    core.set_odom(1, (3.5, 3.5), 1.8)
    assert core.goals_due(1.95) == [0]  # last progress at 0.9
    assert core.counters['goals_resent'] == 2
    core.set_odom(0, (1.0, 1.0), 2.5)  # at its goal (dwelling): never resent
    core.set_odom(1, (3.5, 3.5), 2.5)
    assert 0 not in core.goals_due(5.0)
    d = core.decide(2.6)
    assert d.goals == ()  # unchanged allocations need no new goal


def test_a_shrinking_task_count_drops_goals_on_tasks_that_are_gone():
    core = ready_core()
    core.set_policy(3, None)
    core.decide(0.0)
    assert core.goal_xy(1) == tuple(TASKS[1])
    core.set_tasks(TASKS[:1])
    core.set_costs(np.ones((2, 1)))
    core.set_status([0])
    assert core.goal_xy(0) == tuple(TASKS[0]) and core.goal_xy(1) is None
    assert core.alloc.tolist() == [0, -1]


# -- GoalTracker -----------------------------------------------------------------------------

def at(distances):
    """``distance(i, j)`` from a table ``{(i, j): d}``; unknown pairs are far."""
    return lambda i, j: distances.get((i, j), 10.0)


def test_assign_returns_the_agents_whose_allocation_changed_to_a_task():
    goals = GoalTracker(3)
    sent = goals.assign(np.array([0, -1, 2]), np.array([-1, -1, 2]), at({}), 0.0, arrive_tol=TOL)
    assert sent == (0,)  # robot3 keeps task 2: no new goal; robot2 has none
    assert [goals.task(i) for i in range(3)] == [0, -1, -1]  # robot3's goal was never sent
    sent = goals.assign(np.array([1, 0, -1]), np.array([0, -1, 2]), at({}), 1.0, arrive_tol=TOL)
    assert sent == (0, 1) and [goals.task(i) for i in range(3)] == [1, 0, -1]


def test_a_goal_is_due_after_retry_s_without_progress_and_then_counts_as_sent():
    goals = GoalTracker(1)
    goals.assign(np.array([0]), np.array([-1]), at({(0, 0): 2.0}), 0.0, arrive_tol=TOL)
    assert goals.due(0.9, np.array([True]), at({(0, 0): 2.0}), **RETRY) == []
    assert goals.due(1.0, np.array([True]), at({(0, 0): 2.0}), **RETRY) == [0]
    assert goals.due(1.5, np.array([True]), at({(0, 0): 2.0}), **RETRY) == []
    assert goals.due(2.0, np.array([True]), at({(0, 0): 2.0}), **RETRY) == [0]


def test_progress_postpones_the_resend_but_only_by_more_than_progress_eps():
    goals = GoalTracker(1)
    goals.assign(np.array([0]), np.array([-1]), at({(0, 0): 2.0}), 0.0, arrive_tol=TOL)
    assert goals.due(0.8, np.array([True]), at({(0, 0): 1.5}), **RETRY) == []
    assert goals.due(1.5, np.array([True]), at({(0, 0): 1.495}), **RETRY) == []  # 0.8 + 1.0
    assert goals.due(1.8, np.array([True]), at({(0, 0): 1.495}), **RETRY) == [0]


def test_no_resend_at_the_goal_for_unavailable_agents_or_unknown_positions():
    goals = GoalTracker(3)
    distances = {(0, 0): 0.04, (1, 1): 3.0, (2, 2): math.nan}
    goals.assign(np.array([0, 1, 2]), np.full(3, -1), at(distances), 0.0, arrive_tol=TOL)
    assert goals.due(5.0, np.array([True, False, True]), at(distances), **RETRY) == []
    assert goals.due(5.0, np.array([True, True, True]), at(distances), **RETRY) == [1]


def test_dropped_tasks_have_no_goal():
    goals = GoalTracker(2)
    goals.assign(np.array([0, 2]), np.full(2, -1), at({}), 0.0, arrive_tol=TOL)
    goals.drop_tasks_from(2)
    assert (goals.task(0), goals.task(1)) == (0, -1)
    assert goals.due(9.0, BOTH, at({}), **RETRY) == [0]


def test_a_switch_keeps_the_progress_clock_unless_the_robot_reached_the_goal_it_leaves():
    goals = GoalTracker(2)
    goals.assign(np.array([0, 1]), np.full(2, -1), at({(0, 0): 2.0, (1, 1): 2.0}), 0.0,
                 arrive_tol=TOL)
    # robot1 reached task 0, robot2 never moved; both are switched at 3.0.
    moved = at({(0, 0): 0.0, (0, 2): 1.0, (1, 1): 2.0, (1, 3): 1.0})
    goals.due(2.5, BOTH, moved, **RETRY)
    goals.assign(np.array([2, 3]), np.array([0, 1]), moved, 3.0, arrive_tol=TOL)
    assert goals.stalled(3.5, moved, TOL).tolist() == [0.5, 3.5]
