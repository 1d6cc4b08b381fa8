# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The trainer's fast paths give the bits of the plain forms they replace."""

import numpy as np
import pytest

from mission_planner.learning.encoding.order import OrderEncoding
from mission_planner.learning.qlearning import (
    epsilon_at,
    epsilon_row,
    QLearningConfig,
    recipe,
    reward_table,
    step_reward,
    train,
    zero_where,
)
from mission_planner.learning.simulator import BatchSim, SQUARED_REACH


def test_epsilon_row_is_epsilon_at_bit_for_bit():
    cfg = QLearningConfig(total_steps=1_000_003, eps_max=0.7, eps_min=0.05)
    env_t = np.arange(4096, dtype=float)
    for t in (0, 1, 12_345, 995_000, 1_000_000, 2_000_000):
        np.testing.assert_array_equal(epsilon_row(cfg, env_t, t),
                                      epsilon_at(cfg, env_t + (t + 1)))


def test_reward_table_is_step_reward_without_duals():
    cfg = QLearningConfig(n_tasks=3, reward_goal=7.3, reward_step=-0.3, reward_subtask=0.1)
    table = reward_table(cfg)
    for completed in range(4):
        for terminal in (False, True):
            want = step_reward(cfg, np.array([terminal]), np.array([0]), np.array([completed]))
            assert table[2 * completed + terminal] == want[0]


def test_zero_where_and_the_squared_reach():
    values = np.array([-0.0, 0.0, -2.5, 3.0, -1e-300])
    cond = np.array([False, True, True, False, False])
    got, want = zero_where(cond, values), values * ~cond + 0.0
    assert got.tobytes() == want.tobytes()
    # sqrt(d2) <= 1e-9 exactly when d2 <= SQUARED_REACH (around the bound and far from it).
    ulp = np.spacing(SQUARED_REACH)
    d2 = np.concatenate([SQUARED_REACH + ulp * np.arange(-500, 500),
                         np.random.default_rng(0).random(10_000) * 3e-18])
    np.testing.assert_array_equal(d2 <= SQUARED_REACH, np.sqrt(d2) <= 0.0 + 1e-9)


@pytest.mark.parametrize('tasks, thresholds', [(3, OrderEncoding.DEFAULT_THRESHOLDS),
                                               (3, (0.1, 0.2, 0.3)), (2, ())])
def test_pair_rows_are_the_batch_codes_and_open_bits(tasks, thresholds):
    enc = OrderEncoding(2, tasks, thresholds=thresholds)
    rng = np.random.default_rng(tasks)
    sim = BatchSim(2, tasks, OrderEncoding.TABLE_BATCH, rng)
    sim._done[:] = rng.random(sim._done.shape) < 0.4
    flat, done_t = sim.paper_pair_costs()
    costs = sim.paper_costs()
    open_pair = ~np.concatenate([done_t] * 2)
    np.testing.assert_array_equal(flat[open_pair], costs.transpose(1, 2, 0).reshape(
        flat.shape)[open_pair])
    assert np.isposinf(flat[~open_pair]).all()
    codes, ids, open_bits = enc.encode_pair_rows(flat, done_t)
    want_codes, want_ids = enc.encode_batch_ids(sim.alloc, costs, sim.done, finite=True)
    np.testing.assert_array_equal(codes, want_codes)
    np.testing.assert_array_equal(ids, want_ids)
    np.testing.assert_array_equal(open_bits, enc.open_bits_batch(sim.done))


def test_fused_order_path_trains_the_same_table(monkeypatch):
    # The trainer's pair-rows path against its generic one on the same run: the same table.
    cfg = recipe('order', 2, 3, seed=4, total_steps=120_000)
    cfg.num_envs = OrderEncoding.TABLE_BATCH
    fused = train(cfg)
    monkeypatch.setattr(OrderEncoding, 'takes_pair_rows', lambda self, batch: False)
    plain = train(cfg)
    assert fused.table.size == plain.table.size
    np.testing.assert_array_equal(fused.table.q[:fused.table.size],
                                  plain.table.q[:plain.table.size])
    np.testing.assert_array_equal(fused.bellman, plain.bellman)
    np.testing.assert_array_equal(fused.episode_steps, plain.episode_steps)
