# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The gymnasium wrapper: env_checker, masks in info, rewards, termination, make kwargs."""

import warnings

import gymnasium as gym
from gymnasium.utils.env_checker import check_env
import numpy as np
import pytest

from mission_planner.learning.env import ENV_ID, MissionEnv
from mission_planner.learning.qlearning import QLearningConfig


@pytest.mark.parametrize('cfg, observation', [
    (QLearningConfig(n_tasks=2), 'index'),
    (QLearningConfig(n_tasks=2), 'vector'),
    (QLearningConfig(n_tasks=3, encoding='order', mask_idle=True), 'index'),
])
def test_passes_the_gymnasium_checker(cfg, observation):
    env = MissionEnv(cfg, observation=observation)
    with warnings.catch_warnings():
        warnings.simplefilter('error')        # the checker's warnings count as failures
        check_env(env, skip_render_check=True)


def test_made_env_with_frames_passes_the_checker_render_checks_included():
    env = gym.make(ENV_ID, n_tasks=3, encoding='order', render_mode='rgb_array')
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        check_env(env.unwrapped)


def test_make_passes_keyword_arguments_to_the_env_and_its_config():
    env = gym.make(ENV_ID, n_agents=3, n_tasks=2, encoding='order', mask_idle=True,
                   max_steps=2, reward_step=-0.5)
    inner = env.unwrapped
    assert isinstance(inner, MissionEnv)
    assert (inner.config.n_agents, inner.config.n_tasks) == (3, 2)
    assert inner.encoding.name == 'order' and inner.config.mask_idle
    assert env.action_space.n == 3 ** 3
    env.reset(seed=0)
    idle = inner.actions.allocs.index((-1, -1, -1))
    _, reward, _, _, _ = env.step(idle)
    assert reward == -0.5
    _, _, terminated, truncated, _ = env.step(idle)
    assert truncated and not terminated
    with pytest.raises(TypeError):
        gym.make(ENV_ID, n_robots=3)


def test_keyword_fields_override_a_given_config():
    env = MissionEnv(QLearningConfig(n_tasks=3, encoding='order'), n_tasks=2)
    assert env.config.n_tasks == 2 and env.config.encoding == 'order'


def test_action_mask_is_the_mask_of_the_open_tasks_in_canonical_order():
    cfg = QLearningConfig(n_tasks=3, encoding='order', mask_idle=True)
    env = MissionEnv(cfg)
    _, info = env.reset(seed=2)
    seen_done = False
    for _ in range(40):
        perm, done = info['perm'], info['done']
        open_bits = sum(1 << c for c, j in enumerate(perm) if not done[j])
        expected = env.actions.mask_one(open_bits, **cfg.rules())
        assert np.array_equal(info['action_mask'], expected.astype(np.int8))
        seen_done |= bool(done.any())
        _, _, terminated, _, info = env.step(int(np.flatnonzero(info['action_mask'])[0]))
        if terminated:
            break
    assert seen_done


def test_render_mode_must_be_declared():
    with pytest.raises(ValueError):
        MissionEnv(render_mode='human')


def test_vector_needs_the_paper_encoding():
    with pytest.raises(ValueError):
        MissionEnv(QLearningConfig(encoding='order'), observation='vector')


def test_episode_with_masked_greedy_actions_terminates_with_goal_reward():
    cfg = QLearningConfig(n_tasks=3, mask_idle=True)
    env = MissionEnv(cfg, max_steps=100)
    obs, info = env.reset(seed=4)
    assert env.observation_space.contains(obs)
    total, steps = 0.0, 0
    while True:
        mask = info['action_mask']
        assert mask.dtype == np.int8 and mask.shape == (16,) and mask.sum() > 0
        action = int(np.flatnonzero(mask)[0])
        obs, reward, terminated, truncated, info = env.step(action)
        total += reward
        steps += 1
        if terminated or truncated:
            break
    assert terminated and not truncated
    assert reward == cfg.reward_goal
    assert total == pytest.approx(cfg.reward_goal + cfg.reward_step * (steps - 1))


def test_dual_allocation_is_penalised_and_truncation_happens():
    cfg = QLearningConfig(n_tasks=2, mask_dual=False)
    env = MissionEnv(cfg, max_steps=3)
    env.reset(seed=0)
    dual = env.actions.allocs.index((0, 0))
    _, reward, terminated, _, _ = env.step(dual)
    if not terminated:
        assert reward == cfg.reward_step + cfg.reward_dual
    idle = env.actions.allocs.index((-1, -1))
    env.reset(seed=1)
    for _ in range(3):
        _, _, terminated, truncated, _ = env.step(idle)
    assert truncated and not terminated
