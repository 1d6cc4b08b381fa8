"""The gymnasium wrapper: env_checker, masks in info, rewards, termination."""

import warnings

from gymnasium.utils.env_checker import check_env
import numpy as np
import pytest

from mission_planner.env import MissionEnv
from mission_planner.qlearning import QLearningConfig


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
