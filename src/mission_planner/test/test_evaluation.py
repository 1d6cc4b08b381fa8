# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Paired evaluation, live-locks kept, Table III row schema."""

import math

import numpy as np

from mission_planner.experiments.evaluation import (
    episode_mission,
    evaluate_policy,
    optimal_result,
    paired_diff_ci95,
    PolicyResult,
    run_batch,
    run_sequential,
    table3,
)
from mission_planner.learning.qlearning import recipe, train
from mission_planner.policy.greedy import GreedyPolicy
from mission_planner.policy.protocol import PolicyBase

TABLE3_KEYS = {'agents', 'tasks', 'encoding', 'states', 'actions', 'train_steps',
               'train_seconds', 'learned_steps', 'greedy_steps', 'optimal_steps',
               'learned_ci95', 'greedy_ci95', 'livelocks'}


class Idle(PolicyBase):
    """Never allocates: every episode is a live-lock."""

    name = 'idle'

    def decide(self, inputs):
        return np.full(len(inputs.alloc), -1, dtype=np.int64)


def test_episodes_are_seeded_and_paired():
    a = episode_mission(5, 3, 2, 3)
    b = episode_mission(5, 3, 2, 3)
    c = episode_mission(5, 4, 2, 3)
    assert a == b and a != c


def test_livelocks_are_counted_not_dropped():
    res = run_sequential(Idle(), 2, 2, 20, seed=0, max_steps=15)
    assert res.livelocks == 20 and (res.steps == 15).all() and res.mean == 15


def test_batch_and_sequential_learned_evaluation_agree():
    pol = train(recipe('order', 2, 3, seed=1, total_steps=150_000)).policy()
    seq = run_sequential(pol, 2, 3, 80, seed=2)
    bat = run_batch(train(recipe('order', 2, 3, seed=1, total_steps=150_000)).policy(), 2, 3,
                    80, seed=2)
    np.testing.assert_array_equal(seq.steps, bat.steps)
    assert seq.fallbacks == bat.fallbacks
    assert evaluate_policy(pol, 2, 3, 80, seed=2).mean == bat.mean


def test_confidence_intervals():
    r = PolicyResult('x', np.array([1, 2, 3, 4] * 25), np.zeros(100, bool))
    assert r.ci95 == 1.96 * np.std([1, 2, 3, 4] * 25, ddof=1) / 10
    same = paired_diff_ci95(r, r)
    assert same == (0.0, 0.0)
    other = PolicyResult('y', r.steps + 1, r.livelock)
    assert paired_diff_ci95(other, r) == (1.0, 0.0)


def test_optimal_is_a_lower_bound_for_greedy():
    opt = optimal_result(2, 3, 100, seed=1)
    greedy = run_batch(GreedyPolicy(), 2, 3, 100, seed=1)
    assert (greedy.steps >= opt.steps).all()


def test_table3_rows_have_the_schema():
    pols = [train(recipe(enc, 2, 1, seed=0, total_steps=50_000)).policy()
            for enc in ('paper', 'order')]
    rows = table3(pols, episodes=50, seed=0,
                  training={('paper', 1): {'train_steps': 50_000, 'train_seconds': 0.1}})
    assert len(rows) == 2
    for row in rows:
        assert TABLE3_KEYS <= set(row)
        assert row['agents'] == 2 and row['tasks'] == 1 and row['actions'] == 4
        assert row['greedy_steps'] == rows[0]['greedy_steps']      # shared, paired
        assert row['optimal_steps'] <= row['greedy_steps']
        assert isinstance(row['livelocks'], int)
    assert rows[0]['states'] == 36 and rows[0]['train_steps'] == 50_000
    assert math.isnan(rows[1]['train_seconds'])
