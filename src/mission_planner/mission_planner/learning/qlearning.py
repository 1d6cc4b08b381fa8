# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Tabular Q-learning of the paper's Eq. 3, batched over thousands of simulated episodes.

``Q(s, a) <- (1 - alpha) Q(s, a) + alpha [r + gamma max_a' Q(s', a')]`` with epsilon falling
linearly from ``eps_max`` to ``eps_min`` over the horizon ``T`` (env steps) and either the paper's
global-time learning rate ``alpha = alpha_d / (alpha_d + t)`` or the per-visit rate
``alpha = alpha_d / (alpha_d + N(s, a))``. :func:`train` runs :class:`~.simulator.BatchSim`
(many envs stepped together by the same dynamics code as :class:`~.simulator.MissionSim`);
:func:`~.reference_loop.train_reference` is the plain one-step-at-a-time Python loop on the
same problem, kept as the throughput yardstick and as a readable statement of the algorithm.

With ``n_step > 1`` the target is the n-step return ``r_t + ... + gamma^(n-1) r_(t+n-1) +
gamma^n max Q(s_(t+n), .)`` (shorter at the end of an episode), kept per env in a small ring.

Duplicate ``(s, a)`` pairs in one batch are merged deterministically: the ``c`` targets are
averaged and applied as ``c`` successive updates with the same target,
``Q <- Q + (1 - (1 - alpha)^c) (mean target - Q)``, which is order-independent.

The Bellman error of Eq. 4 is recorded per batch: ``e = max |Q'(s, a) - Q(s, a)|`` over the
entries updated by that batch.
"""

from dataclasses import asdict, dataclass, field, fields
import math
import time

import numpy as np

from mission_planner.learning.encoding import ActionSpace, make_encoding
from mission_planner.learning.encoding.base import perms_of_ids
from mission_planner.learning.qtable import QTable
from mission_planner.learning.simulator import BatchSim, PAPER_SPEED
from mission_planner.policy.learned import LearnedPolicy


@dataclass
class QLearningConfig:
    """Hyperparameters (paper Table II defaults) and problem setup of one training run."""

    n_agents: int = 2
    """number of agents"""
    n_tasks: int = 2
    """number of tasks"""
    total_steps: int = 20_000
    """horizon T in env steps (summed over all parallel envs)"""
    eps_max: float = 0.5
    """initial exploration probability"""
    eps_min: float = 0.1
    """final exploration probability (reached at T)"""
    alpha_d: float = 500.0
    """learning-rate decay constant"""
    alpha_schedule: str = 'global'
    """'global': alpha_d / (alpha_d + t) over env steps t (the paper); 'visits': per (s, a)"""
    gamma: float = 0.99
    """discount factor"""
    n_step: int = 1
    """return length of the target: 1 is Eq. 3; n sums n rewards before bootstrapping, which
    leans less on max Q(s') of aliased reduced states"""
    reward_goal: float = 10.0
    """reward of the step that completes the last task"""
    reward_step: float = -1.0
    """reward of every other step (slightly negative: discourages loitering)"""
    reward_dual: float = -5.0
    """extra reward per dual allocation in the joint action"""
    reward_subtask: float = 0.0
    """extra reward per task completed (sub-task completion reward)"""
    q_init: float = 0.0
    """initial Q value of unvisited entries"""
    mask_done: bool = True
    """never allocate a done task"""
    mask_dual: bool = True
    """never allocate two agents to one task"""
    mask_idle: bool = False
    """no agent idles while an open task is unallocated (work conserving)"""
    encoding: str = 'paper'
    """state encoding name (mission_planner.learning.encoding)"""
    encoding_params: dict = field(default_factory=dict)
    """encoding parameters (thresholds ...); empty = the encoding's defaults"""
    speed: float = PAPER_SPEED
    """agent speed (= step, dt 1) in unit-square units"""
    num_envs: int = 4096
    """parallel envs of the batched trainer"""
    max_episode_steps: int = 60
    """training episodes are cut (not terminal: bootstrapped) after this many steps"""
    seed: int = 0
    """seed of the whole run"""

    def __post_init__(self):
        if self.alpha_schedule not in ('global', 'visits'):
            raise ValueError(f'alpha_schedule must be global or visits, got {self.alpha_schedule}')
        if self.total_steps < 1 or self.num_envs < 1 or self.n_agents < 1 or self.n_tasks < 1:
            raise ValueError('total_steps, num_envs, n_agents and n_tasks must be >= 1')
        if not 0 <= self.eps_min <= 1 or not 0 <= self.eps_max <= 1:
            raise ValueError('epsilons must be in [0, 1]')
        if self.alpha_d <= 0 or not 0 <= self.gamma <= 1:
            raise ValueError('alpha_d must be > 0 and gamma in [0, 1]')
        if self.n_step < 1:
            raise ValueError('n_step must be >= 1')

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> 'QLearningConfig':
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in data.items() if k in names})

    def rules(self) -> dict:
        return {'no_done': self.mask_done, 'no_dual': self.mask_dual,
                'work_conserving': self.mask_idle}

    def make_encoding(self):
        return make_encoding(self.encoding, self.n_agents, self.n_tasks, **self.encoding_params)


