# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The planner core's observer: fed by odometry toward goals, corrected costs, the forecast."""

import math

import numpy as np
import pytest

from mission_planner.observer.correction import ModelCorrection
from mission_planner.policy.protocol import DecidedBy
from planner_helpers import ready_core, Stub, TASKS

SPEED = 1.48


class Recorder(Stub):
    """A stub that keeps the costs it was asked with."""

    def decide(self, inputs):
        self.costs = np.array(inputs.costs)
        return super().decide(inputs)


def drive(core, i, start, goal, speed, t0, seconds, dt=0.05):
    """Move agent ``i`` straight from ``start`` toward ``goal`` at ``speed``; return the time."""
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    direction = (goal - start) / np.linalg.norm(goal - start)
    t = t0
    for k in range(1, int(seconds / dt) + 1):
        t = t0 + k * dt
        core.set_odom(i, start + direction * speed * k * dt, t)
    return t


def core_on_task(**settings):
    # robot1 at (0.5, 0.5) goes to task 2 (3, 1): a long leg to learn from.
    core = ready_core(**settings)
    policy = Recorder([2, 1])
    core.set_policy(3, policy, DecidedBy.AUCTION_LS)
    core.decide(0.0)
    assert core.goal_xy(0) == (3.0, 1.0)
    return core, policy


@pytest.mark.parametrize('correction', [True, False])
def test_a_slow_agent_is_learned_from_odometry_and_its_costs_corrected(correction):
    core, policy = core_on_task(model_correction=correction)
    nominal = policy.costs.copy()
    # robot1 drives at half the modelled speed, for 1.2 s (0.9 m of the 2.55 m leg).
    t = drive(core, 0, (0.5, 0.5), (3.0, 1.0), 0.5 * SPEED, 0.0, 1.2)
    factor = core.model.observer.speed_factor[0]
    assert 0.5 < factor < 0.8           # learning toward 0.5 (the prior of 1 still pulls)
    core.decide(t)
    ratio = policy.costs[0] / (core.live_costs(1 / 4.0)[0])
    if correction:
        np.testing.assert_allclose(ratio, 1 / factor, rtol=0.2)
    else:
        np.testing.assert_allclose(ratio, 1.0)
    # robot2 never drove: its costs are as nominal in both cases.
    np.testing.assert_allclose(policy.costs[1], nominal[1])
    stats = core.stats(t)
    assert stats['speed_factor/robot1'] == f'{factor:.3f}'
    assert stats['speed_factor/robot2'] == '1.000'
    assert stats['prediction_error/robot1'] != 'nan'
    assert stats['prediction_error/robot2'] == 'nan'
    assert stats['model_correction'] is correction


def test_no_sample_without_a_goal_or_while_at_it():
    core = ready_core()
    drive(core, 0, (0.5, 0.5), (3.0, 1.0), SPEED, 0.0, 1.0)  # no decision yet: no goal
    assert core.model.observer.samples[0] == 0
    core, _ = core_on_task()
    for k in range(20):  # dwelling at a task: within arrive_tol of the goal
        core.set_odom(0, (3.0 - 0.01, 1.0), 0.1 * k)
    assert core.model.observer.samples[0] == 0


def test_a_new_goal_starts_a_new_sample():
    core, policy = core_on_task()
    core.set_odom(0, (0.5, 0.5), 0.0)
    policy.alloc = np.array([0, 1])   # robot1 turns to task 0 before a sample completes
    core.decide(0.1)
    assert core.goal_xy(0) == (1.0, 1.0)
    # A pose 0.2 s later, nearer task 0 than robot1 was to task 2: no rate from two goals.
    core.set_odom(0, (0.6, 0.6), 0.3)
    assert core.model.observer.samples[0] == 0


def test_forecast_finishes_current_tasks_then_deals_out_the_open_ones():
    model = ModelCorrection(2, 4.0, 1.0)
    agent_xy = np.array([[0.0, 0.0], [4.0, 0.0]])
    task_xy = np.array([[1.0, 0.0], [2.0, 0.0], [4.0, 3.0]])
    allowed = np.ones((2, 3), dtype=bool)
    f = model.forecast(agent_xy, task_xy, np.array([0, -1]), np.zeros(3, bool), np.ones(2, bool),
                       allowed)
    # robot1: 1 s to task 0, then task 1 at 2 s; robot2: task 2 at 3 s, first free.
    np.testing.assert_allclose(f.task_eta, [1.0, 2.0, 3.0])
    assert f.remaining == pytest.approx(3.0)
    # robot2 is twice as slow as modelled: task 2 would take it 6 s; robot1 gets there first,
    # after tasks 0 and 1 (2 s), in sqrt(13) s more.
    model.observer._theta[1] = math.log(0.5)
    f = model.forecast(agent_xy, task_xy, np.array([0, -1]), np.zeros(3, bool), np.ones(2, bool),
                       allowed)
    assert f.remaining == pytest.approx(2.0 + math.sqrt(13.0))
    assert np.isfinite(f.task_eta).all()
    # Nothing left: 0; nobody may do the open task: nan.
    done = np.ones(3, bool)
    assert model.forecast(agent_xy, task_xy, np.array([-1, -1]), done, np.ones(2, bool),
                          allowed).remaining == 0.0
    assert math.isnan(model.forecast(agent_xy, task_xy, np.array([-1, -1]), np.zeros(3, bool),
                                     np.zeros(2, bool), allowed).remaining)


def test_the_core_reports_a_live_forecast():
    core, _ = core_on_task()
    before = float(core.stats(0.0)['predicted_remaining_s'])
    # Nominal: robot1 2.55 m to task 2, robot2 0.71 m to task 1 and then 2.83 m to task 0,
    # which it reaches before robot1 would (2.55 + 2 m); the second leg starts at a decision,
    # half a decision period (0.5 s) later on average.
    robot2 = np.hypot(0.5, 0.5) + np.hypot(*(TASKS[1] - TASKS[0]))
    assert before == pytest.approx(robot2 / SPEED + 0.25, abs=0.01)
    t = drive(core, 0, (0.5, 0.5), (3.0, 1.0), 0.5 * SPEED, 0.0, 1.2)
    stats = core.stats(t)
    assert float(stats['predicted_remaining_s']) > before - 1.2  # slower than modelled
    assert float(stats['predicted_completion_s']) == pytest.approx(
        t + float(stats['predicted_remaining_s']), abs=0.02)
