# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Q-learning: schedules, table, reproducibility, and learning that can fail."""

import numpy as np
import pytest

from mission_planner.experiments.evaluation import episode_mission, run_batch, wander_rng
from mission_planner.experiments.reference_loop import (
    plain_policy,
    reference_policy,
    train_plain,
    train_reference,
)
from mission_planner.learning.action_space import ActionSpace, canonical_to_real
from mission_planner.learning.encoding.base import perms_of_ids
from mission_planner.learning.policy_file import load_policy, shipped_policy_path
from mission_planner.learning.qlearning import (
    cohort_curve,
    epsilon_at,
    NStepRing,
    QLearningConfig,
    recipe,
    relabel_table,
    step_reward,
    train,
    UpdateMerger,
)
from mission_planner.learning.qtable import QTable
from mission_planner.learning.simulator import MissionSim
from mission_planner.policy.greedy import GreedyPolicy


def test_config_validates_and_round_trips():
    cfg = QLearningConfig(n_tasks=3, encoding='order', encoding_params={'thresholds': [0.2]})
    assert QLearningConfig.from_dict(cfg.to_dict()) == cfg
    for bad in ({'alpha_schedule': 'time'}, {'total_steps': 0}, {'eps_min': 2.0},
                {'gamma': 1.5}, {'alpha_d': 0.0}):
        with pytest.raises(ValueError):
            QLearningConfig(**bad)


def test_table2_defaults():
    cfg = QLearningConfig()
    assert (cfg.eps_min, cfg.eps_max, cfg.alpha_d, cfg.gamma, cfg.total_steps) == (
        0.1, 0.5, 500.0, 0.99, 20_000)
    assert cfg.n_agents == 2 and cfg.n_tasks == 2 and cfg.alpha_schedule == 'global'


def test_epsilon_is_linear_from_max_to_min():
    cfg = QLearningConfig(total_steps=101)
    assert epsilon_at(cfg, 1) == pytest.approx(0.5)
    assert epsilon_at(cfg, 51) == pytest.approx(0.3)
    assert epsilon_at(cfg, 101) == pytest.approx(0.1)
    assert epsilon_at(cfg, 500) == pytest.approx(0.1)


def test_rewards():
    cfg = QLearningConfig(reward_goal=10, reward_step=-1, reward_dual=-5, reward_subtask=2)
    assert step_reward(cfg, False, 0, 0) == -1
    assert step_reward(cfg, True, 0, 1) == 12
    assert step_reward(cfg, False, 1, 0) == -6
    np.testing.assert_array_equal(
        step_reward(cfg, np.array([True, False]), np.array([0, 2]), np.array([0, 0])),
        [10, -11])


def test_sparse_table_finds_and_inserts_rows():
    table = QTable(4)
    rows = table.rows(np.array([50, 7, 50, 900]), np.array([1, 2, 1, 3]))
    assert rows[0] == rows[2] and len(set(rows.tolist())) == 3
    again = table.rows(np.array([900, 7, 123456789012]), np.array([3, 2, 1]))
    assert again[0] == rows[3] and again[1] == rows[1] and table.size == 4
    np.testing.assert_array_equal(table.state_keys()[rows], [50, 7, 50, 900])
    np.testing.assert_array_equal(table.open_of(rows), [1, 2, 1, 3])
    for k in range(3000):   # growth keeps everything
        table.rows(np.array([10_000 + k]), np.array([0]))
    assert table.rows(np.array([7]), np.array([0]))[0] == rows[1]


def test_sparse_table_hash_survives_growth_and_collisions():
    rng = np.random.default_rng(0)
    codes = rng.choice(2 ** 40, 20_000, replace=False)
    codes[:64] = np.arange(64) << 56        # equal low bits: a poor hash would collide
    table = QTable(3)
    seen = {}
    for chunk in np.array_split(rng.permutation(np.concatenate([codes, codes[:5000]])), 37):
        rows = table.rows(chunk, np.zeros(chunk.size, dtype=np.int64))
        for code, row in zip(chunk.tolist(), rows.tolist()):
            assert seen.setdefault(code, row) == row
    assert table.size == codes.size == len(set(seen.values()))
    np.testing.assert_array_equal(table.state_keys()[table.rows(codes, np.zeros_like(codes))],
                                  codes)


def test_table_keeps_the_masked_argmax_of_every_row():
    penalty = np.array([[0.0, -np.inf, 0.0], [0.0, 0.0, 0.0]])
    table = QTable(3, penalty=penalty)
    rows = table.rows(np.array([5, 9]), np.array([0, 1]))
    assert table.best[rows].tolist() == [0, 0] and table.value[rows].tolist() == [0.0, 0.0]
    table.q[rows] = [[1.0, 5.0, 2.0], [1.0, 5.0, 2.0]]
    table.refresh(rows)
    assert table.best[rows].tolist() == [2, 1] and table.value[rows].tolist() == [2.0, 5.0]


