# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Region factors reach the route planners: the scene's leg factors, filled by the observer."""

import numpy as np
import pytest

from mission_planner.experiments.evaluation import episode_mission, wander_rng
from mission_planner.experiments.mismatch import (
    MismatchSpec,
    OracleCorrection,
    parse_zones,
    run_episode,
    run_paired,
    zone_scale,
)
from mission_planner.observer.correction import ModelCorrection
from mission_planner.observer.estimator import ObserverParams
from mission_planner.peers.registry import make_peer
from mission_planner.peers.routes import leg_steps, route_problem
from mission_planner.policy.protocol import DecidedBy, DecisionInputs, Scene
from planner_helpers import ready_core, Stub

AGENTS = np.array([[0.0, 0.0], [1.0, 1.0]])
TASKS = np.array([[0.3, 0.0], [0.0, 0.6], [1.0, 0.5], [0.5, 0.5]])


def _dist(a, b):
    return np.hypot(*(a[:, None, :] - b[None, :, :]).transpose(2, 0, 1))


def _legs(scene, done=(False, False, False, False), available=None):
    costs = np.ones((2, 4))
    return route_problem(costs, np.array(done), available, scene)


@pytest.mark.parametrize('step', [0.1, np.array([0.1, 0.07])])
def test_legs_scale_with_the_factors_and_are_unchanged_without(step):
    plain = Scene(AGENTS, TASKS, step)
    base = _legs(plain)
    steps = np.broadcast_to(step, (2,))
    np.testing.assert_array_equal(base.start_array,
                                  [leg_steps(_dist(AGENTS, TASKS)[i], steps[i]) for i in (0, 1)])
    # Factors of 1 are no factors.
    ones = _legs(Scene(AGENTS, TASKS, step, start_factor=np.ones((2, 4)),
                       between_factor=np.ones((4, 4))))
    np.testing.assert_array_equal(ones.start_array, base.start_array)
    np.testing.assert_array_equal(ones.between_array, base.between_array)
    start = np.ones((2, 4))
    start[0, 2] = 3.0
    between = np.ones((4, 4))
    between[1, 3] = 2.5   # from task 1 to task 3 only
    scaled = _legs(Scene(AGENTS, TASKS, step, start_factor=start, between_factor=between))
    expected = base.start_array.copy()
    expected[0, 2] = leg_steps(3.0 * _dist(AGENTS, TASKS)[0, 2], steps[0])
    assert expected[0, 2] > base.start_array[0, 2]
    np.testing.assert_array_equal(scaled.start_array, expected)
    for i in (0, 1):
        legs = np.array(base.between_array[i])
        legs[1, 3] = leg_steps(2.5 * _dist(TASKS, TASKS)[1, 3], steps[i])
        np.testing.assert_array_equal(scaled.between_array[i], legs)
        assert scaled.between[i][1][3] == legs[1, 3] > base.between[i][1][3]
        # into is the transpose, also when between is no longer symmetric.
        assert scaled.into[i][3][1] == legs[1, 3]
        assert scaled.into[i][1][3] == legs[3, 1]


def test_the_factors_follow_the_open_tasks_and_scale_only_the_part_travelled():
    start = np.ones((2, 4))
    start[:, 3] = 2.0
    scene = Scene(AGENTS, TASKS, 0.1, radius=np.full(4, 0.1), start_factor=start)
    problem = _legs(scene, done=(True, False, True, False))
    assert problem.tasks == [1, 3]
    d = _dist(AGENTS, TASKS)
    np.testing.assert_array_equal(problem.start_array[:, 1], leg_steps(2.0 * (d[:, 3] - 0.1), 0.1))
    np.testing.assert_array_equal(problem.start_array[:, 0], leg_steps(d[:, 1], 0.1, 0.1))


def _learn_slow_quarter(model, rng, samples=400):
    """Drive both agents at the nominal speed, 0.4 x inside the lower-left quarter (grid 2)."""
    for k in range(samples):
        i = k % 2
        xy = rng.uniform(0.2, 3.8, 2)
        goal = rng.uniform(0.0, 4.0, 2)
        direction = (goal - xy) / np.linalg.norm(goal - xy)
        rate = 0.4 if (xy < 2.0).all() else 1.0
        model.observe(i, 10.0 * k, xy, tuple(goal), 0.0)
        model.observe(i, 10.0 * k + 0.25, xy + direction * rate * 0.25, tuple(goal), 0.0)
        model.reset(i)


