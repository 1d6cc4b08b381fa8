# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Tabular Q-learning one env, one step, one update at a time: two loops on the trainer's problem.

Both solve the problem of :func:`mission_planner.learning.qlearning.train` (same encoding, masks,
rewards, epsilon / alpha schedule and n-step returns) one step at a time:

* :func:`train_reference` runs :class:`~.simulator.MissionSim` (numpy on a batch of one, the
  trainer's own dynamics code): a readable statement of the algorithm, a few thousand steps/s.
* :func:`train_plain` is the fair yardstick of the batched trainer's speed: the same decision
  step written in plain Python floats (``math``, ``random``), lists and dicts, the encoder's
  scalar ``encode``; no numpy in the loop.
"""

from collections import deque
import math
import random
import time

import numpy as np

from mission_common.mission import random_mission
from mission_planner.learning.encoding import ActionSpace
from mission_planner.learning.qlearning import epsilon_at, QLearningConfig, step_reward
from mission_planner.learning.simulator import MissionSim
from mission_planner.policy.learned import LearnedPolicy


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
    """Build a :class:`~.policies.LearnedPolicy` from :func:`train_reference`."""
    space = ActionSpace(cfg.n_agents, cfg.n_tasks)
    states = sorted({s for s, _ in out['q']})
    row = {s: k for k, s in enumerate(states)}
    q = np.full((len(states), space.size), -np.inf, dtype=np.float32)
    for (s, a), v in out['q'].items():
        q[row[s], a] = v
    open_bits = np.array([out['open_bits'][s] for s in states], dtype=np.int64)
    return LearnedPolicy(cfg.make_encoding(), np.array(states, dtype=np.int64), q, open_bits,
                         cfg.rules())


def _plain_step(xy, task_xy, done, action, step, rng):
    """One paper-setting decision step in plain floats; return ``(alloc, completed)``.

    The dynamics of :func:`~.simulator.decision_step` at radius 0, no dwell, no windows, unit
    world: an allocated agent moves ``min(step, dist)`` straight to its open task, the others
    wander one step along a random heading (clipped to the square); a task is done when its
    agent stands on it, and every agent on a just-done task is deallocated.
    """
    alloc = [j if j >= 0 and not done[j] else -1 for j in action]
    for i, j in enumerate(alloc):
        x, y = xy[i]
        if j < 0:
            heading = rng.random() * math.tau
            xy[i] = (min(max(x + math.cos(heading) * step, 0.0), 1.0),
                     min(max(y + math.sin(heading) * step, 0.0), 1.0))
            continue
        gx, gy = task_xy[j]
        dx, dy = gx - x, gy - y
        dist = math.sqrt(dx * dx + dy * dy)
        if dist > step:
            scale = step / dist
            x, y = x + dx * scale, y + dy * scale
        else:
            x, y = gx, gy
        xy[i] = (x, y)
        ex, ey = x - gx, y - gy
        if math.sqrt(ex * ex + ey * ey) <= 1e-9:
            done[j] = True
    completed = 0
    for i, j in enumerate(alloc):
        if j >= 0 and done[j]:
            alloc[i] = -1
            completed += 1
    return alloc, completed


def train_plain(cfg: QLearningConfig) -> dict:
    """Learn ``cfg``'s problem in a plain Python loop: floats, lists and dicts only.

    The speed yardstick of :func:`~mission_planner.learning.qlearning.train`: the same encoder (its
    scalar ``encode``), masks (one list of allowed actions per open-task bitmask, built once),
    rewards, epsilon and alpha schedules, n-step returns and step cap, over the paper setting
    (unit square, radius 0, ``cfg.speed`` per step) drawn from :mod:`random` seeded by
    ``cfg.seed``. Returns ``{'q': {state: [Q per action]}, 'visits': {state: [N per action]},
    'open_bits': {state: bits}, 'seconds', 'env_steps', 'episodes'}`` (see :func:`plain_policy`).
    """
    rng = random.Random(cfg.seed)
    enc = cfg.make_encoding()
    space = ActionSpace(cfg.n_agents, cfg.n_tasks)
    n, m = cfg.n_agents, cfg.n_tasks
    valid_of = [np.flatnonzero(row).tolist() for row in space.rule_tables(**cfg.rules())[0]]
    allocs = space.allocs
    n_act, q_init, gamma, n_step = space.size, cfg.q_init, cfg.gamma, cfg.n_step
    step, cap, total = cfg.speed, cfg.max_episode_steps, cfg.total_steps
    eps_max, eps_slope = cfg.eps_max, (cfg.eps_min - cfg.eps_max) / max(total - 1, 1)
    alpha_d, visits_schedule = cfg.alpha_d, cfg.alpha_schedule == 'visits'
    goal, step_cost, dual_cost, subtask = (cfg.reward_goal, cfg.reward_step, cfg.reward_dual,
                                           cfg.reward_subtask)
    canonical = enc.canonical
    q, visits, open_of = {}, {}, {}

    def observe():
        costs = [[0.0 if done[j] else math.sqrt((tx - x) ** 2 + (ty - y) ** 2)
                  for j, (tx, ty) in enumerate(task_xy)] for x, y in xy]
        code, perm = enc.encode(alloc, costs, done)
        if canonical:
            bits = (1 << done.count(False)) - 1     # open tasks take the first canonical slots
        else:
            bits = sum(1 << j for j in range(m) if not done[j])
        if code not in q:
            q[code], visits[code], open_of[code] = [q_init] * n_act, [0] * n_act, bits
        return code, perm, valid_of[bits]

    def new_episode():
        pts = [(rng.random(), rng.random()) for _ in range(n + m)]
        return pts[:n], pts[n:], [False] * m, [-1] * n, 0

    xy, task_xy, done, alloc, ep_steps = new_episode()
    s, perm, valid = observe()
    pending = deque()            # [state, action, discounted reward sum, rewards summed]
    episodes = 0
    start = time.perf_counter()
    for t in range(1, total + 1):
        eps = eps_max + eps_slope * (t - 1) if t < total else cfg.eps_min
        if rng.random() < eps:
            a = valid[int(rng.random() * len(valid))]
        else:
            row = q[s]
            a = valid[0]
            for b in valid:
                if row[b] > row[a]:
                    a = b
        action = [perm[j] if j >= 0 else -1 for j in allocs[a]]
        used = [j for j in action if j >= 0]
        dual = len(used) - len(set(used))
        alloc, completed = _plain_step(xy, task_xy, done, action, step, rng)
        ep_steps += 1
        terminal = False not in done
        r = (goal if terminal else step_cost) + dual_cost * dual + subtask * completed
        s2, perm2, valid2 = observe()
        pending.append([s, a, 0.0, 0])
        for entry in pending:
            entry[2] += gamma ** entry[3] * r
            entry[3] += 1
        ended = terminal or ep_steps >= cap
        if terminal:
            boot = 0.0
        else:
            row = q[s2]
            boot = max(row[b] for b in valid2)
        while pending and (ended or pending[0][3] >= n_step):
            ps, pa, ret, age = pending.popleft()
            n_sa = visits[ps][pa]
            alpha = alpha_d / (alpha_d + (n_sa if visits_schedule else t))
            row = q[ps]
            row[pa] += alpha * (ret + gamma ** age * boot - row[pa])
            visits[ps][pa] = n_sa + 1
        if ended:
            episodes += terminal
            xy, task_xy, done, alloc, ep_steps = new_episode()
            s2, perm2, valid2 = observe()
        s, perm, valid = s2, perm2, valid2
    return {'q': q, 'visits': visits, 'open_bits': open_of,
            'seconds': time.perf_counter() - start, 'env_steps': total, 'episodes': episodes}


def plain_policy(cfg: QLearningConfig, out: dict):
    """Build a :class:`~mission_planner.policy.greedy.LearnedPolicy` from :func:`train_plain`.

    As :meth:`~.TrainResult.policy`: states with at least one update,
    ``-inf`` for actions never updated.
    """
    states = sorted(s for s, counts in out['visits'].items() if any(counts))
    q = np.array([[v if c else -np.inf for v, c in zip(out['q'][s], out['visits'][s])]
                  for s in states], dtype=np.float32).reshape(len(states), -1)
    open_bits = np.array([out['open_bits'][s] for s in states], dtype=np.int64)
    return LearnedPolicy(cfg.make_encoding(), np.array(states, dtype=np.int64), q, open_bits,
                         cfg.rules())