def step_reward(cfg: QLearningConfig, terminal, dual, completed):
    """Reward of one step (broadcasts over numpy arrays, for the batched trainer).

    ``reward_goal`` on the step that finishes the mission, else ``reward_step``; plus
    ``reward_dual`` per dual allocation and ``reward_subtask`` per task completed.
    """
    # A lookup: np.where over a big batch is several times slower.
    base = np.array([cfg.reward_step, cfg.reward_goal]).take(
        np.asarray(terminal, dtype=bool).astype(np.intp))
    return base + cfg.reward_dual * np.asarray(dual) + cfg.reward_subtask * np.asarray(completed)


def epsilon_at(cfg: QLearningConfig, t):
    """Eq. 3: linear from eps_max at t = 1 to eps_min at t = T (t counts env steps)."""
    frac = (np.asarray(t, dtype=float) - 1.0) / max(cfg.total_steps - 1, 1)
    return cfg.eps_max + (cfg.eps_min - cfg.eps_max) * np.clip(frac, 0.0, 1.0)


def epsilon_row(cfg: QLearningConfig, env_t, t):
    """``epsilon_at(cfg, env_t + (t + 1))`` for ascending integral ``env_t``: the same bits.

    ``env_t + (t + 1) - 1`` is ``env_t + t`` exactly, and the clip is a no-op while every
    env's step is within the horizon.
    """
    span = max(cfg.total_steps - 1, 1)
    frac = env_t + t
    frac /= span
    if t < 0 or t + env_t[-1] > span:
        np.clip(frac, 0.0, 1.0, out=frac)
    frac *= cfg.eps_min - cfg.eps_max
    frac += cfg.eps_max
    return frac


def reward_table(cfg: QLearningConfig):
    """:func:`step_reward` without dual allocations, at ``2 completed + terminal``."""
    completed = np.arange(cfg.n_tasks + 1).repeat(2)
    terminal = np.tile([False, True], cfg.n_tasks + 1)
    return step_reward(cfg, terminal, np.zeros_like(completed), completed)


