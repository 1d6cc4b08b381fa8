"""The decision problem as a ``gymnasium.Env`` (one random paper-setting episode per reset).

* Observation: the state code of the chosen encoding (``Discrete(n_states)``), or for the paper
  encoding optionally the Table I vector ``(A_1..A_n, J_1^1..J_m^n)`` (``MultiDiscrete``).
* Action: a joint action index (docs/design.md) in the *canonical task labels* of the current
  observation, so a Q table indexed by observation and action works as is; ``info['perm']``
  maps canonical slots to real tasks (identity for the paper encoding).
* ``info['action_mask']``: int8 ``(A,)``, the actions the training masks allow.
* Reward: :func:`mission_planner.qlearning.step_reward` with the config's constants (the
  trainer's reward). Dual allocation is not refused by the env, only penalised.

Dynamics: :class:`~mission_planner.simulator.MissionSim` (the same decision step as the trainer
and the ROS stack).
"""

import gymnasium as gym
from gymnasium import spaces
import numpy as np

from mission_common.mission import random_mission
from mission_planner.encoding import ActionSpace, PaperEncoding
from mission_planner.qlearning import QLearningConfig, step_reward
from mission_planner.simulator import DEFAULT_MAX_STEPS, MissionSim


class MissionEnv(gym.Env):
    """Random missions of ``config.n_agents`` agents and ``config.n_tasks`` tasks.

    :param config: problem, encoding, reward and masks (:class:`QLearningConfig`).
    :param max_steps: steps before truncation (a live-lock in evaluation terms).
    :param observation: ``'index'`` (state code) or ``'vector'`` (paper encoding only).
    """

    metadata = {'render_modes': []}

    def __init__(self, config: QLearningConfig | None = None, max_steps: int = DEFAULT_MAX_STEPS,
                 observation: str = 'index'):
        super().__init__()
        self.config = config or QLearningConfig()
        self.encoding = self.config.make_encoding()
        self.max_steps = int(max_steps)
        n, m = self.config.n_agents, self.config.n_tasks
        self.actions = ActionSpace(n, m)
        self.action_space = spaces.Discrete(self.actions.size)
        if observation == 'vector':
            if not isinstance(self.encoding, PaperEncoding):
                raise ValueError('the vector observation exists for the paper encoding only')
            self.observation_space = spaces.MultiDiscrete([m + 1] * n + [3] * (n * m))
        elif observation == 'index':
            self.observation_space = spaces.Discrete(int(self.encoding.n_states))
        else:
            raise ValueError(f'observation must be index or vector, got {observation!r}')
        self.observation = observation
        self.sim = MissionSim()
        self._perm = tuple(range(m))

    def _observe(self):
        alloc, costs, done = self.sim.observe()
        code, perm = self.encoding.encode(alloc.tolist(), costs.tolist(), done.tolist())
        self._perm = perm
        open_bits = sum(1 << c for c, j in enumerate(perm) if not done[j])
        mask = self.actions.mask_one(open_bits, **self.config.rules()).astype(np.int8)
        info = {'action_mask': mask, 'perm': np.array(perm, dtype=np.int64), 'alloc': alloc,
                'costs': costs, 'done': done}
        if self.observation == 'vector':
            alloc_part, levels = self.encoding.decode(code)
            obs = np.concatenate([alloc_part + 1, levels.ravel()]).astype(np.int64)
        else:
            obs = np.int64(code)
        return obs, info

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        cfg = self.config
        mission = random_mission(self.np_random, cfg.n_agents, cfg.n_tasks, speed=cfg.speed)
        self.sim.reset(mission, self.np_random)
        return self._observe()

    def step(self, action):
        alloc_c = self.actions.allocs[int(action)]
        real = [self._perm[j] if j >= 0 else -1 for j in alloc_c]
        before = int(self.sim.done.sum())
        dual = len([j for j in real if j >= 0]) - len({j for j in real if j >= 0})
        self.sim.step(real)
        terminated = self.sim.finished
        completed = int(self.sim.done.sum()) - before
        reward = step_reward(self.config, terminated, dual, completed)
        truncated = not terminated and self.sim.steps >= self.max_steps
        obs, info = self._observe()
        return obs, float(reward), terminated, truncated, info
