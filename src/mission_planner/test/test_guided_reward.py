# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The human-guided reward: task features, the preference term, the human-reward Q update."""

import hashlib

import numpy as np
import pytest

from mission_planner.guided.reward import (
    GuidedAdapter,
    GuidedParams,
    HumanReward,
    override_lessons,
    PreferenceModel,
    task_features,
    task_tag,
)
from mission_planner.learning.action_space import action_index
from mission_planner.learning.policy_file import (
    load_policy,
    read_meta,
    save_versioned,
    SHIPPED_DIR,
    shipped_policy_path,
)
from mission_planner.policy.protocol import DecisionInputs

# Unit square: task 0 south-west, task 1 north-east, task 2 north-west.
TASK_XY = np.array([[0.2, 0.2], [0.8, 0.8], [0.2, 0.7]])
OPEN = np.zeros(3, dtype=bool)


@pytest.fixture(scope='module')
def shipped():
    return load_policy(shipped_policy_path(2, 3, 'order'))


def test_task_tags_and_features():
    assert [task_tag(n) for n in ('A-3', 'A3', 'pickup_12', 'B', 'task0', '7')] == \
        ['A', 'A', 'pickup', 'B', 'task', '7']
    feats = task_features([[0.0, 0.0], [3.9, 1.0], [4.0, 4.0], [2.0, 2.5]], 4.0, 2,
                          tags=['A', 'B', '', 'A'])
    assert feats == [('region:0,0', 'tag:A'), ('region:1,0', 'tag:B'), ('region:1,1',),
                     ('region:1,1', 'tag:A')]


def test_an_override_teaches_who_should_do_the_task():
    model = PreferenceModel(2)
    # The planner had robot2 (1) on the north-east task 1; the operator gives it to robot1.
    losers = override_lessons([0, 1], 0, 1)
    assert losers == [(1, 1)]
    model.learn((0, 1), losers, TASK_XY)
    bias = model.bias(TASK_XY)
    assert bias[1, 1] == pytest.approx(0.25) and bias[0].tolist() == [0, 0, 0]
    assert bias[1, 0] == 0 and bias[1, 2] == 0          # other regions untouched
    # Nobody had the task: the override says what the agent should do instead.
    assert override_lessons([0, -1], 0, 2) == [(0, 0)]
    assert override_lessons([2, -1], 0, 2) == []         # the planner agreed


def test_a_penalty_on_every_region_is_no_preference_and_saturation_forbids():
    corners = np.array([[0.2, 0.2], [0.8, 0.2], [0.2, 0.8], [0.8, 0.8]])
    model = PreferenceModel(2, params=GuidedParams(pref_step=0.5))
    for j in range(4):
        model.learn(None, [(1, j)], corners)             # robot2 forbidden once everywhere
    assert not model.bias(corners).any()
    model.learn(None, [(1, 3)], corners)                 # and once more in the north-east
    assert model.bias(corners)[1].tolist() == [0, 0, 0, 0.5]
    model = PreferenceModel(2)
    for _ in range(3):
        model.learn(None, [(1, 3)], corners)
    costs = np.full((2, 4), 0.3)
    adjusted = model.adjust(costs, corners, np.zeros(4, dtype=bool))
    assert adjusted[1, 3] == pytest.approx(1.05) and np.isfinite(adjusted).all()
    model.learn(None, [(1, 3)], corners)                 # the term reaches max_pref: forbid
    adjusted = model.adjust(costs, corners, np.zeros(4, dtype=bool))
    assert np.isinf(adjusted[1, 3]) and np.isfinite(adjusted[0]).all()
    # Never forbidden to every agent allowed it: robot1 cannot do task 3 here.
    costs[0, 3] = np.inf
    adjusted = model.adjust(costs, corners, np.zeros(4, dtype=bool))
    assert adjusted[1, 3] == pytest.approx(1.3)
    # Finished tasks keep cost 0.
    done = np.array([False, False, False, True])
    assert model.adjust(np.where(done, 0.0, costs), corners, done)[:, 3].tolist() == [0, 0]