def test_training_is_reproducible_and_seeded():
    cfg = QLearningConfig(n_tasks=2, total_steps=30_000, num_envs=256, alpha_schedule='visits',
                          alpha_d=50, encoding='order')
    a, b = train(cfg), train(cfg)
    np.testing.assert_array_equal(a.table.q[:a.table.size], b.table.q[:b.table.size])
    np.testing.assert_array_equal(a.bellman, b.bellman)
    c = train(QLearningConfig(**{**cfg.to_dict(), 'seed': 1}))
    assert c.table.size != a.table.size or not np.array_equal(
        c.table.q[:c.table.size], a.table.q[:a.table.size])


def test_one_task_policy_matches_greedy():
    # With the cost order in the state, one task is "send the nearest agent": the learned
    # policy must find it (greedy is the optimum here).
    cfg = recipe('order', 2, 1, seed=0, total_steps=200_000)
    pol = train(cfg).policy()
    learned = run_batch(pol, 2, 1, 300, seed=7)
    greedy = run_batch(GreedyPolicy(), 2, 1, 300, seed=7)
    assert learned.livelocks == 0
    assert learned.mean <= greedy.mean * 1.01


def test_two_task_policy_beats_greedy():
    cfg = recipe('order', 2, 2, seed=0, total_steps=1_000_000)
    pol = train(cfg).policy()
    learned = run_batch(pol, 2, 2, 400, seed=3)
    greedy = run_batch(GreedyPolicy(), 2, 2, 400, seed=3)
    assert learned.livelocks == 0 and pol.fallbacks == 0
    assert learned.mean < greedy.mean


def test_bellman_error_falls_and_learning_curve_improves():
    res = train(QLearningConfig(n_tasks=2, total_steps=400_000, num_envs=1024,
                                alpha_schedule='visits', alpha_d=50, mask_idle=True))
    k = len(res.bellman) // 10
    assert res.bellman[-k:].mean() < 0.5 * res.bellman[:k].mean()
    t, steps = res.learning_curve(10)
    assert len(t) == 10 and steps[-1] < steps[0]
    assert res.env_steps == 400_000 and res.steps_per_second > 0


def test_cohort_curve_of_a_constant_stream_is_flat_and_drops_unfinished_cohorts():
    # 4 envs, episodes of 5 steps back to back: starts every 5 iterations of 4 env steps.
    starts = np.repeat(np.arange(0, 400, 20), 4)
    t, steps = cohort_curve(starts, np.full(starts.size, 5), horizon=300, bins=6)
    np.testing.assert_array_equal(steps, np.full(6, 5.0))
    assert t[-1] < 300
    assert cohort_curve(starts, np.full(starts.size, 5), horizon=0, bins=6)[0].size == 0


def test_learning_curve_of_a_stationary_stream_is_flat():
    # Pure exploration never changes the behaviour, so every cohort of training episodes has
    # the same length distribution: the curve must be flat to the end (binning by start time
    # without censoring kept only the short late episodes: the last window came out ~50% low).
    cfg = QLearningConfig(n_tasks=3, total_steps=300_000, num_envs=1024, eps_max=1.0,
                          eps_min=1.0, encoding='order', mask_idle=True, seed=1)
    res = train(cfg)
    t, steps = res.learning_curve(8)
    assert len(t) == 8 and t[-1] < res.env_steps - cfg.max_episode_steps * cfg.num_envs
    assert np.abs(steps / steps.mean() - 1).max() < 0.06
    # The same episodes binned by start time up to the end of training: the last window
    # holds only the episodes short enough to have ended, so this check catches that.
    _, biased = cohort_curve(res.episode_start_t, res.episode_steps, res.env_steps, 8)
    assert biased[-1] / biased.mean() - 1 < -0.06


def test_paper_schedule_literal_run():
    # Table II as is (2 x 2, T = 20,000, global alpha): it learns something better than
    # wandering but, as in the paper, stays behind greedy.
    res = train(recipe('paper', 2, 2, seed=0, faithful=True))
    assert res.config.alpha_schedule == 'global' and res.env_steps == 20_000
    pol = res.policy()
    learned = run_batch(pol, 2, 2, 300, seed=0)
    greedy = run_batch(GreedyPolicy(), 2, 2, 300, seed=0)
    assert learned.mean < 3 * greedy.mean


def test_masks_are_never_violated_by_the_learned_policy():
    pol = train(recipe('paper', 2, 3, seed=0, total_steps=200_000)).policy()
    sim = MissionSim()
    for e in range(100):
        res = sim.run_episode(pol, episode_mission(0, e, 2, 3), wander_rng(0, e))
        assert res.dual_allocations == 0
        done_at = res.completed_at
        for k, alloc in enumerate(res.allocations):
            for j in alloc[alloc >= 0]:
                assert done_at[j] < 0 or done_at[j] > k     # never a done task
            # work conserving: both agents busy while 2+ tasks are open.
            open_tasks = int(((done_at < 0) | (done_at > k)).sum())
            assert (alloc >= 0).sum() == min(2, open_tasks)


