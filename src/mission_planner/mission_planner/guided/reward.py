# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Human-guided reward (the paper's Section V): the operator's overrides adapt the policy online.

**Why two parts.** The learned policy sees only the reduced state (allocation and cost levels):
it cannot see *why* the operator disagrees ("robot2 is never sent to the north half", "robot1
does the type-A tasks"). Q updates on the reduced state alone would smear such a preference
over every state that looks the same. So an override teaches two things:

1. :class:`PreferenceModel`, a learned per-(agent, task feature) **preference term** added to
   the coupling cost ``j_nm`` (the paper's Eq. 1-2): ``J'[i, j] = J[i, j] + sum_f w[i, f]`` over
   the features ``f`` of task ``j`` (:func:`task_features`: the task's *region*, one cell of a
   ``grid`` x ``grid`` partition of the world, and, where the mission names its tasks, its
   *type tag*, the name without its trailing number: ``A-3`` -> ``A``). The term changes the
   costs, so it changes the reduced state the Q table sees: the policy avoids the pairs the
   operator overrides, in every state. An override "agent ``i`` to task ``k``" against the
   planner's choice is two comparisons: ``(i, k)`` beats ``(i, j)`` (the task the planner gave
   ``i``) and ``(i, k)`` beats ``(p, k)`` (the agent the planner put on ``k``). Each moves the
   weights of the features the two pairs do not share by ``pref_step``: the loser's up, the
   winner's down; weights stay in ``[0, max_pref]`` (unit-square cost units, so a weight of 1
   costs as much as driving the world's side). A forbid is a comparison with a loser only.
2. :class:`HumanReward`, an online **Q update** of the executed state with the human reward:
   the operator's action gets ``r_h = +reward``, the overridden choice ``r_h = -reward``; a
   separate myopic term (discount 0) with a constant step ``q_step``,
   ``d(s, a) <- d(s, a) + q_step (r_h - d(s, a))``, and ``Q'(s, a) = Q(s, a) + d(s, a)``, so
   ``|d| <= reward`` however often the operator repeats itself (Q is in mission steps: the
   default ``reward`` 1 is one step). The operator's action is the best joint action of the
   table in which agent ``i`` does task ``k``; an action training never tried counts from the
   row's lowest tried value. Only a state the table decided itself (visited in training, every
   agent available, no pin in force) is updated.