def test_type_tags_separate_from_regions():
    model = PreferenceModel(2)
    xy = np.array([[0.2, 0.2], [0.8, 0.2], [0.2, 0.8], [0.8, 0.8]])
    for _ in range(4):   # type-A tasks anywhere go to robot1 instead of robot2
        for j in range(4):
            tags = ['B'] * 4
            tags[j] = 'A'
            model.learn((0, j), [(1, j)], xy, tags=tags)
    bias = model.bias(xy, tags=['A', 'B', 'B', 'A'])
    # robot2's penalties on every region cancel; its type-A penalty stays.
    assert bias[1].tolist() == [1.0, 0.0, 0.0, 1.0] and not bias[0].any()
    restored = PreferenceModel(2)
    restored.load_dict(model.to_dict())
    assert np.array_equal(restored.bias(xy, tags=['A', 'B', 'B', 'A']), bias)


def _free_state(policy):
    rng = np.random.default_rng(5)
    for _ in range(200):
        costs = rng.random((2, 3))
        chosen = policy.decide(DecisionInputs(np.full(2, -1), costs, OPEN))
        if not policy.last.fallback and (chosen >= 0).all():
            return costs, chosen
    raise AssertionError('no visited state found')


def test_human_reward_moves_q_by_a_bounded_step(shipped):
    before = shipped.q.copy()
    costs, chosen = _free_state(shipped)
    agent = 1
    task = next(j for j in range(3) if j != chosen[agent])
    reward = HumanReward(shipped, GuidedParams(q_step=0.5, reward=1.0))
    up = reward.update(np.full(2, -1), costs, OPEN, chosen, winner=(agent, task))
    assert up is not None and up.operator_action != up.planner_action
    adapted = reward.policy
    q_op, q_pl = adapted.q[up.row, up.operator_action], adapted.q[up.row, up.planner_action]
    assert q_pl == pytest.approx(before[up.row, up.planner_action] - 0.5, abs=1e-5)
    assert q_op == pytest.approx(before[up.row, up.operator_action] + 0.5, abs=1e-5)
    for _ in range(30):
        reward.update(np.full(2, -1), costs, OPEN, chosen, winner=(agent, task))
    adapted = reward.policy
    tried = np.isfinite(before[up.row])
    delta = adapted.q[up.row][tried].astype(float) - before[up.row][tried]
    assert np.abs(delta).max() <= 1.0 + 1e-5
    # Two steps apart now: the operator's action decides this state.
    assert adapted.decide(DecisionInputs(np.full(2, -1), costs, OPEN))[agent] == task
    assert np.array_equal(shipped.q, before)                 # the shipped table is untouched
    others = np.ones(len(before), dtype=bool)
    others[up.row] = False
    assert np.array_equal(adapted.best_action[others], shipped.best_action[others])


def test_adapter_counts_overrides_and_skips_agreement(shipped):
    adapter = GuidedAdapter(2)
    adapter.adopt(shipped)
    costs, chosen = _free_state(shipped)
    assert not adapter.override(chosen, 0, int(chosen[0]), TASK_XY)
    other = next(j for j in range(3) if j != chosen[1])
    inputs = (np.full(2, -1), costs, OPEN)
    assert adapter.override(chosen, 1, other, TASK_XY, inputs=inputs)
    assert adapter.overrides == 1 and adapter.q_updates == 1
    assert adapter.policy(3) is not shipped
    assert action_index([-1, -1], 3) == 0


def _digest(directory):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(directory.glob('*.npz'))}


def test_versioned_files_never_overwrite_and_never_touch_the_shipped(tmp_path, shipped):
    shipped_before = _digest(SHIPPED_DIR)
    adapter = GuidedAdapter(2)
    adapter.adopt(shipped)
    adapter.preference.learn((0, 1), [(1, 1)], TASK_XY)
    first = save_versioned(tmp_path, shipped, adapter.to_dict())
    second = save_versioned(tmp_path, shipped, adapter.to_dict())
    assert (first.name, second.name) == ('order_2x3.guided-1.npz', 'order_2x3.guided-2.npz')
    third = save_versioned(tmp_path, load_policy(second), {})
    assert third.name == 'order_2x3.guided-3.npz'
    meta = read_meta(first)
    assert meta['guided']['preference']['weights']['region:1,1'] == [0.0, 0.25]
    reloaded = GuidedAdapter(2)
    reloaded.adopt(load_policy(first))
    assert np.array_equal(reloaded.preference.bias(TASK_XY), adapter.preference.bias(TASK_XY))
    with pytest.raises(ValueError, match='shipped policies are never overwritten'):
        save_versioned(SHIPPED_DIR, shipped, adapter.to_dict())
    assert _digest(SHIPPED_DIR) == shipped_before
