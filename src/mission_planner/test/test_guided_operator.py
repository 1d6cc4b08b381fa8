# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The simulated operator with a hidden preference, and the guided benchmark's learning curve."""

import numpy as np
import pytest

from mission_common.mission import random_mission
from mission_planner.experiments.simulated_operator import (
    evaluate,
    guided_curve,
    HiddenPreference,
    run_mission,
    SimulatedOperator,
)
from mission_planner.guided.reward import GuidedAdapter
from mission_planner.learning.policy_file import load_policy, shipped_policy_path

NORTH = HiddenPreference('north', agent=1)
# Task 0 south, tasks 1 and 2 north.
TASK_XY = np.array([[0.5, 0.1], [0.5, 0.9], [0.1, 0.8]])
COSTS = np.array([[0.4, 0.8, 0.7], [0.6, 0.2, 0.5]])
OPEN = np.zeros(3, dtype=bool)


@pytest.fixture(scope='module')
def shipped():
    return load_policy(shipped_policy_path(2, 3, 'order'))


def test_the_preferences_say_what_they_allow():
    assert NORTH.allows(0, 1, TASK_XY, 1.0) and not NORTH.allows(1, 1, TASK_XY, 1.0)
    assert NORTH.allows(1, 0, TASK_XY, 1.0)
    typed = HiddenPreference('type', agent=0)
    tags = ['A', 'B', 'A']
    assert typed.allows(0, 0, TASK_XY, 1.0, tags) and not typed.allows(1, 2, TASK_XY, 1.0, tags)
    assert typed.allows(1, 1, TASK_XY, 1.0, tags)
    with pytest.raises(ValueError):
        HiddenPreference('south', agent=0)


def test_the_corner_preference_rules_out_the_north_east_quarter_only():
    corner = HiddenPreference('corner', agent=1)
    # Task 0 south-east, 1 north-east, 2 north-west; 3 on the centre lines (not in the quarter).
    xy = np.array([[0.9, 0.1], [0.8, 0.9], [0.1, 0.8], [0.5, 0.9]])
    assert not corner.allows(1, 1, xy, 1.0) and corner.allows(0, 1, xy, 1.0)
    assert all(corner.allows(1, j, xy, 1.0) for j in (0, 2, 3))
    assert not corner.allows(1, 1, xy * 4.0, 4.0) and corner.allows(1, 2, xy * 4.0, 4.0)
    said = 'is never sent to the north-east quarter'
    assert corner.describe(['robot1', 'robot2']) == f'robot2 {said}'
    assert corner.describe() == f'agent 1 {said}'
    # robot2 on the north-east task 1: the operator gives it to robot1; robot2 on the
    # north-west task 2 (ruled out by ``north``, not by ``corner``) is left alone.
    op = SimulatedOperator(corner, np.random.default_rng(0))
    costs = np.array([[0.4, 0.8, 0.7, 0.5], [0.6, 0.2, 0.5, 0.3]])
    assert op.override([0, 1], costs, np.zeros(4, dtype=bool), xy, 1.0, {}) == (0, 1)
    assert op.override([0, 2], costs, np.zeros(4, dtype=bool), xy, 1.0, {}) is None
    assert SimulatedOperator(NORTH, np.random.default_rng(0)).override(
        [0, 2], costs, np.zeros(4, dtype=bool), xy, 1.0, {}) == (0, 2)
    # robot1 pinned elsewhere: robot2 goes to its nearest allowed task (3, on the centre line).
    assert op.override([0, 1], costs, np.zeros(4, dtype=bool), xy, 1.0, {0: 0}) == (1, 3)


def test_the_operator_overrides_only_what_breaks_its_preference():
    op = SimulatedOperator(NORTH, np.random.default_rng(0))
    assert op.override([1, 0], COSTS, OPEN, TASK_XY, 1.0, {}) is None
    # robot2 on the north task 1: it goes to robot1, the nearest agent allowed it.
    assert op.override([0, 1], COSTS, OPEN, TASK_XY, 1.0, {}) == (0, 1)
    # robot1 is pinned elsewhere: robot2 goes to the nearest task it may do instead.
    assert op.override([0, 1], COSTS, OPEN, TASK_XY, 1.0, {0: 2}) == (1, 0)
    # A pinned agent is never overridden; an inattentive operator says nothing.
    assert op.override([0, 1], COSTS, OPEN, TASK_XY, 1.0, {1: 1}) is None
    never = SimulatedOperator(NORTH, np.random.default_rng(0), attention=0.0)
    assert never.override([0, 1], COSTS, OPEN, TASK_XY, 1.0, {}) is None


def _teach(shipped, preference, seed, missions=30):
    """Run ``missions`` operator missions teaching a fresh adapter; ``(adapter, overrides)``."""
    adapter = GuidedAdapter(2)
    policy = adapter.adopt(shipped)
    total = 0
    for e in range(missions):
        mission = random_mission(np.random.default_rng([seed, e, 0]), 2, 3)
        op = SimulatedOperator(preference, np.random.default_rng([seed, e, 3]))
        rec, policy = run_mission(policy, mission, np.random.default_rng([seed, e, 1]),
                                  preference, adapter=adapter, operator=op, learn=True)
        assert not rec.livelock
        total += rec.overrides
    return adapter, total


def test_an_operator_mission_overrides_and_teaches_the_adapter(shipped):
    adapter, total = _teach(shipped, NORTH, 77)
    assert total == adapter.overrides > 0
    weights = adapter.preference.effective()
    north = [f for f in weights if f.endswith(',1')]
    assert north and all(weights[f][1] > 0 and weights[f][0] == 0 for f in north)


def test_the_adapter_learns_the_corner_as_its_north_east_region(shipped):
    adapter, total = _teach(shipped, HiddenPreference('corner', agent=1), 78)
    assert total == adapter.overrides > 0
    weights = adapter.preference.effective()
    # Only robot2's weight of the north-east cell is learned: the other cells stay free.
    assert weights['region:1,1'][1] > 0 and weights['region:1,1'][0] == 0
    assert all(w[1] == 0 for f, w in weights.items() if f != 'region:1,1')


def test_agreement_rises_to_ninety_percent_within_fifty_overrides(shipped):
    before = evaluate(shipped, NORTH, 2, 3, 80, seed=4242)
    points, adapter = guided_curve(shipped, NORTH, checkpoints=(0, 10, 20, 30, 40, 50),
                                   train_seed=4241, eval_seed=4242, eval_episodes=80,
                                   max_missions=200, quiet_missions=40)
    assert points[0].overrides == 0 and points[0].agreement == pytest.approx(before.agreement)
    assert before.agreement < 0.85
    assert points[-1].overrides <= 50 and points[-1].agreement >= 0.9
    # Learning is what does it: without the lessons the same policy agrees no more.
    frozen = evaluate(shipped, NORTH, 2, 3, 80, seed=4242, adapter=GuidedAdapter(2))
    assert frozen.agreement == pytest.approx(before.agreement)
