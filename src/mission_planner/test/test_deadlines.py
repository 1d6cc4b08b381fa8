# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Deadlines against the forecast (pure): late tasks, the explanation's field, the forecast."""

import json
import math

import numpy as np
import pytest

from mission_planner.observer.correction import ModelCorrection
from mission_planner.observer.deadlines import DeadlineMonitor, late_tasks, TaskWindows, with_late
from mission_planner.policy.protocol import DecidedBy
from planner_helpers import ready_core, Stub

SPEED = 1.48
INF = math.inf


def test_a_task_is_late_when_its_predicted_completion_passes_its_deadline():
    # At mission time 10 s: task 0 done in 3 s (13 > 12: late), task 1 in 1 s (11 <= 12),
    # task 2 has no deadline, task 3 is finished (nan).
    late = late_tasks([3.0, 1.0, 50.0, math.nan], [12.0, 12.0, INF, 1.0], 10.0)
    assert late == [{'task': 0, 'predicted_s': 13.0, 'deadline_s': 12.0}]
    assert late_tasks([3.0], [INF], 10.0) == []


def test_windows_matter_only_with_a_deadline_or_a_late_opening():
    assert not TaskWindows(0.0, np.zeros(2), np.full(2, INF)).constrained
    assert TaskWindows(0.0, np.zeros(2), np.array([INF, 5.0])).constrained
    assert TaskWindows(0.0, np.array([0.0, 5.0]), np.full(2, INF)).constrained


def test_the_late_field_is_spliced_into_the_explanation():
    text = json.dumps({'time': 1.0, 'agents': []}, separators=(',', ':'))
    late = [{'task': 2, 'predicted_s': 9.5, 'deadline_s': 8.0}]
    assert json.loads(with_late(text, late)) == {'time': 1.0, 'agents': [], 'late': late}
    assert json.loads(with_late(text, [])) == {'time': 1.0, 'agents': [], 'late': []}
    assert json.loads(with_late('{}', [])) == {'late': []}
    with pytest.raises(ValueError):
        with_late('[]', [])


def test_the_forecast_waits_for_windows_and_adds_the_leg_overhead():
    model = ModelCorrection(1, 4.0, 1.0)
    agent_xy, task_xy = np.array([[0.0, 0.0]]), np.array([[1.0, 0.0], [2.0, 0.0]])
    args = (agent_xy, task_xy, np.array([0]), np.zeros(2, bool), np.ones(1, bool),
            np.ones((1, 2), bool))
    np.testing.assert_allclose(model.forecast(*args).task_eta, [1.0, 2.0])
    # Task 0 opens in 4 s: done at 4, then 1 s to task 1, after the half period it waits.
    f = model.forecast(*args, ready_in=[4.0, 0.0], leg_overhead=0.25)
    np.testing.assert_allclose(f.task_eta, [4.0, 5.25])
    assert f.remaining == pytest.approx(5.25)
    np.testing.assert_allclose(model.forecast(*args, current_overhead=0.5).task_eta, [1.5, 2.5])


def test_the_forecast_follows_a_route_planners_plan():
    model = ModelCorrection(2, 4.0, 1.0)
    agent_xy = np.array([[0.0, 0.0], [4.0, 0.0]])
    task_xy = np.array([[1.0, 0.0], [2.0, 0.0], [3.0, 0.0]])
    args = (agent_xy, task_xy, np.array([0, -1]), np.zeros(3, bool), np.ones(2, bool),
            np.ones((2, 3), bool))
    # List scheduling gives task 2 to robot2 (1 s); the plan has robot1 do 0, 2 and robot2 1.
    assert model.forecast(*args).task_eta[2] == pytest.approx(1.0)
    f = model.forecast(*args, routes=[[0, 2], [1]])
    np.testing.assert_allclose(f.task_eta, [1.0, 2.0, 3.0])


def test_a_plans_later_legs_go_at_their_own_agents_speed():
    # robot2 is twice as slow as modelled: its second task (1 m on from its first) takes 2 s.
    model = ModelCorrection(2, 4.0, 1.0)
    model.observer._theta[1] = math.log(0.5)
    agent_xy = np.array([[0.0, 0.0], [0.0, 2.0]])
    task_xy = np.array([[1.0, 0.0], [1.0, 2.0], [2.0, 2.0]])
    f = model.forecast(agent_xy, task_xy, np.array([0, 1]), np.zeros(3, bool), np.ones(2, bool),
                       np.ones((2, 3), bool), routes=[[0], [1, 2]])
    np.testing.assert_allclose(f.task_eta, [1.0, 2.0, 4.0])


def core_with_windows(deadline: float, now: float = 0.0):
    core = ready_core()
    core.set_policy(3, Stub([2, 1]), DecidedBy.AUCTION_LS)
    core.decide(now)
    monitor = DeadlineMonitor()
    monitor.set_windows(100.0, np.zeros(3), np.array([INF, INF, deadline]))
    return core, monitor


def test_the_monitor_warns_about_a_task_predicted_past_its_deadline():
    # robot1 at (0.5, 0.5) drives 2.55 m to task 2: done in 1.72 s at the modelled speed.
    eta = math.hypot(2.5, 0.5) / SPEED
    core, monitor = core_with_windows(deadline=1.0)
    values = {}
    note = monitor.report(core, 0.0, 100.5, values)      # mission time 0.5 s
    assert monitor.late == [{'task': 2, 'predicted_s': round(0.5 + eta, 3), 'deadline_s': 1.0}]
    assert 'task 2' in note and values['late_tasks'] == '2'
    assert values['mission_time_s'] == '0.50'
    assert float(values['predicted_remaining_s']) == pytest.approx(
        float(core.stats(0.0)['predicted_remaining_s']), abs=0.01)
    # A looser deadline, or the planner's clock earlier in the mission: not late.
    core, monitor = core_with_windows(deadline=3.0)
    assert monitor.report(core, 0.0, 100.5, {}) == '' and monitor.late == []


def test_the_monitor_waits_for_windows_of_the_current_task_count():
    core, monitor = core_with_windows(deadline=1.0)
    assert DeadlineMonitor().check(core, 0.0, 0.0) == []          # no windows yet
    monitor.set_windows(100.0, np.zeros(2), np.array([INF, 1.0]))  # 2 tasks, the core has 3
    assert monitor.check(core, 0.0, 100.5) == []
