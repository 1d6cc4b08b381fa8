# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The decision problem as a ``gymnasium.Env`` (one random paper-setting episode per reset).

* Observation: the state code of the chosen encoding (``Discrete(n_states)``), or for the paper
  encoding optionally the Table I vector ``(A_1..A_n, J_1^1..J_m^n)`` (``MultiDiscrete``).
* Action: a joint action index (docs/design.md) in the *canonical task labels* of the current
  observation, so a Q table indexed by observation and action works as is; ``info['perm']``
  maps canonical slots to real tasks (identity for the paper encoding).
* ``info['action_mask']``: int8 ``(A,)``, the actions the training masks allow.
* Reward: :func:`~.qlearning.step_reward` with the config's constants and the trainer's
  dual-allocation count (:func:`~mission_planner.learning.simulator.count_dual`). Dual
  allocation is not refused by the env, only penalised.
* ``render_mode='rgb_array'``: :meth:`MissionEnv.render` returns the one-process mission's
  picture (:mod:`mission_planner.mission_figure`) of the episode so far.

Dynamics: :class:`~.simulator.MissionSim` (the same decision step as the trainer
and the ROS stack). :class:`MissionVectorEnv` is the same problem for a batch of episodes on
:class:`~mission_planner.learning.simulator.BatchSim` (the trainer's simulator).

Importing this module registers ``MissionPlanning-v0``; ``gymnasium.make`` also imports it by
itself when the id names the module (gymnasium 1.x has no plugin entry points)::

    env = gymnasium.make('mission_planner.learning.env:MissionPlanning-v0', n_tasks=3,
                         encoding='order', render_mode='rgb_array')
    envs = gymnasium.make_vec('mission_planner.learning.env:MissionPlanning-v0', num_envs=64)

Keyword arguments other than ``config``, ``max_steps``, ``observation`` and ``render_mode``
(and ``num_envs``) are :class:`~.qlearning.QLearningConfig` fields that override
the config (``n_agents``, ``n_tasks``, ``encoding``, ``mask_idle``, ``reward_dual``, ...).
"""

from dataclasses import replace

import gymnasium as gym
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
import numpy as np

from mission_common.mission import random_mission
from mission_planner.learning.encoding import ActionSpace, canonical_to_real, PaperEncoding
from mission_planner.learning.qlearning import QLearningConfig, step_reward
from mission_planner.learning.simulator import BatchSim, count_dual, DEFAULT_MAX_STEPS, MissionSim

#: The id both envs are registered under.
ENV_ID = 'MissionPlanning-v0'
OBSERVATIONS = ('index', 'vector')


class MissionProblem:
    """What both envs share: the config, its encoding, the spaces and the batched observation.

    :param config: problem, encoding, reward and masks (default :class:`QLearningConfig`()).
    :param observation: ``'index'`` (state code) or ``'vector'`` (paper encoding only).
    :param config_fields: :class:`QLearningConfig` fields replacing those of ``config``.
    """

    def __init__(self, config: QLearningConfig | None, observation: str, config_fields: dict):
        self.config = replace(config or QLearningConfig(), **config_fields)
        self.encoding = self.config.make_encoding()
        n, m = self.config.n_agents, self.config.n_tasks
        self.actions = ActionSpace(n, m)
        # (2^m, A) allowed actions per canonical open-task bitmask: the trainer's mask lookup.
        self.valid = self.actions.rule_tables(**self.config.rules())[0]
        self.action_space = spaces.Discrete(self.actions.size)
        if observation not in OBSERVATIONS:
            raise ValueError(f'observation must be index or vector, got {observation!r}')
        if observation == 'vector':
            if not isinstance(self.encoding, PaperEncoding):
                raise ValueError('the vector observation exists for the paper encoding only')
            self.observation_space = spaces.MultiDiscrete([m + 1] * n + [3] * (n * m))
        else:
            self.observation_space = spaces.Discrete(int(self.encoding.n_states))
        self.observation = observation

    def observe(self, alloc, costs, done):
        """Return ``(obs (B, ...), info)`` of a batch: alloc ``(B, n)``, costs, done ``(B, m)``.

        ``info`` holds ``(B, ...)`` arrays: ``action_mask``, ``perm`` and the inputs.
        """
        codes, perm = self.encoding.encode_batch(alloc, costs, done)
        mask = self.valid[self.encoding.open_bits_batch(done)].astype(np.int8)
        if self.observation == 'vector':
            rows = [self.encoding.decode(int(code)) for code in codes]
            obs = np.array([np.concatenate([a + 1, levels.ravel()]) for a, levels in rows],
                           dtype=np.int64).reshape(len(codes), -1)
        else:
            obs = codes.astype(np.int64)
        info = {'action_mask': mask, 'perm': perm, 'alloc': alloc, 'costs': costs, 'done': done}
        return obs, info

    def allocation(self, action, perm) -> np.ndarray:
        """``(B, n)`` real task of each agent (-1 none) of canonical joint actions ``(B,)``."""
        return canonical_to_real(self.actions.table[np.asarray(action, dtype=np.int64)], perm)


class MissionEnv(gym.Env):
    """Random missions of ``config.n_agents`` agents and ``config.n_tasks`` tasks.

    :param config: problem, encoding, reward and masks (:class:`QLearningConfig`).
    :param max_steps: steps before truncation (a live-lock in evaluation terms).
    :param observation: ``'index'`` (state code) or ``'vector'`` (paper encoding only).
    :param render_mode: None or ``'rgb_array'`` (frames of :meth:`render`).
    :param config_fields: :class:`QLearningConfig` fields replacing those of ``config``.
    """

    metadata = {'render_modes': ['rgb_array'], 'render_fps': 4}

    def __init__(self, config: QLearningConfig | None = None, max_steps: int = DEFAULT_MAX_STEPS,
                 observation: str = 'index', render_mode: str | None = None, **config_fields):
        super().__init__()
        self.problem = MissionProblem(config, observation, config_fields)
        self.config, self.encoding = self.problem.config, self.problem.encoding
        self.actions = self.problem.actions
        self.action_space = self.problem.action_space
        self.observation_space = self.problem.observation_space
        self.observation = observation
        self.max_steps = int(max_steps)
        if render_mode is not None and render_mode not in self.metadata['render_modes']:
            raise ValueError(f'render_mode must be one of {self.metadata["render_modes"]} '
                             f'or None, got {render_mode!r}')
        self.render_mode = render_mode
        self.sim = MissionSim()
        self._perm = np.arange(self.config.n_tasks, dtype=np.int64)
        self._path = []

    def _observe(self):
        alloc, costs, done = self.sim.observe()
        obs, info = self.problem.observe(alloc[None], costs[None], done[None])
        self._perm = info['perm'][0]
        return obs[0], {key: value[0] for key, value in info.items()}

    @property
    def trajectory(self) -> np.ndarray:
        """``(steps + 1, n, 2)`` agent positions of this episode so far, start included."""
        return np.array(self._path)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        cfg = self.config
        mission = random_mission(self.np_random, cfg.n_agents, cfg.n_tasks, speed=cfg.speed)
        self.sim.reset(mission, self.np_random)
        self._path = [self.sim.xy[0].copy()]
        return self._observe()

    def step(self, action):
        real = self.problem.allocation([action], self._perm[None])[0]
        before = int(self.sim.done.sum())
        self.sim.step(real)
        self._path.append(self.sim.xy[0].copy())
        terminated = self.sim.finished
        completed = int(self.sim.done.sum()) - before
        reward = step_reward(self.config, terminated, count_dual(real), completed)
        truncated = not terminated and self.sim.steps >= self.max_steps
        obs, info = self._observe()
        return obs, float(reward), terminated, truncated, info

    def render(self):
        """Return the episode so far as an ``(H, W, 3)`` uint8 frame (``'rgb_array'`` mode).

        Paths from each agent's start, tasks green when done and grey when open, decision steps
        in the title: the picture of ``mission_main.write_png``, in the unit-square world.
        """
        if self.render_mode is None:
            gym.logger.warn('render() without a render_mode: make the env with '
                            "render_mode='rgb_array' to get frames")
            return None
        if self.sim.mission is None:
            raise gym.error.ResetNeeded('call reset() before render()')
        # Deferred on purpose: matplotlib takes seconds to import and only frames need it.
        from mission_planner.mission_figure import mission_rgb, mission_title

        path, mission = self.trajectory, self.sim.mission
        trajectories = {name: path[:, i] for i, name in enumerate(mission.agent_names)}
        return mission_rgb(trajectories, self.sim.task_xy[0], self.sim.done[0],
                           mission_title(self.sim.steps, self.sim.finished), mission.world_size)


class MissionVectorEnv(VectorEnv):
    """``num_envs`` :class:`MissionEnv` episodes stepped together on a :class:`BatchSim`.

    Same observation, action, info (as ``(num_envs, ...)`` arrays, with gymnasium's ``_key``
    flags) and reward as :class:`MissionEnv`. An episode that ends is reset on the next
    :meth:`step` (``AutoresetMode.NEXT_STEP``): that env's action is ignored and it returns the
    first observation of a new mission with reward 0. A batch of one reset with a seed takes
    the same steps, rewards and observations as :class:`MissionEnv` reset with that seed and
    reset again after each episode. No render modes.

    :param num_envs: episodes in the batch; the other parameters are :class:`MissionEnv`'s.
    """

    metadata = {'render_modes': [], 'autoreset_mode': AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, config: QLearningConfig | None = None,
                 max_steps: int = DEFAULT_MAX_STEPS, observation: str = 'index',
                 render_mode: str | None = None, **config_fields):
        if render_mode is not None:
            raise ValueError(f'MissionVectorEnv has no render modes, got {render_mode!r}')
        if int(num_envs) < 1:
            raise ValueError(f'num_envs must be >= 1, got {num_envs}')
        self.problem = MissionProblem(config, observation, config_fields)
        self.config = self.problem.config
        self.num_envs = int(num_envs)
        self.max_steps = int(max_steps)
        self.single_action_space = self.problem.action_space
        self.single_observation_space = self.problem.observation_space
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.render_mode = None
        self.sim = None
        self._perm = None
        self._ended = np.zeros(self.num_envs, dtype=bool)

    def _observe(self):
        sim = self.sim
        obs, info = self.problem.observe(sim.alloc.copy(), sim.costs(), sim.done.copy())
        self._perm = info['perm']
        info.update({f'_{key}': np.ones(self.num_envs, dtype=bool) for key in list(info)})
        return obs, info

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        cfg = self.config
        self.sim = BatchSim(cfg.n_agents, cfg.n_tasks, self.num_envs, self.np_random,
                            speed=cfg.speed)
        self._ended[:] = False
        return self._observe()

    def step(self, actions):
        if self.sim is None:
            raise gym.error.ResetNeeded('call reset() before step()')
        restart = self._ended
        reward = np.zeros(self.num_envs)
        terminated = np.zeros(self.num_envs, dtype=bool)
        truncated = np.zeros(self.num_envs, dtype=bool)
        # With every env restarting there is no step: the random stream then goes to the new
        # missions only, as in a single env's reset (a batch of one matches MissionEnv).
        if not restart.all():
            live = ~restart
            done = self.sim.step(self.problem.allocation(actions, self._perm))
            reward[live] = step_reward(self.config, done.terminal, done.dual,
                                       done.completed)[live]
            terminated[live] = done.terminal[live]
            truncated[live] = ~done.terminal[live] & (self.sim.steps[live] >= self.max_steps)
        self.sim.reset(restart)
        self._ended = terminated | truncated
        obs, info = self._observe()
        return obs, reward, terminated, truncated, info


if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point='mission_planner.learning.env:MissionEnv',
                 vector_entry_point='mission_planner.learning.env:MissionVectorEnv')