@dataclass
class TrainResult:
    """Everything a training run produced.

    :ivar table: the learned :class:`QTable`.
    :ivar bellman: ``(iterations,)`` Eq. 4 error of every batch; ``bellman_t`` env step of each.
    :ivar episode_steps: lengths of finished (terminal) training episodes, in order of
        completion; ``episode_start_t`` env step (global) at which each began.
    :ivar truncated: training episodes cut at ``max_episode_steps``.
    :ivar seconds: wall time of the training loop; ``env_steps`` steps actually simulated.
    """

    config: QLearningConfig
    encoding: object
    actions: ActionSpace
    table: QTable
    bellman: np.ndarray
    bellman_t: np.ndarray
    episode_steps: np.ndarray
    episode_start_t: np.ndarray
    truncated: int
    seconds: float
    env_steps: int

    @property
    def steps_per_second(self) -> float:
        return self.env_steps / self.seconds if self.seconds > 0 else math.inf

    def policy(self, meta=None):
        """Build the learned :class:`~mission_planner.policy.greedy.LearnedPolicy`.

        Only states with at least one update are kept; never-updated actions get ``-inf`` so
        the argmax never picks an untried action over a tried one.
        """
        size = self.table.size
        visits = self.table.n[:size]
        rows = np.flatnonzero(visits.sum(-1) > 0)
        q = np.where(visits[rows] > 0, self.table.q[rows], -np.inf).astype(np.float32)
        keys = self.table.state_keys()[rows]
        order = np.argsort(keys)
        return LearnedPolicy(self.encoding, keys[order], q[order],
                             self.table.open_of(rows)[order], self.config.rules(), meta)

    def learning_curve(self, bins: int = 50):
        """``(t, mean episode steps)`` over ``bins`` equal windows of episode start time.

        Episodes are binned by the env step at which they began (a cohort per window), and only
        cohorts whose every episode has ended are kept: an episode begun in the last
        ``max_episode_steps`` iterations may still be running at the end (only its short
        siblings would count, biasing the last windows low), so the windows cover
        ``[0, env_steps - max_episode_steps * num_envs]``. Episodes cut by the step cap are left
        out everywhere alike.
        """
        envs = min(self.config.num_envs, self.config.total_steps)
        horizon = self.env_steps - self.config.max_episode_steps * envs
        return cohort_curve(self.episode_start_t, self.episode_steps, horizon, bins)


def cohort_curve(start_t, steps, horizon, bins):
    """Mean of ``steps`` per window of ``start_t`` over ``[0, horizon]`` (later starts dropped).

    Returns ``(window centres, means)`` of the non-empty windows; empty arrays when nothing
    began before ``horizon``.
    """
    start_t, steps = np.asarray(start_t), np.asarray(steps, dtype=float)
    keep = start_t <= horizon
    if horizon <= 0 or not keep.any():
        return np.zeros(0), np.zeros(0)
    edges = np.linspace(0, horizon, bins + 1)
    which = np.clip(np.searchsorted(edges, start_t[keep], side='right') - 1, 0, bins - 1)
    count = np.bincount(which, minlength=bins)
    total = np.bincount(which, weights=steps[keep], minlength=bins)
    filled = count > 0
    return 0.5 * (edges[:-1] + edges[1:])[filled], total[filled] / count[filled]