def test_model_correction_fills_the_leg_factors_from_a_learned_zone():
    model = ModelCorrection(2, 4.0, 1.0, ObserverParams(grid=2))
    agent_xy = np.array([[0.5, 0.5], [3.5, 3.5]])
    task_xy = np.array([[1.5, 1.0], [1.0, 1.5], [3.0, 3.5]])
    inputs = DecisionInputs(np.array([-1, -1]), np.ones((2, 3)), np.zeros(3, bool),
                          np.ones(2, bool), Scene(agent_xy, task_xy, 0.5))
    # No sample yet: the scene is as it was (no factors, the planner's old legs).
    fresh = model.correct(inputs, agent_xy, task_xy)
    assert fresh.scene.start_factor is None and fresh.scene.between_factor is None
    _learn_slow_quarter(model, np.random.default_rng(4))
    regions = model.observer.region_factor
    assert regions[0, 0] < 0.7 * regions[1, 1]
    scene = model.correct(inputs, agent_xy, task_xy).scene
    start, between = scene.start_factor, scene.between_factor
    assert start.shape == (2, 3) and between.shape == (3, 3)
    # Agent 0 and tasks 0, 1 are in the slow quarter; agent 1 and task 2 are not.
    assert start[0, 0] > 1.4 and start[0, 1] > 1.4 and between[0, 1] > 1.4
    assert start[1, 2] == pytest.approx(1.0, abs=0.15)
    np.testing.assert_allclose(between, between.T)
    # The costs' time scale is the same factor over the speed factor.
    np.testing.assert_allclose(model.time_scale(agent_xy, task_xy),
                               start / model.observer.speed_factor[:, None])
    plain = route_problem(inputs.costs, inputs.done, None, inputs.scene)
    slow = route_problem(inputs.costs, inputs.done, None, scene)
    assert slow.start_array[0, 0] > plain.start_array[0, 0]
    assert slow.between_array[0][0][1] > plain.between_array[0][0][1]
    # Without a scene (a policy that plans from costs alone) nothing else changes.
    no_scene = model.correct(DecisionInputs(inputs.alloc, inputs.costs, inputs.done,
                                          inputs.available), agent_xy, task_xy)
    assert no_scene.scene is None


def test_the_oracle_knows_the_zone_and_a_warm_observer_goes_on_learning():
    zones = parse_zones('0,0,0.5,0.5,0.4')
    # Inside the zone a segment takes 1 / 0.4 as long; half of it inside: (1 + 2.5) / 2.
    scale = zone_scale([[0.1, 0.1], [0.1, 0.9]], [[0.4, 0.4], [0.1, 0.1]], zones)
    np.testing.assert_allclose(scale[:, 1], [2.5, 1.75], rtol=0.02)
    oracle = OracleCorrection(MismatchSpec((1.0, 0.5), zones), 2)
    inputs = DecisionInputs(np.array([-1, -1]), np.ones((2, 1)), np.zeros(1, bool),
                          np.ones(2, bool), Scene(np.array([[0.1, 0.1], [0.9, 0.4]]),
                                                  np.array([[0.4, 0.4]]), 0.185))
    out = oracle.correct(inputs, inputs.scene.agent_xy, inputs.scene.task_xy)
    np.testing.assert_allclose(out.scene.step, [0.185, 0.0925])
    assert out.costs[0, 0] == pytest.approx(2.5, rel=0.02)
    assert out.costs[1, 0] == pytest.approx(2.0 * out.scene.start_factor[1, 0])
    mission = episode_mission(7, 0, 3, 5)
    spec = MismatchSpec((1.0,), zones)
    _, model = run_episode(make_peer('auction_ls'), mission, wander_rng(7, 0), spec, True)
    first = model.observer.samples.sum()
    _, again = run_episode(make_peer('auction_ls'), episode_mission(7, 1, 3, 5), wander_rng(7, 1),
                           spec, True, model=model)
    assert again is model and model.observer.samples.sum() > first
    runs = run_paired(lambda: make_peer('auction_ls'), 3, 5, 4, 7, spec,
                      arms=('off', 'on', 'oracle'), warm=True)
    assert set(runs) >= {'off', 'on', 'oracle'}


class SceneRecorder(Stub):
    """A route-planner stub that keeps the scene it was asked with."""

    plans_routes = True

    def decide(self, inputs):
        self.scene = inputs.scene
        return super().decide(inputs)


@pytest.mark.parametrize('correction', [True, False])
def test_the_planner_core_hands_a_route_planner_the_leg_factors(correction):
    core = ready_core(model_correction=correction)
    policy = SceneRecorder([0, 1])
    core.set_policy(3, policy, DecidedBy.AUCTION_LS)
    core.decide(0.0)
    assert policy.scene.start_factor is None
    _learn_slow_quarter(core.model, np.random.default_rng(5))
    core.decide(1.0)
    if correction:
        # robot1 at (0.5, 0.5) and task 0 at (1, 1) are in the slow quarter (4 m world).
        assert policy.scene.start_factor.shape == (2, 3)
        assert policy.scene.start_factor[0, 0] > 1.2
        assert policy.scene.between_factor.shape == (3, 3)
    else:
        assert policy.scene.start_factor is None and policy.scene.between_factor is None
