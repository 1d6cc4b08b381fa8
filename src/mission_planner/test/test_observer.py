# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The observer: speed and region factors from progress samples, corrected costs."""

import math

import numpy as np
import pytest

from mission_common.motion import step_toward
from mission_planner.observer.estimator import ObserverParams, ProgressObserver

WORLD, SPEED, DT = 4.0, 1.48, 0.05


def drive(observer, true_speed, rng, tasks_each, slow_zone=None, noise=0.01):
    """Drive every agent to ``tasks_each`` random goals; return factors after 3 tasks each."""
    n = len(true_speed)
    xy = rng.uniform(0, WORLD, (n, 2))
    goals = rng.uniform(0, WORLD, (n, 2))
    done, at_three, t = np.zeros(n, dtype=int), [None] * n, 0.0
    while done.min() < tasks_each:
        t += DT
        for i in range(n):
            zone = 0.5 if slow_zone is not None and slow_zone(xy[i]) else 1.0
            xy[i] = step_toward(xy[i], goals[i], SPEED * true_speed[i] * zone * DT)
            observer.observe(i, t, xy[i] + rng.normal(0, noise, 2), goals[i])
            if np.allclose(xy[i], goals[i]):
                done[i] += 1
                goals[i] = rng.uniform(0, WORLD, 2)
                observer.reset_agent(i)
                if done[i] == 3:
                    at_three[i] = observer.speed_factor[i]
    return np.array(at_three)


@pytest.mark.parametrize('seed', [11, 12, 13])
def test_speed_factors_3_to_1_within_10_percent_after_three_tasks(seed):
    true = np.array([1.5, 0.5])
    observer = ProgressObserver(2, WORLD, SPEED)
    estimated = drive(observer, true, np.random.default_rng(seed), 3)
    np.testing.assert_allclose(estimated, true, rtol=0.10)


def test_a_slow_region_is_learned_and_the_region_elsewhere_stays_near_one():
    observer = ProgressObserver(3, WORLD, SPEED, ObserverParams(grid=2))
    drive(observer, np.ones(3), np.random.default_rng(3), 12,
          slow_zone=lambda p: p[0] < 2 and p[1] < 2)
    regions = observer.region_factor
    assert regions[0, 0] < 0.8
    assert regions[1, 1] > 0.85
    # Crossing the slow quarter takes longer than the same distance elsewhere.
    slow = observer.corrected_costs([[1.0]], [[0.2, 0.2]], [[1.8, 1.8]])[0, 0]
    fast = observer.corrected_costs([[1.0]], [[2.2, 2.2]], [[3.8, 3.8]])[0, 0]
    assert slow > 1.2 * fast


def test_an_outlier_moves_the_estimate_a_bounded_amount():
    observer = ProgressObserver(1, WORLD, SPEED)
    drive(observer, np.ones(1), np.random.default_rng(1), 3)
    before = observer.speed_factor[0]
    # A pose jump: 3 m closed in 0.2 s, 10x the nominal rate.
    goal = np.array([3.9, 3.9])
    observer.observe(0, 100.0, [0.1, 0.1], goal)
    error = observer.observe(0, 100.2, goal - (goal - [0.1, 0.1]) * 0.01, goal)
    assert error == pytest.approx(math.log(3.0))
    assert observer.speed_factor[0] < before * 1.1


def test_no_sample_from_jitter_a_stop_or_arrival():
    observer = ProgressObserver(1, WORLD, SPEED)
    goal = [3.0, 3.0]
    assert observer.observe(0, 0.0, [1.0, 1.0], goal) is None
    assert observer.observe(0, 0.05, [1.05, 1.05], goal) is None   # shorter than min_dt
    assert observer.observe(0, 0.3, [1.0, 1.0], goal) is None      # no progress
    assert observer.observe(0, 0.6, goal, goal) is None            # arrived
    assert observer.samples[0] == 0
    assert observer.speed_factor[0] == pytest.approx(1.0)


def test_predicted_arrival_uses_the_corrected_speed():
    observer = ProgressObserver(1, WORLD, SPEED)
    drive(observer, np.array([0.5]), np.random.default_rng(2), 3, noise=0.0)
    eta = observer.predicted_arrival(0, 10.0, [0.0, 0.0], [SPEED, 0.0])
    assert eta == pytest.approx(12.0, rel=0.05)


def test_bad_parameters_are_refused():
    with pytest.raises(ValueError):
        ObserverParams(gain=1.0)
    with pytest.raises(ValueError):
        ObserverParams(limit=1.0)


def _in_quarter(p):
    return p[0] < 2 and p[1] < 2


def test_a_zone_shows_as_its_regions_and_not_as_the_robots_speed():
    # Every robot is as fast as modelled; only the lower-left quarter is slow. The samples fix
    # only f[i] * s[r]: the split must put the zone in its regions.
    observer = ProgressObserver(3, WORLD, SPEED, ObserverParams(grid=2))
    drive(observer, np.ones(3), np.random.default_rng(5), 12, slow_zone=_in_quarter)
    np.testing.assert_allclose(observer.speed_factor, 1.0, atol=0.1)
    regions = observer.region_factor
    assert regions[0, 0] < 0.7
    np.testing.assert_allclose([regions[0, 1], regions[1, 0], regions[1, 1]], 1.0, atol=0.1)


def _straight_samples(observer, i, y, rate, count, t0, x0=0.2):
    """Feed ``count`` samples of agent ``i`` driving east along ``y`` at ``rate`` x the model.

    Each sample is 0.2 s from a start in ``[x0, x0 + 1.3]``.
    """
    for k in range(count):
        x, t = x0 + 0.1 * (k % 14), t0 + k
        observer.observe(i, t, [x, y], [3.95, y])
        observer.observe(i, t + 0.2, [x + 0.2 * rate * SPEED, y], [3.95, y])
        observer.reset_agent(i)


def test_a_region_one_robot_learned_is_not_forgotten_while_another_drives_elsewhere():
    observer = ProgressObserver(2, WORLD, SPEED, ObserverParams(grid=2, gain=0.02))
    # Robot 0 drives through the slow lower-left quarter and the two upper quarters.
    for k in range(20):
        _straight_samples(observer, 0, 1.0, 0.4, 1, 10.0 * k)
        _straight_samples(observer, 0, 3.0, 1.0, 1, 10.0 * k + 4)
        _straight_samples(observer, 0, 3.0, 1.0, 1, 10.0 * k + 7, x0=2.2)
    learned = observer.region_factor[0, 0]
    assert learned < 0.6
    assert observer.speed_factor[0] == pytest.approx(1.0, abs=0.05)
    # Then robot 1 alone, 40 x 1 / gain samples in the upper half: it ages only its own.
    _straight_samples(observer, 1, 3.0, 1.0, 2000, 1000.0)
    assert observer.region_factor[0, 0] == pytest.approx(learned, rel=0.02)