def train(cfg: QLearningConfig, progress=None) -> TrainResult:
    """Batched Q-learning; ``progress(steps_done)`` is called after every batch (tqdm hook)."""
    rng = np.random.default_rng(cfg.seed)
    enc = cfg.make_encoding()
    space = ActionSpace(cfg.n_agents, cfg.n_tasks)
    rules = cfg.rules()
    _, penalty, choices, n_choices = space.rule_tables(**rules)
    table = QTable(space.size, cfg.q_init, enc.n_states if enc.dense else None, penalty)
    num_envs = min(cfg.num_envs, cfg.total_steps)
    sim = BatchSim(cfg.n_agents, cfg.n_tasks, num_envs, rng, speed=cfg.speed)
    env_t = np.arange(num_envs, dtype=float)     # each env's offset in env steps (epsilon)
    n_act = space.size
    flat_choices = choices.ravel()
    # Agent i's real task per (perm id, action): the identity for a non-canonical encoding.
    relabel = (space.table.T.copy() if not enc.canonical
               else relabel_table(space) if space.m ** space.m * n_act <= 1 << 22 else None)
    finite = sim.finite_costs
    # The order encoder's fused path: pair-major costs straight from the sim's rows.
    pair_rows = finite and enc.takes_pair_rows(num_envs)

    def observe(which=None):
        """Rows and perm ids of all envs (or of the envs ``which``), open bits."""
        if which is None and pair_rows:
            codes, perm, open_bits = enc.encode_pair_rows(*sim.paper_pair_costs())
        elif which is None:
            codes, perm = enc.encode_batch_ids(sim.alloc, sim.costs(), sim.done, finite)
            open_bits = enc.open_bits_batch(sim.done)
        else:
            codes, perm = enc.encode_batch_ids(sim.alloc[which], sim.costs(which),
                                               sim.done[which], finite)
            open_bits = enc.open_bits_batch(sim.done[which])
        return table.rows(codes, open_bits), perm, open_bits

    rows, perm, open_bits = observe()
    iterations = -(-cfg.total_steps // num_envs)
    bellman = np.zeros(iterations)
    bellman_t = np.zeros(iterations, dtype=np.int64)
    ep_steps, ep_end = [], []
    truncated = 0
    visits_schedule = cfg.alpha_schedule == 'visits'
    greedy = table.best[rows]
    n_step = cfg.n_step
    ring = NStepRing(n_step, num_envs, cfg.gamma) if n_step > 1 else None
    merger = UpdateMerger()
    # Buffers and tables of the loop (gathers with mode='clip': the indices are valid, and
    # numpy's default mode is several times slower).
    draws = np.empty(2 * num_envs)
    n_choices_f = n_choices.astype(float)
    real = np.empty((cfg.n_agents, num_envs), dtype=np.int64)
    reward_of = reward_table(cfg)
    no_cut = np.zeros(0, dtype=np.int64)
    t = 0
    start = time.perf_counter()
    for it in range(iterations):
        batch = min(num_envs, cfg.total_steps - t)
        # Both uniform draws in one call: the same stream as two calls of num_envs.
        rng.random(out=draws)
        # The exploring envs' pick (the others' draws go unused), else the greedy action.
        explore = np.flatnonzero(draws[:num_envs] < epsilon_row(cfg, env_t, t))
        explore_open = open_bits.take(explore, mode='clip')
        pick = draws[num_envs:].take(explore, mode='clip')
        pick *= n_choices_f.take(explore_open, mode='clip')
        pick = pick.astype(np.int64)
        explore_open *= n_act
        pick += explore_open
        action = greedy.copy()
        action[explore] = flat_choices.take(pick, mode='clip')
        if relabel is None:
            alloc = space.table[action]
            real = np.where(alloc >= 0, np.take_along_axis(
                perms_of_ids(perm, cfg.n_tasks), np.clip(alloc, 0, None), 1), -1).T
        else:
            # The real allocation, agent-major: one lookup per agent by (perm id, action).
            by_perm = action
            if enc.canonical:
                by_perm = perm * n_act
                by_perm += action
            for i in range(cfg.n_agents):
                relabel[i].take(by_perm, out=real[i], mode='clip')
        res = sim.step(real.T)
        terminal = res.terminal
        if res.dual.any():
            reward = step_reward(cfg, terminal, res.dual, res.completed)
        else:
            # No dual allocation (the masks forbid them): one lookup.
            reward_at = res.completed << 1
            reward_at += terminal
            reward = reward_of.take(reward_at, mode='clip')
        capped = sim.steps >= cfg.max_episode_steps
        cut = np.flatnonzero(capped & ~terminal) if capped.any() else no_cut
        ended = terminal | capped if cut.size else terminal
        ended_at = np.flatnonzero(ended)
        if ended_at.size:
            # Episodes cut by the step cap bootstrap from their last state: look it up before
            # the reset; then one observation serves every env (fresh episodes included).
            cut_v = table.value[observe(cut)[0]] if cut.size else None
            fin = (ended_at if batch == num_envs and not cut.size
                   else np.flatnonzero(terminal[:batch]))
            fin_steps = sim.steps[fin]
            ep_steps.append(fin_steps)
            # Every env steps once per iteration: the episode began `steps` iterations ago.
            ep_end.append(t + batch - fin_steps * num_envs)
            truncated += int(np.count_nonzero(cut < batch))
            sim.reset(ended)
        next_rows, next_perm, next_open = observe()
        # One lookup serves both the bootstrap V(s') and the next greedy action (which thus
        # sees Q before this batch's update: the usual one-batch lag of parallel actors).
        next_v = table.value.take(next_rows, mode='clip')
        next_greedy = table.best.take(next_rows, mode='clip')
        if cut.size:
            next_v[cut] = cut_v
        if n_step == 1:
            upd_key = (rows * n_act + action)[:batch]
            upd_target = (reward + cfg.gamma * zero_where(terminal, next_v))[:batch]
        else:
            key = rows * n_act
            key += action
            upd_key, _, upd_target = ring.push(key, None, reward, terminal, ended, next_v,
                                               batch, None if cut.size else ended_at)
        # Duplicate (s, a): mean target applied as cnt updates (order-independent).
        uniq, cnt, mean_target = merger.merge(upd_key, upd_target, table.size * n_act)
        q_flat, n_flat = table.q.reshape(-1), table.n.reshape(-1)
        old = q_flat.take(uniq, mode='clip')
        # (1 - alpha)^cnt. Per visit: pow (slow) only where cnt > 1 (x^1 is x, and numpy's
        # pow of two arrays gives a value the same bits wherever it sits: tested); a scalar
        # base takes another pow loop (other bits), so the global schedule's stays as it was.
        if visits_schedule:
            visits = n_flat.take(uniq, mode='clip')
            decay = cfg.alpha_d / (cfg.alpha_d + visits)
            np.subtract(1.0, decay, out=decay)
            multi = np.flatnonzero(cnt > 1)
            decay[multi] = decay[multi] ** cnt[multi]
            visits += cnt.astype(np.int32)
            n_flat[uniq] = visits
        else:
            decay = (1.0 - cfg.alpha_d / (cfg.alpha_d + t + 1)) ** cnt
            n_flat[uniq] += cnt.astype(np.int32)
        new = mean_target - old
        new *= 1.0 - decay
        new += old
        q_flat[uniq] = new
        changed = uniq // n_act
        table.refresh(changed.take(merger.unique(changed, table.size)[0], mode='clip'))
        if new.size:
            old -= new
            bellman[it] = np.abs(old, out=old).max()
        t += batch
        bellman_t[it] = t
        if ended_at.size:
            # Fresh episodes start from the updated table.
            next_greedy[ended_at] = table.best[next_rows[ended_at]]
        rows, perm, open_bits, greedy = next_rows, next_perm, next_open, next_greedy
        if progress is not None:
            progress(batch)
    seconds = time.perf_counter() - start
    return TrainResult(
        config=cfg, encoding=enc, actions=space, table=table, bellman=bellman,
        bellman_t=bellman_t,
        episode_steps=np.concatenate(ep_steps) if ep_steps else np.zeros(0, np.int64),
        episode_start_t=np.concatenate(ep_end) if ep_end else np.zeros(0, np.int64),
        truncated=truncated, seconds=seconds, env_steps=t)


#: Training steps of the tuned recipe per (encoding, tasks) for 2 agents (docs/learning.md).
RECIPE_STEPS = {
    'paper': {1: 2_000_000, 2: 4_000_000, 3: 10_000_000, 4: 20_000_000},
    'order': {1: 2_000_000, 2: 5_000_000, 3: 20_000_000, 4: 30_000_000},
    'rank': {1: 2_000_000, 2: 5_000_000, 3: 20_000_000, 4: 20_000_000},
    'relative': {1: 2_000_000, 2: 5_000_000, 3: 20_000_000, 4: 20_000_000},
}
#: Near/far threshold of the paper encoding, tuned per task count (docs/learning.md): one task
#: needs a wide "near" band (the table can only tell which agent is nearer across the band).
PAPER_THRESHOLDS = {1: 0.5}
PAPER_THRESHOLD_DEFAULT = 0.35


def recipe(encoding: str, n_agents: int = 2, n_tasks: int = 2, seed: int = 0, *,
           faithful: bool = False, total_steps: int | None = None) -> QLearningConfig:
    """Return the training configuration used by ``table3`` and ``ship``.

    ``faithful`` is the paper's Table II taken literally: global-time ``alpha = 500 / (500 +
    t)``, ``T = 20,000``, masks against dual allocation and done tasks only. The tuned recipe
    decays alpha per visit of (s, a) (``alpha_d`` 50, 20 for the rich encodings), adds the
    work-conserving mask and trains longer (``RECIPE_STEPS``); the rich encodings also learn
    from 3-step returns. Every other Table II value is kept (docs/learning.md).
    """
    params = {}
    if encoding == 'paper':
        params['threshold'] = PAPER_THRESHOLDS.get(n_tasks, PAPER_THRESHOLD_DEFAULT)
    if faithful:
        cfg = QLearningConfig(n_agents=n_agents, n_tasks=n_tasks, total_steps=20_000,
                              alpha_d=500.0, alpha_schedule='global', encoding=encoding,
                              encoding_params=params, seed=seed, num_envs=64)
    else:
        steps = RECIPE_STEPS.get(encoding, RECIPE_STEPS['order']).get(n_tasks, 30_000_000)
        rich = encoding != 'paper'
        cfg = QLearningConfig(n_agents=n_agents, n_tasks=n_tasks, total_steps=steps,
                              alpha_d=20.0 if rich else 50.0, alpha_schedule='visits',
                              n_step=3 if rich else 1, mask_idle=True, encoding=encoding,
                              encoding_params=params, seed=seed, num_envs=16384)
    if total_steps is not None:
        cfg.total_steps = int(total_steps)
        cfg.num_envs = min(cfg.num_envs, max(1, cfg.total_steps // 16))
    return cfg


# --- the trainer's batch machinery: n-step ring, update merger, relabel table --------------


class NStepRing:
    """Per-env ring of the last ``n`` (state, action) with their discounted reward sums.

    Every env pushes once per batch, so all entries of one slot were written in the same batch
    and share one age: the age is kept per slot, the discounts ``gamma^k`` come from a table
    and an entry no longer valid (its episode ended) keeps stale values until its slot is
    written again.
    """

    def __init__(self, n, num_envs, gamma):
        self.n, self.gamma = n, gamma
        self.rows = np.zeros((n, num_envs), dtype=np.int64)
        self.act = np.zeros((n, num_envs), dtype=np.int64)
        self.ret = np.zeros((n, num_envs))
        self.valid = np.zeros((n, num_envs), dtype=bool)
        self.age = [0] * n
        # The discounts as numpy computes gamma ** age over an int64 array (same bits).
        self.discount = (gamma ** np.arange(n + 1, dtype=np.int64)).tolist()
        self.slot = 0

    def push(self, rows, action, reward, terminal, ended, next_v, batch, terminal_at=None):
        """Add this step; return ``(rows, actions, targets)`` of the entries now due.

        An entry is due when it holds n rewards or its episode just ended (terminal: no
        bootstrap; cut by the step cap: bootstrap). Entries come out slot by slot, envs in
        order within a slot. With ``action`` None, ``rows`` may be any per-env key (the
        trainer's row-action keys) and the actions returned are None. ``terminal_at``, the
        indices of ``terminal`` if known, saves a pass.
        """
        n, k, age, discount = self.n, self.slot, self.age, self.discount
        scaled = np.empty(reward.shape)
        for s in range(n):
            # Older entries gain this reward at their discount (slot k is about to be reused:
            # its entries were all due last batch).
            if s != k and age[s]:
                self.ret[s] += np.multiply(reward, discount[age[s]], out=scaled)
                age[s] += 1
        self.rows[k], self.ret[k], age[k] = rows, reward, 1
        if action is not None:
            self.act[k] = action
        self.valid[k] = True
        self.slot = (k + 1) % n
        boot = zero_where(terminal if terminal_at is None else terminal_at, next_v)
        any_ended = ended.any()
        out_rows, out_act, out_target = [], [], []
        for s in range(n):
            full = age[s] >= n
            # A young slot has nothing due unless an episode ended (slot k always goes in:
            # the outputs are never empty lists).
            if not age[s] or not (full or any_ended or s == k):
                continue
            due = self.valid[s] if full else self.valid[s] & ended
            idx = np.flatnonzero(due[:batch])
            out_rows.append(self.rows[s].take(idx, mode='clip'))
            if action is not None:
                out_act.append(self.act[s].take(idx, mode='clip'))
            if full:
                # Nearly every env is due: ret + gamma^age V over the whole row, then one
                # gather (the same sums).
                target = np.multiply(boot, discount[age[s]], out=scaled)
                target += self.ret[s]
                target = target.take(idx, mode='clip')
                self.valid[s, :batch] = False
            else:
                target = boot.take(idx, mode='clip')
                target *= discount[age[s]]
                target += self.ret[s].take(idx, mode='clip')
            out_target.append(target)
        # Entries of an ended episode never carry over into the next one (this also retires
        # the due entries of the younger slots).
        if any_ended:
            self.valid &= ~ended
        return (np.concatenate(out_rows), np.concatenate(out_act) if out_act else None,
                np.concatenate(out_target))


def zero_where(cond, values):
    """``np.where(cond, 0.0, values)`` for finite ``values`` (faster; ``cond`` may be indices).

    The values as ``values * ~cond + 0.0`` gave them: adding 0.0 turns ``-0.0`` into ``0.0``
    (the same bits).
    """
    out = values + 0.0
    out[cond] = 0.0
    return out


def relabel_table(space: ActionSpace) -> np.ndarray:
    """``(n, m^m A)``: agent ``i``'s real task under perm id ``p`` and action ``a`` at ``p A + a``.

    Perm ids as :func:`~.base.perm_ids` (mixed radix base ``m``), -1 for none.
    """
    m = space.m
    ids = np.arange(m ** m)
    perm = np.stack([ids // m ** (m - 1 - c) % m for c in range(m)], -1)      # (m^m, m)
    alloc = space.table.T                                                       # (n, A)
    real = np.where(alloc[:, None, :] >= 0,
                    perm[:, np.clip(alloc, 0, None)].transpose(1, 0, 2), -1)     # (n, m^m, A)
    return real.reshape(space.n, -1)


class UpdateMerger:
    """Merges the duplicate keys of a batch in passes over the batch only.

    No sort, no pass over the key space: a scratch array over the key space records, per
    key, one position holding it (whichever store lands last); the positions that find
    themselves there are the representatives.
    """

    def __init__(self):
        self._stamp = np.zeros(0, dtype=np.int32)

    def unique(self, key, key_space):
        """Return ``(first, rep)``: the representatives' positions, and per element its own.

        Distinct keys come in no particular order.
        """
        if self._stamp.size < key_space:
            self._stamp = np.zeros(max(key_space, 2 * self._stamp.size), dtype=np.int32)
        pos = np.arange(key.size, dtype=np.int32)
        self._stamp[key] = pos
        rep = self._stamp.take(key, mode='clip')
        return np.flatnonzero(rep == pos), rep

    def merge(self, key, target, key_space):
        """Return the unique keys, their counts and mean targets (sums in input order)."""
        first, rep = self.unique(key, key_space)
        slot = np.empty(key.size, dtype=np.int64)
        slot[first] = np.arange(first.size)
        which = slot.take(rep, mode='clip')
        cnt = np.bincount(which, minlength=first.size)
        total = np.bincount(which, weights=target, minlength=first.size)
        return key.take(first, mode='clip'), cnt, total / cnt