Pure: standard library and numpy only.
"""

from dataclasses import asdict, dataclass
import math
import re

import numpy as np

from mission_planner.learning.action_space import action_index
from mission_planner.policy.learned import LearnedPolicy

_TRAILING_NUMBER = re.compile(r'[\s_\-.:#]*\d+$')


@dataclass(frozen=True)
class GuidedParams:
    """The step sizes and bounds of the human-guided reward (module docstring).

    :ivar grid: regions per side of the world (a task's region feature).
    :ivar pref_step: how far one comparison moves a preference weight (unit-square cost).
    :ivar max_pref: the largest preference weight (unit-square cost).
    :ivar q_step: the constant step of the human-reward Q update, in (0, 1].
    :ivar reward: the magnitude of the human reward (Q units: mission steps).
    """

    grid: int = 2
    pref_step: float = 0.25
    max_pref: float = 1.0
    q_step: float = 0.5
    reward: float = 1.0

    def __post_init__(self):
        if self.grid < 1:
            raise ValueError(f'grid must be >= 1, got {self.grid}')
        if not 0.0 < self.q_step <= 1.0:
            raise ValueError(f'q_step must be in (0, 1], got {self.q_step}')
        for name in ('pref_step', 'max_pref', 'reward'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f'{name} must be finite and > 0, got {value}')


def task_tag(name: str) -> str:
    """Return a task name's type tag: the name without its trailing number (``A-3`` -> ``A``)."""
    tag = _TRAILING_NUMBER.sub('', str(name))
    return tag or str(name)


def task_features(task_xy, world_size: float, grid: int, tags=None,
                  bounds=None) -> list[tuple[str, ...]]:
    """Return the feature names of every task: its region, then its type tag if given.

    Regions are ``region:<col>,<row>`` of a ``grid`` x ``grid`` partition of the world square
    (column from the west, row from the south; a task on the world's edge or outside it belongs
    to the nearest cell), or of ``bounds`` (a :class:`mission_common.world.WorldBounds`: a
    map's rectangle); tags are ``tag:<tag>`` (:func:`task_tag` of the task's name).
    """
    xy = np.asarray(task_xy, dtype=float).reshape(-1, 2)
    if bounds is not None:
        xy = (xy - [bounds.x_min, bounds.y_min]) / [bounds.width, bounds.height]
        cells = np.clip(np.floor(xy * grid), 0, grid - 1)
    else:
        cells = np.clip(np.floor(xy / float(world_size) * grid), 0, grid - 1)
    cells = np.where(np.isfinite(cells), cells, 0).astype(np.int64).tolist()
    out = []
    for j, (c, r) in enumerate(cells):
        names = [f'region:{c},{r}']
        if tags is not None and tags[j]:
            names.append(f'tag:{tags[j]}')
        out.append(tuple(names))
    return out


class PreferenceModel:
    """The learned preference term ``w[i, f]`` added to the coupling cost (module docstring).

    :param n_agents: agents of the fleet; :param world_size: side of the world (task poses'
        units); :param params: :class:`GuidedParams`.
    """

    def __init__(self, n_agents: int, world_size: float = 1.0,
                 params: GuidedParams = GuidedParams()):
        self.n_agents = int(n_agents)
        self.world_size = float(world_size)
        #: The world's rectangle the regions tile (a map's); None: ``[0, world_size]^2``.
        self.bounds = None
        self.params = params
        #: feature name -> ``(n,)`` weights (unit-square cost), only features seen in a lesson.
        self.weights: dict[str, np.ndarray] = {}
        #: every type tag of the tasks seen (the tag group of :meth:`effective`).
        self.tags_seen: set[str] = set()
        self.lessons = 0
        #: ``(agent, task)`` -> feature -> what the forbids of that pair moved its weights by
        #: (what :meth:`unlearn_forbid` takes back when the operator allows the pair again).
        self.forbid_steps: dict[tuple[int, int], dict[str, float]] = {}

    def features(self, task_xy, tags=None):
        if tags is not None:
            self.tags_seen.update(str(t) for t in tags if t)
        return task_features(task_xy, self.world_size, self.params.grid, tags, self.bounds)

    def effective(self) -> dict[str, np.ndarray]:
        """Return the preference term per feature: each agent's weights above its lowest.

        Per agent and feature group (regions: every cell; tags: every tag seen), the group's
        lowest weight is subtracted: a penalty on every region (or every type) says nothing
        about *which* tasks the agent should do, and would only make it look far from all.
        """
        g = self.params.grid
        groups = {'region': [f'region:{c},{r}' for c in range(g) for r in range(g)],
                  'tag': [f'tag:{t}' for t in sorted(self.tags_seen)]}
        zero = np.zeros(self.n_agents)
        out = {}
        for names in groups.values():
            if not names:
                continue
            table = np.stack([self.weights.get(f, zero) for f in names])
            table = table - table.min(0)
            out.update((f, row) for f, row in zip(names, table) if row.any())
        return out

    def bias(self, task_xy, tags=None) -> np.ndarray:
        """Return the preference term ``(n, m)`` of these tasks (unit-square cost, >= 0)."""
        feats = self.features(task_xy, tags)
        out = np.zeros((self.n_agents, len(feats)))
        effective = self.effective() if self.weights else {}
        for j, names in enumerate(feats):
            for f in names:
                w = effective.get(f)
                if w is not None:
                    out[:, j] += w
        return out

    def adjust(self, costs, task_xy, done, tags=None) -> np.ndarray:
        """Return ``costs`` (unit-square) plus the preference term where a pair is allowed.

        A pair whose term reached ``max_pref`` is a learned forbid (``inf``), unless that
        would forbid the task to every agent allowed it (then the term stays a penalty).
        Forbidden pairs (``inf``) and finished tasks (``done``: cost 0) stay as they are.
        """
        costs = np.asarray(costs, dtype=float)
        if not self.weights:
            return costs
        bias = self.bias(task_xy, tags)
        bias[:, np.asarray(done, dtype=bool)] = 0.0
        allowed = np.isfinite(costs)
        banned = allowed & (bias >= self.params.max_pref - 1e-9)
        banned &= (allowed & ~banned).any(0)[None, :]
        return np.where(banned, np.inf, np.where(allowed, costs + bias, costs))

    def _move(self, agent: int, names, step: float) -> dict[str, float]:
        """Move ``agent``'s weights of ``names`` by ``step`` (bounded); return what moved."""
        hi = self.params.max_pref
        moved = {}
        for f in names:
            w = self.weights.setdefault(f, np.zeros(self.n_agents))
            before = w[agent]
            w[agent] = min(max(w[agent] + step, 0.0), hi)
            moved[f] = float(w[agent] - before)
        return moved

    def unlearn_forbid(self, agent: int, task: int) -> bool:
        """Take back what the forbids of ``(agent, task)`` taught (the operator allows it).

        Each weight moves back by what those forbids moved it (within the bounds); lessons of
        other pairs stay. Returns whether there was anything to take back.
        """
        steps = self.forbid_steps.pop((int(agent), int(task)), {})
        hi = self.params.max_pref
        for f, moved in steps.items():
            w = self.weights.get(f)
            if w is not None:
                w[agent] = min(max(w[agent] - moved, 0.0), hi)
        return bool(steps)

    def learn(self, winner, losers, task_xy, tags=None) -> None:
        """Learn from one intervention: ``winner`` ``(agent, task)`` (or None) beat ``losers``.

        Per comparison, the features the two pairs do not share move by ``pref_step``: the
        loser's weights up, the winner's down (a forbid has no winner: its pair's go up).
        """
        feats = self.features(task_xy, tags)
        step = self.params.pref_step
        for a, j in losers:
            if winner is None:
                taught = self.forbid_steps.setdefault((int(a), int(j)), {})
                for f, moved in self._move(a, feats[j], step).items():
                    taught[f] = taught.get(f, 0.0) + moved
                continue
            i, k = winner
            if a == i:
                self._move(a, [f for f in feats[j] if f not in feats[k]], step)
                self._move(i, [f for f in feats[k] if f not in feats[j]], -step)
            else:
                self._move(a, feats[k], step)
                self._move(i, feats[k], -step)
        self.lessons += 1

    def to_dict(self) -> dict:
        """Return the model as JSON-able data (the guided policy file's metadata)."""
        return {'params': asdict(self.params), 'world_size': self.world_size,
                'lessons': self.lessons, 'tags_seen': sorted(self.tags_seen),
                'weights': {f: [float(v) for v in w] for f, w in sorted(self.weights.items())},
                'forbid_steps': [[i, j, dict(sorted(steps.items()))]
                                 for (i, j), steps in sorted(self.forbid_steps.items())]}

    def load_dict(self, data: dict) -> None:
        """Adopt the weights of :meth:`to_dict` (agents beyond this fleet's are ignored)."""
        n = self.n_agents
        self.weights = {}
        for f, values in dict(data.get('weights', {})).items():
            w = np.zeros(n)
            vals = [float(v) for v in values][:n]
            w[:len(vals)] = np.clip(vals, 0.0, self.params.max_pref)
            self.weights[str(f)] = w
        self.lessons = int(data.get('lessons', 0))
        self.tags_seen = {str(t) for t in data.get('tags_seen', [])}
        self.forbid_steps = {(int(i), int(j)): {str(f): float(v) for f, v in dict(steps).items()}
                             for i, j, steps in data.get('forbid_steps', []) if 0 <= int(i) < n}


@dataclass(frozen=True)
class QUpdate:
    """One human-reward Q update: the state row and the two joint actions (canonical)."""

    row: int
    operator_action: int
    planner_action: int


class HumanReward:
    """The human-reward Q term ``d(s, a)`` over one learned policy (module docstring).

    :param base: the :class:`~.policies.LearnedPolicy` adapted (kept unchanged).
    """

    def __init__(self, base: LearnedPolicy, params: GuidedParams = GuidedParams()):
        self.base = base
        self.params = params
        self.delta: dict[tuple[int, int], float] = {}
        self._rows = dict(zip(base.keys.tolist(), range(base.keys.size)))
        self.policy = base
        self.updates = 0

    def _state(self, alloc, costs, done):
        enc = self.base.enc
        alloc_l = [int(a) for a in np.asarray(alloc).tolist()] if enc.name == 'paper' else None
        code, perm = enc.encode(alloc_l, np.asarray(costs, dtype=float).tolist(),
                                [bool(d) for d in np.asarray(done).tolist()])
        return self._rows.get(code), tuple(int(p) for p in perm)

    def _q(self, row: int, a: int) -> float:
        q = self.base.q[row].astype(float)
        tried = q[np.isfinite(q)]
        base = q[a] if math.isfinite(q[a]) else (float(tried.min()) if tried.size else 0.0)
        return base + self.delta.get((row, a), 0.0)

    def update(self, alloc, costs, done, chosen, winner=None):
        """Reward the operator's action and penalise the planner's ``chosen`` one.

        :param alloc, costs, done: the inputs the planner decided ``chosen`` from (every agent
            available, no pin in force).
        :param winner: ``(agent, task)`` the operator pinned, or None (a forbid: the planner's
            choice is only penalised).
        :returns: the :class:`QUpdate`, or None when the state is not in the table.
        """
        row, perm = self._state(alloc, costs, done)
        if row is None:
            return None
        space, m = self.base.space, self.base.n_tasks
        inv = {real: c for c, real in enumerate(perm)}
        chosen_c = [inv[j] if j >= 0 else -1 for j in np.asarray(chosen).tolist()]
        planner = action_index(chosen_c, m)
        operator = -1
        if winner is not None:
            i, k = winner
            allowed = np.isfinite(np.asarray(costs, dtype=float)[:, list(perm)])
            valid = space.mask_one(int(self.base.open_bits[row]), None, allowed,
                                   **self.base.rules)
            candidates = np.flatnonzero(valid & (space.table[:, i] == inv[k]))
            if not candidates.size:   # the masks leave no such action: any with i on k
                candidates = np.flatnonzero(space.dual_free & (space.table[:, i] == inv[k]))
            operator = int(max(candidates.tolist(), key=lambda a: self._q(row, a)))
            if operator == planner:
                return None
        step, r = self.params.q_step, self.params.reward
        for a, target in ((operator, r), (planner, -r)):
            if a >= 0:
                d = self.delta.get((row, a), 0.0)
                self.delta[(row, a)] = d + step * (target - d)
        self.updates += 1
        self.policy = self._rebuilt(row)
        return QUpdate(row, operator, planner)

    def _rebuilt(self, row: int) -> LearnedPolicy:
        # A new policy from the base table plus every d(s, a): its caches start empty.
        base = self.base
        q = np.array(base.q, dtype=np.float32)
        for (r, a), d in self.delta.items():
            q[r, a] = self._q(r, a)
        best = np.array(base.best_action, dtype=np.int64)
        values = np.array(base.values, dtype=np.float64)
        rows = sorted({r for r, _ in self.delta})
        valid = base.space.masks(base.open_bits[rows], **base.rules)
        masked = np.where(valid, q[rows].astype(float), -np.inf)
        best[rows] = masked.argmax(-1)
        values[rows] = masked.max(-1)
        meta = dict(base.meta)
        meta['human_reward'] = {'updates': self.updates, 'entries': len(self.delta),
                                'q_step': self.params.q_step, 'reward': self.params.reward}
        return LearnedPolicy(base.enc, base.keys, q, base.open_bits, base.rules, meta=meta,
                             best_action=best, values=values)


def override_lessons(planner_alloc, agent: int, task: int) -> list[tuple[int, int]]:
    """Return the pairs an override ``agent -> task`` beat, for the preference term.

    An override says who should do the task: ``(the agent the planner put on task, task)``.
    Only when the planner gave the task to nobody does it say what the agent should do
    instead: ``(agent, the task the planner gave it)``. Empty when the planner had already
    chosen the pair (or the agent was idle and the task unallocated).
    """
    alloc = [int(a) for a in np.asarray(planner_alloc).tolist()]
    if alloc[agent] == task:
        return []
    others = [(p, task) for p, j in enumerate(alloc) if j == task and p != agent]
    if others:
        return others
    return [(agent, alloc[agent])] if alloc[agent] >= 0 else []

def is_learned(policy) -> bool:
    """Whether ``policy`` is a Q table the human reward can update."""
    return isinstance(policy, LearnedPolicy)


class GuidedAdapter:
    """Both parts together, for one fleet: what the planner and the simulated operator use.

    :param n_agents: agents of the fleet; :param world_size: side of the world (task poses'
        units); :param params: :class:`GuidedParams`.
    """

    def __init__(self, n_agents: int, world_size: float = 1.0,
                 params: GuidedParams = GuidedParams()):
        self.params = params
        self.preference = PreferenceModel(n_agents, world_size, params)
        self._rewards: dict[int, HumanReward] = {}   # task count -> the Q term of its policy
        self.overrides = 0
        self.forbids = 0
        self.q_updates = 0

    def adopt(self, policy):
        """Adapt ``policy`` from now on (a learned one; anything else is returned as is).

        A guided policy file's preference weights (its ``guided`` metadata) are adopted too.
        """
        if not is_learned(policy):
            return policy
        guided = policy.meta.get('guided')
        if isinstance(guided, dict) and not self.preference.lessons:
            self.preference.load_dict(guided.get('preference', {}))
        known = self._rewards.get(policy.n_tasks)
        if known is None or policy is not known.policy:
            self._rewards[policy.n_tasks] = HumanReward(policy, self.params)
        return policy

    def policy(self, n_tasks: int):
        """Return the adapted learned policy of ``n_tasks``, or None when none was adopted."""
        reward = self._rewards.get(n_tasks)
        return None if reward is None else reward.policy

    def policies(self) -> dict:
        """Return task count -> the current (adapted) policy of every adopted learned one."""
        return {m: r.policy for m, r in self._rewards.items()}

    def costs(self, costs, task_xy, done, tags=None) -> np.ndarray:
        """Return the policy's costs with the learned preference term (unit-square units)."""
        return self.preference.adjust(costs, task_xy, done, tags)

    def override(self, planner_alloc, agent: int, task: int, task_xy, *, tags=None,
                 inputs=None) -> bool:
        """Learn from the operator pinning ``agent`` to ``task`` against ``planner_alloc``.

        :param inputs: ``(alloc, costs, done)`` the learned policy decided ``planner_alloc``
            from freely (every agent available, no pin), for the Q update; None: none.
        :returns: whether it was an override (the planner had chosen otherwise).
        """
        if int(np.asarray(planner_alloc)[agent]) == task:
            return False
        self.overrides += 1
        losers = override_lessons(planner_alloc, agent, task)
        if losers:
            self.preference.learn((agent, task), losers, task_xy, tags)
        self._q_update(inputs, planner_alloc, (agent, task))
        return True

    def allow(self, agent: int, task: int) -> bool:
        """Undo what the operator's forbids of ``(agent, task)`` taught the preference term.

        (Their Q lesson, a bounded step on the state the planner had then, stays: it said the
        planner's action was worse than the operator's there.) Returns whether anything was.
        """
        return self.preference.unlearn_forbid(agent, task)

    def forbid(self, planner_alloc, agent: int, task: int, task_xy, *, tags=None,
               inputs=None) -> None:
        """Learn from the operator forbidding ``agent`` task ``task``."""
        self.forbids += 1
        self.preference.learn(None, [(agent, task)], task_xy, tags)
        if int(np.asarray(planner_alloc)[agent]) == task:
            self._q_update(inputs, planner_alloc, None)

    def _q_update(self, inputs, planner_alloc, winner) -> None:
        if inputs is None:
            return
        alloc, costs, done = inputs
        reward = self._rewards.get(len(done))
        if reward is not None and reward.update(alloc, costs, done, planner_alloc, winner):
            self.q_updates += 1

    def to_dict(self) -> dict:
        """Return the guided metadata of a saved policy file."""
        return {'preference': self.preference.to_dict(), 'overrides': self.overrides,
                'forbids': self.forbids, 'q_updates': self.q_updates}
