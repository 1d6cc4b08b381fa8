# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Stuck robots in the planner core (mission_planner.core.stuck), and per-agent speeds.

No ROS: time is passed in. A robot with a goal and a fresh pose that gets no closer for
``stuck_timeout_s`` is masked out until it moves; its pair with the task is penalised.
"""

import numpy as np

from mission_planner.core.stuck import PAIR_PENALTY, penalise, StuckWatch
from mission_planner.policy.protocol import DecidedBy, PolicyBase
from planner_helpers import ready_core


class SceneRecorder(PolicyBase):
    """A route-planner stand-in: keeps the scene it was asked with, allocates nobody."""

    name = 'recorder'
    plans_routes = True

    def __init__(self):
        self.scenes = []

    def decide(self, inputs):
        self.scenes.append((inputs.scene, inputs.costs.copy()))
        return np.full(len(inputs.alloc), -1, dtype=np.int64)


def test_a_robot_without_progress_is_stuck_masked_penalised_and_released_when_it_moves():
    core = ready_core(agent_xy=((0.5, 0.5), (2.9, 3.1)), stuck_timeout_s=2.0,
                      stuck_penalty_s=10.0)
    assert core.decide(0.0).alloc.tolist() == [0, 1]
    # robot1 drives, robot2 reports the same pose for ever.
    for t in np.arange(0.1, 1.95, 0.1):
        core.set_odom(0, (0.5 + 0.2 * t, 0.5 + 0.2 * t), t)
        core.set_odom(1, (2.9, 3.1), t)
        core.goals_due(t)
    assert core.stuck.tolist() == [False, False]
    core.set_odom(1, (2.9, 3.1), 2.1)
    core.set_odom(0, (0.95, 0.95), 2.1)
    core.goals_due(2.1)
    assert core.stuck.tolist() == [False, True]
    assert core.available(2.1).tolist() == [True, False]
    news = core.stuck_news()
    assert news == [(True, 'robot2 stuck: no progress toward task 1 for 2.1 s (stuck_timeout_s '
                           '2); masked out, its task goes to the others, the pair penalised '
                           'for 10 s')]
    assert core.stats(2.1)['stuck'] == 'robot2' and core.stats(2.1)['stuck_episodes'] == 1
    assert core.decide(2.2).alloc[1] == -1
    # Standing still keeps it stuck; 0.1 m away it is released (and gets work again).
    core.set_odom(1, (2.92, 3.1), 2.3)
    assert core.stuck[1]
    core.set_odom(1, (3.0, 3.1), 2.4)
    assert not core.stuck[1] and core.stuck_news() == [(False, 'robot2 moves again: no longer '
                                                                'stuck')]
    assert core.decide(2.5).alloc[1] >= 0


def test_the_penalty_raises_the_pair_for_penalty_s_only():
    watch = StuckWatch(2)
    changes = watch.check(5.0, np.array([-1, 2]), np.array([0.0, 3.0]), np.array([True, True]),
                          np.zeros((2, 2)), timeout_s=3.0, penalty_s=4.0)
    assert [(c.agent, c.stuck, c.task) for c in changes] == [(1, True, 2)]
    assert watch.penalised(8.9) == [(1, 2)] and watch.penalised(9.0) == []
    # Not fresh, or no goal: never stuck; timeout 0: off.
    assert watch.check(9.0, np.array([1, 2]), np.array([9.0, 9.0]), np.array([False, True]),
                       np.zeros((2, 2)), timeout_s=3.0, penalty_s=4.0) == []
    assert StuckWatch(1).check(0.0, np.array([0]), np.array([9.0]), np.array([True]),
                               np.zeros((1, 2)), timeout_s=0.0, penalty_s=4.0) == []
    assert PAIR_PENALTY == 1.0


def test_a_penalised_pair_is_forbidden_while_another_agent_may_do_the_task():
    core = ready_core(agent_xy=((0.5, 0.5), (2.9, 3.1)), stuck_timeout_s=1.0,
                      stuck_penalty_s=30.0)
    core.decide(0.0)
    core.set_odom(1, (2.9, 3.1), 1.5)
    core.goals_due(1.5)
    core.set_odom(1, (3.5, 3.1), 1.6)   # moved: released, the pair still penalised
    core.set_odom(0, (0.5, 0.5), 1.6)
    recorder = SceneRecorder()
    core.set_policy(3, recorder, DecidedBy.LEARNED)
    core.decide(1.7)
    _, costs = recorder.scenes[-1]
    plain = ready_core(agent_xy=((0.5, 0.5), (3.5, 3.1)), now=1.6)
    plain.set_policy(3, other := SceneRecorder(), DecidedBy.LEARNED)
    plain.decide(1.7)
    plain_costs = other.scenes[-1][1]
    assert np.isinf(costs[1, 1]) and np.isfinite(plain_costs[1, 1])
    assert np.allclose(np.delete(costs.ravel(), 4), np.delete(plain_costs.ravel(), 4))
    # Nobody else may do the task (robot1 forbidden it, or unavailable): one world side more.
    alone = penalise(plain_costs * [[np.inf], [1.0]], [(1, 1)], [True, True], [False] * 3)
    assert np.isclose(alone[1, 1], plain_costs[1, 1] + PAIR_PENALTY)
    away = penalise(plain_costs, [(1, 1)], [False, True], [False] * 3)
    assert np.isclose(away[1, 1], plain_costs[1, 1] + PAIR_PENALTY)


def test_each_agents_speed_reaches_the_route_step_with_or_without_correction():
    for correction in (True, False):
        core = ready_core(speed=1.5, step=0.75, speeds=(0.75, 3.0),
                          model_correction=correction)
        recorder = SceneRecorder()
        core.set_policy(3, recorder, DecidedBy.LEARNED)
        core.decide(0.0)
        scene, _ = recorder.scenes[-1]
        np.testing.assert_allclose(np.broadcast_to(scene.step, (2,)), [0.375, 1.5])
    np.testing.assert_allclose(core.model.observer.speed_factor, [0.5, 2.0])