@pytest.mark.slow
def test_reference_loop_learns_the_same_problem():
    cfg = recipe('order', 2, 1, seed=0, total_steps=30_000)
    out = train_reference(cfg)
    assert out['env_steps'] == 30_000 and out['episodes'] > 1000
    learned = run_batch(reference_policy(cfg, out), 2, 1, 300, seed=7)
    greedy = run_batch(GreedyPolicy(), 2, 1, 300, seed=7)
    assert learned.mean <= greedy.mean * 1.02


def test_plain_loop_learns_and_is_pure_python():
    # The speed yardstick must learn the problem it is timed on: 2 x 1 ties greedy on held-out
    # episodes; taught the opposite (rewarded for every step) it does not (the test can fail).
    cfg = recipe('order', 2, 1, seed=0, total_steps=40_000)
    out = train_plain(cfg)
    assert out['env_steps'] == 40_000 and out['episodes'] > 5000
    assert all(type(v) is float for row in out['q'].values() for v in row)
    greedy = run_batch(GreedyPolicy(), 2, 1, 400, seed=7)
    learned = run_batch(plain_policy(cfg, out), 2, 1, 400, seed=7)
    assert learned.livelocks == 0 and learned.mean <= greedy.mean * 1.01
    wrong = QLearningConfig(**{**cfg.to_dict(), 'reward_step': 1.0, 'reward_goal': -10.0})
    dawdler = run_batch(plain_policy(wrong, train_plain(wrong)), 2, 1, 400, seed=7)
    assert dawdler.mean > greedy.mean * 1.05


def test_n_step_returns():
    # The ring gives the n-step discounted return, shorter at the end of an episode.
    ring = NStepRing(3, 1, 0.5)
    no, one = np.array([False]), np.array([True])
    out = ring.push(np.array([10]), np.array([1]), np.array([1.0]), no, no, np.array([8.0]), 1)
    assert out[0].size == 0
    ring.push(np.array([11]), np.array([2]), np.array([2.0]), no, no, np.array([8.0]), 1)
    rows, act, target = ring.push(np.array([12]), np.array([3]), np.array([4.0]), no, no,
                                  np.array([8.0]), 1)
    assert rows.tolist() == [10] and act.tolist() == [1]
    assert target[0] == pytest.approx(1 + 0.5 * 2 + 0.25 * 4 + 0.125 * 8)
    rows, _, target = ring.push(np.array([13]), np.array([0]), np.array([10.0]), one, one,
                                np.array([99.0]), 1)
    assert sorted(rows.tolist()) == [11, 12, 13]
    got = dict(zip(rows.tolist(), target.tolist()))
    assert got[13] == 10 and got[12] == pytest.approx(4 + 5) and got[11] == pytest.approx(
        2 + 2 + 2.5)
    # n-step training runs, is reproducible and learns 2 tasks.
    cfg = QLearningConfig(**{**recipe('order', 2, 2, total_steps=600_000).to_dict(),
                             'n_step': 3})
    a, b = train(cfg), train(cfg)
    np.testing.assert_array_equal(a.table.q[:a.table.size], b.table.q[:b.table.size])
    learned = run_batch(a.policy(), 2, 2, 300, seed=3)
    greedy = run_batch(GreedyPolicy(), 2, 2, 300, seed=3)
    assert learned.mean < greedy.mean


def test_update_merger_counts_and_means_in_input_order():
    # Each key's targets are summed in input order (the mean's bits depend on it); magnitudes
    # far apart make the order matter.
    rng = np.random.default_rng(0)
    merger = UpdateMerger()
    for space in (7, 300, 5000):
        key = rng.integers(0, space, 3000)
        target = rng.standard_normal(3000) * 10.0 ** rng.integers(-8, 8, 3000)
        uniq, cnt, mean = merger.merge(key, target, space)
        assert sorted(uniq.tolist()) == sorted(set(key.tolist()))
        for k, c, value in zip(uniq.tolist(), cnt.tolist(), mean.tolist()):
            total = 0.0
            for v in target[key == k].tolist():
                total += v
            assert c == (key == k).sum() and value == total / c


def test_relabel_table_is_canonical_to_real():
    space = ActionSpace(2, 3)
    table = relabel_table(space)
    perms = perms_of_ids(np.arange(27), 3)
    for pid, perm in enumerate(perms):
        if len(set(perm.tolist())) < 3:
            continue
        real = canonical_to_real(space.table, np.broadcast_to(perm, (space.size, 3)))
        for i in range(2):
            np.testing.assert_array_equal(table[i, pid * space.size:(pid + 1) * space.size],
                                          real[:, i])


def test_retraining_reproduces_the_shipped_policy():
    # The trainer's arithmetic is fixed: the recipe retrains the shipped 2 x 1 policy exactly
    # (keys, best actions and its float16 Q values).
    shipped = load_policy(shipped_policy_path(2, 1, 'order'))
    again = train(recipe('order', 2, 1, seed=0)).policy()
    np.testing.assert_array_equal(again.keys, shipped.keys)
    np.testing.assert_array_equal(again.best_action, shipped.best_action)
    np.testing.assert_array_equal(again.q.astype(np.float16), shipped.q)
