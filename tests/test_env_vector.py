"""MissionVectorEnv: a batch of one is MissionEnv step for step; next-step autoreset; make_vec."""

import gymnasium as gym
from gymnasium.vector import AutoresetMode
import numpy as np
import pytest

from mission_planner.learning.env import ENV_ID, MissionEnv, MissionVectorEnv
from mission_planner.learning.qlearning import QLearningConfig


def pick(rng, mask, masked):
    """Draw a random action: among the allowed ones if ``masked``, else any."""
    return int(rng.choice(np.flatnonzero(mask) if masked else np.arange(len(mask))))


def assert_same_observation(single, batch, k=0):
    obs, info = single
    vobs, vinfo = batch
    assert np.array_equal(obs, vobs[k])
    for key in ('action_mask', 'perm', 'alloc', 'done'):
        assert np.array_equal(info[key], vinfo[key][k]), key
    assert np.allclose(info['costs'], vinfo['costs'][k])


@pytest.mark.parametrize('fields, observation, masked', [
    ({'n_tasks': 3, 'encoding': 'order', 'mask_idle': True}, 'index', True),
    ({'n_tasks': 2, 'mask_dual': False, 'reward_subtask': 0.5}, 'vector', False),
    ({'n_agents': 3, 'n_tasks': 2, 'encoding': 'rank'}, 'index', False),
])
def test_batch_of_one_takes_the_single_env_steps_across_episodes(fields, observation, masked):
    cfg = QLearningConfig(**fields)
    single = MissionEnv(cfg, max_steps=12, observation=observation)
    batch = MissionVectorEnv(1, cfg, max_steps=12, observation=observation)
    now = single.reset(seed=7)
    vnow = batch.reset(seed=7)
    assert_same_observation(now, vnow)
    rng = np.random.default_rng(0)
    ends = set()
    for _ in range(120):
        action = pick(rng, now[1]['action_mask'], masked)
        obs, reward, terminated, truncated, info = single.step(action)
        vobs, vreward, vterm, vtrunc, vinfo = batch.step(np.array([action]))
        assert (vreward[0], vterm[0], vtrunc[0]) == (reward, terminated, truncated)
        assert_same_observation((obs, info), (vobs, vinfo))
        now = obs, info
        if terminated or truncated:
            ends.add('terminated' if terminated else 'truncated')
            now = single.reset()
            vobs, vreward, vterm, vtrunc, vinfo = batch.step(np.array([action]))
            assert (vreward[0], vterm[0], vtrunc[0]) == (0.0, False, False)
            assert_same_observation(now, (vobs, vinfo))
    assert ends == {'terminated', 'truncated'}


def test_an_ended_env_restarts_on_the_next_step_while_the_others_go_on():
    envs = MissionVectorEnv(8, QLearningConfig(n_tasks=2, mask_idle=True), max_steps=6)
    obs, info = envs.reset(seed=3)
    assert envs.observation_space.contains(obs)
    assert info['action_mask'].shape == (8, 9) and info['_action_mask'].all()
    restarted = 0
    for _ in range(40):
        ended = envs._ended.copy()
        steps = envs.sim.steps.copy()
        action = np.array([int(np.flatnonzero(m)[0]) for m in info['action_mask']])
        obs, reward, terminated, truncated, info = envs.step(action)
        assert envs.observation_space.contains(obs)
        assert not (terminated & truncated).any()
        assert np.array_equal(envs.sim.steps, np.where(ended, 0, steps + 1))
        assert (reward[ended] == 0).all() and not (terminated | truncated)[ended].any()
        assert not info['done'][ended].any()
        assert (truncated == (envs.sim.steps >= 6) & ~terminated).all()
        restarted += int(ended.sum())
    assert restarted > 8


def test_make_vec_builds_the_vector_env_with_the_keyword_arguments():
    envs = gym.make_vec(ENV_ID, num_envs=5, vectorization_mode='vector_entry_point',
                        n_tasks=3, encoding='order', max_steps=9)
    inner = envs.unwrapped
    assert isinstance(inner, MissionVectorEnv)
    assert inner.metadata['autoreset_mode'] == AutoresetMode.NEXT_STEP
    assert (inner.num_envs, inner.config.n_tasks, inner.max_steps) == (5, 3, 9)
    assert envs.single_action_space == gym.spaces.Discrete(16)
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (5,) and envs.observation_space.contains(obs)
    obs, reward, terminated, truncated, _ = envs.step(envs.action_space.sample())
    assert reward.shape == terminated.shape == truncated.shape == (5,)


def test_vector_env_refuses_render_modes_and_steps_before_reset():
    with pytest.raises(ValueError):
        MissionVectorEnv(2, render_mode='rgb_array')
    with pytest.raises(gym.error.ResetNeeded):
        MissionVectorEnv(2).step(np.zeros(2, dtype=np.int64))
