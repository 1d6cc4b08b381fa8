"""Tabular Q-learning as a plain Python loop: one env, one step, one update.

The same problem as :func:`mission_planner.qlearning.train` (same dynamics, encoding, masks,
rewards and schedule), one step at a time: the throughput yardstick of the batched trainer and a
readable statement of the algorithm.
"""

from collections import deque
import time

import numpy as np

from mission_common.mission import random_mission
from mission_planner.encoding import ActionSpace
from mission_planner.policies import LearnedPolicy
from mission_planner.qlearning import epsilon_at, QLearningConfig, step_reward
from mission_planner.simulator import MissionSim


def train_reference(cfg: QLearningConfig, progress=None) -> dict:
    """Learn the same problem in a plain Python loop: one env, one step, one update.

    Uses :class:`MissionSim` (same dynamics), the scalar encoder and a dict Q table; n-step
    returns through a deque. Returns ``{'q': {(state, action): value}, 'open_bits': {state:
    bits}, 'seconds', 'env_steps', 'episodes'}`` (see :func:`reference_policy`).
    """
    rng = np.random.default_rng(cfg.seed)
    enc = cfg.make_encoding()
    space = ActionSpace(cfg.n_agents, cfg.n_tasks)
    rules = cfg.rules()
    sim = MissionSim()
    q, visits, open_of = {}, {}, {}
    actions = range(space.size)
    gamma = cfg.gamma

    def state():
        alloc, costs, done = sim.observe()
        code, perm = enc.encode(alloc.tolist(), costs.tolist(), done.tolist())
        open_bits = sum(1 << c for c, j in enumerate(perm) if not done[j])
        open_of.setdefault(code, open_bits)
        return code, perm, space.mask_one(open_bits, **rules)

    def value(code, valid):
        return max(q.get((code, a), cfg.q_init) for a in actions if valid[a])

    def update(s, a, target, t):
        n_sa = visits.get((s, a), 0)
        if cfg.alpha_schedule == 'visits':
            alpha = cfg.alpha_d / (cfg.alpha_d + n_sa)
        else:
            alpha = cfg.alpha_d / (cfg.alpha_d + t)
        old = q.get((s, a), cfg.q_init)
        q[(s, a)] = old + alpha * (target - old)
        visits[(s, a)] = n_sa + 1

    sim.reset(random_mission(rng, cfg.n_agents, cfg.n_tasks, speed=cfg.speed), rng)
    s, perm, valid = state()
    pending = deque()            # (state, action, rewards so far) of the last n steps
    episodes = 0
    start = time.perf_counter()
    for t in range(1, cfg.total_steps + 1):
        if rng.random() < epsilon_at(cfg, t):
            a = int(rng.choice(np.flatnonzero(valid)))
        else:
            a = max((a for a in actions if valid[a]),
                    key=lambda a: (q.get((s, a), cfg.q_init), -a))
        alloc = [perm[j] if j >= 0 else -1 for j in space.allocs[a]]
        before = int(sim.done.sum())
        sim.step(alloc)
        dual = int(len([j for j in alloc if j >= 0]) - len({j for j in alloc if j >= 0}))
        completed = int(sim.done.sum()) - before
        terminal = sim.finished
        r = float(step_reward(cfg, terminal, dual, completed))
        s2, perm2, valid2 = state()
        pending.append([s, a, 0.0, 0])
        for entry in pending:
            entry[2] += gamma ** entry[3] * r
            entry[3] += 1
        ended = terminal or sim.steps >= cfg.max_episode_steps
        boot = 0.0 if terminal else value(s2, valid2)
        while pending and (ended or pending[0][3] >= cfg.n_step):
            ps, pa, ret, age = pending.popleft()
            update(ps, pa, ret + gamma ** age * boot, t)
        if ended:
            episodes += terminal
            sim.reset(random_mission(rng, cfg.n_agents, cfg.n_tasks, speed=cfg.speed), rng)
            s2, perm2, valid2 = state()
        s, perm, valid = s2, perm2, valid2
        if progress is not None:
            progress(1)
    return {'q': q, 'open_bits': open_of, 'seconds': time.perf_counter() - start,
            'env_steps': cfg.total_steps, 'episodes': episodes}


def reference_policy(cfg: QLearningConfig, out: dict):
    """Build a :class:`~mission_planner.policies.LearnedPolicy` from :func:`train_reference`."""
    space = ActionSpace(cfg.n_agents, cfg.n_tasks)
    states = sorted({s for s, _ in out['q']})
    row = {s: k for k, s in enumerate(states)}
    q = np.full((len(states), space.size), -np.inf, dtype=np.float32)
    for (s, a), v in out['q'].items():
        q[row[s], a] = v
    open_bits = np.array([out['open_bits'][s] for s in states], dtype=np.int64)
    return LearnedPolicy(cfg.make_encoding(), np.array(states, dtype=np.int64), q, open_bits,
                         cfg.rules())
