# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""A simulated operator with a hidden preference, overriding the planner in the simulator.

The operator (:class:`SimulatedOperator`) watches every decision; when the planner's allocation
puts an agent on a task its hidden preference (:class:`HiddenPreference`) rules out, it
overrides with a pin, as a human would with ``operator/assign``: the task goes to the nearest
agent the preference allows (else the offending agent goes to the nearest task it may do), and
the pin holds until the task is done. :func:`run_mission` runs one mission of the simulator
(:class:`~mission_planner.learning.simulator.MissionSim`) with the planner's own decision path
(:func:`~mission_planner.core.allocation.checked_allocation`: pins held, the policy deciding the
rest) and, when learning, teaches every override to a
:class:`~mission_planner.guided.reward.GuidedAdapter`. :func:`guided_curve` is the benchmark:
agreement with the hidden preference of the frozen adapted policy on held-out missions, against
the number of overrides it learned from, and its mission steps against the unconstrained policy.

**Agreement** counts the planner's own new assignments (an agent's task changing to a task, as
decided before any override of that step): the share the preference allows. Pure: numpy only.
"""

from dataclasses import dataclass, field, replace
import math

import numpy as np

from mission_common.mission import random_mission
from mission_planner.core.allocation import checked_allocation
from mission_planner.guided.reward import GuidedAdapter, GuidedParams
from mission_planner.learning.simulator import DEFAULT_MAX_STEPS, MissionSim
from mission_planner.policy.greedy import GreedyPolicy
from mission_planner.policy.protocol import DecidedBy, DecisionInputs, PolicyBase

#: The hidden preferences the benchmark knows.
PREFERENCE_KINDS = ('north', 'type', 'corner')


@dataclass(frozen=True)
class HiddenPreference:
    """What the operator wants and never says.

    ``north``: agent ``agent`` is never sent to the north half of the world (``y > world / 2``).
    ``type``: only agent ``agent`` does the tasks tagged ``tag`` (type-A tasks).
    ``corner``: agent ``agent`` is never sent to the north-east quarter (``x > world / 2`` and
    ``y > world / 2``; the region cell ``1,1`` of the adapter's 2 x 2 partition).
    """

    kind: str
    agent: int
    tag: str = 'A'

    def __post_init__(self):
        if self.kind not in PREFERENCE_KINDS:
            raise ValueError(f'preference kind must be one of {", ".join(PREFERENCE_KINDS)}')

    def allows(self, agent: int, task: int, task_xy, world_size: float, tags=None) -> bool:
        """Whether the preference lets ``agent`` do ``task``."""
        if self.kind == 'north':
            return agent != self.agent or float(task_xy[task][1]) <= world_size / 2.0
        if self.kind == 'corner':
            x, y = (float(v) for v in task_xy[task][:2])
            return agent != self.agent or not (x > world_size / 2.0 and y > world_size / 2.0)
        return tags is None or tags[task] != self.tag or agent == self.agent

    def describe(self, names=None) -> str:
        who = names[self.agent] if names else f'agent {self.agent}'
        if self.kind == 'north':
            return f'{who} is never sent to the north half'
        if self.kind == 'corner':
            return f'{who} is never sent to the north-east quarter'
        return f'{who} does the type-{self.tag} tasks'


class SimulatedOperator:
    """Overrides the planner (a pin) where its allocation breaks the hidden preference.

    :param rng: a seeded ``numpy.random.Generator``: which violation is fixed first, and
        whether the operator notices at all (``attention``, the probability per decision).
    """

    def __init__(self, preference: HiddenPreference, rng: np.random.Generator,
                 attention: float = 1.0):
        self.preference = preference
        self.rng = rng
        self.attention = float(attention)

    def override(self, alloc, costs, done, task_xy, world_size, pins, tags=None):
        """Return the pin ``(agent, task)`` the operator sends now, or None.

        :param pins: agent -> pinned task (pins in force; pinned agents are never overridden).
        """
        allows = self.preference.allows
        alloc = [int(a) for a in np.asarray(alloc).tolist()]
        wrong = [(i, j) for i, j in enumerate(alloc)
                 if j >= 0 and i not in pins and not allows(i, j, task_xy, world_size, tags)]
        if not wrong or self.rng.random() >= self.attention:
            return None
        i, j = wrong[int(self.rng.integers(len(wrong)))]
        n, m = len(alloc), len(done)
        helpers = [a for a in range(n) if a not in pins and math.isfinite(costs[a][j])
                   and allows(a, j, task_xy, world_size, tags)]
        if helpers:
            return min(helpers, key=lambda a: costs[a][j]), j
        taken = set(pins.values())
        tasks = [k for k in range(m) if not done[k] and k not in taken
                 and math.isfinite(costs[i][k]) and allows(i, k, task_xy, world_size, tags)]
        if tasks:
            return i, min(tasks, key=lambda k: costs[i][k])
        return None


@dataclass
class MissionRecord:
    """One simulated mission with the operator."""

    steps: int
    livelock: bool
    assignments: int = 0
    agreeing: int = 0
    overrides: int = 0


def mission_tags(rng: np.random.Generator, n_tasks: int, preference: HiddenPreference):
    """Draw each task's type, ``tag`` or ``B`` with equal odds; None (untyped) unless ``type``."""
    if preference.kind != 'type':
        return None
    return [preference.tag if rng.random() < 0.5 else 'B' for _ in range(n_tasks)]


def _decide(policy, greedy, adapter, alloc, costs, done, task_xy, tags, pins):
    if adapter is not None:
        costs = adapter.costs(costs, task_xy, done, tags)
    n = len(alloc)
    inputs = DecisionInputs(np.array(alloc, dtype=np.int64), costs, done, np.ones(n, dtype=bool))
    pinned = None
    if pins:
        pinned = np.full(n, -1, dtype=np.int64)
        for i, j in pins.items():
            pinned[i] = j
    return checked_allocation(policy, DecidedBy.LEARNED, greedy, inputs, pinned), inputs


def run_mission(policy, mission, wander, preference: HiddenPreference, *, adapter=None,
                operator=None, learn=False, tags=None, max_steps=DEFAULT_MAX_STEPS):
    """Run one mission with the planner's decision path; return ``(record, policy)``.

    :param adapter: a :class:`GuidedAdapter` whose preference term the costs get (None: none);
        with ``learn`` it learns from every override and ``policy`` becomes its adapted one.
    :param operator: a :class:`SimulatedOperator` (None: nobody overrides).
    """
    sim, greedy = MissionSim(), GreedyPolicy()
    sim.reset(mission, wander)
    world = mission.world_size
    task_xy = mission.task_arrays().xy
    rec = MissionRecord(0, False)
    pins: dict[int, int] = {}
    while not sim.finished and sim.steps < max_steps:
        alloc, costs, done = sim.observe()
        pins = {i: j for i, j in pins.items() if not done[j]}
        checked, inputs = _decide(policy, greedy, adapter, alloc, costs, done, task_xy, tags,
                                  pins)
        for i, j in enumerate(checked.alloc.tolist()):
            if j >= 0 and j != alloc[i] and i not in pins:
                rec.assignments += 1
                rec.agreeing += preference.allows(i, j, task_xy, world, tags)
        free = not pins
        for _ in range(len(alloc) if operator is not None else 0):
            pin = operator.override(checked.alloc, costs, done, task_xy, world, pins, tags)
            if pin is None:
                break
            rec.overrides += 1
            if learn and adapter is not None:
                adapter.override(checked.alloc, *pin, task_xy, tags=tags, inputs=(
                    (inputs.alloc, inputs.costs, inputs.done) if free else None))
                policy = adapter.policy(len(done)) or policy
            pins[pin[0]] = pin[1]
            free = False
            checked, inputs = _decide(policy, greedy, adapter, alloc, costs, done, task_xy,
                                      tags, pins)
        sim.step(checked.alloc)
    rec.steps, rec.livelock = sim.steps, not sim.finished
    return rec, policy


def episode_rngs(seed: int, episode: int):
    """Return the generators of mission ``episode`` of ``seed``: mission, wander, task types."""
    return (np.random.default_rng([seed, episode, 0]), np.random.default_rng([seed, episode, 1]),
            np.random.default_rng([seed, episode, 2]))


@dataclass
class Evaluation:
    """A frozen policy on held-out missions: agreement with the preference, mean steps."""

    agreement: float
    steps: float
    steps_each: np.ndarray = field(repr=False, default=None)


def evaluate(policy, preference, n_agents, n_tasks, episodes, seed, *, adapter=None,
             as_forbids=False) -> Evaluation:
    """Run ``policy`` (with ``adapter``'s preference term, frozen) on missions of ``seed``.

    ``as_forbids``: the preference is known and imposed as forbidden pairs (what it costs).
    """
    agree = total = 0
    steps = np.zeros(episodes)
    for e in range(episodes):
        mission_rng, wander, tag_rng = episode_rngs(seed, e)
        mission = random_mission(mission_rng, n_agents, n_tasks)
        tags = mission_tags(tag_rng, n_tasks, preference)
        decide = policy
        if as_forbids:
            decide = _Forbidding(policy, preference, mission, tags)
        rec, _ = run_mission(decide, mission, wander, preference, adapter=adapter, tags=tags)
        agree, total, steps[e] = agree + rec.agreeing, total + rec.assignments, rec.steps
    return Evaluation(agree / max(total, 1), float(steps.mean()), steps)


class _Forbidding(PolicyBase):
    """``policy`` with the preference's ruled-out pairs forbidden (cost ``inf``)."""

    def __init__(self, policy, preference, mission, tags):
        self.policy, self.name, self.enc = policy, policy.name, policy.enc
        xy = mission.task_arrays().xy
        n, m = len(mission.agents), len(mission.tasks)
        self.ban = np.array([[not preference.allows(i, j, xy, mission.world_size, tags)
                              for j in range(m)] for i in range(n)])

    @property
    def last(self):
        return self.policy.last

    def decide(self, inputs: DecisionInputs) -> np.ndarray:
        costs = np.where(self.ban & ~np.asarray(inputs.done)[None, :], np.inf, inputs.costs)
        return self.policy.decide(replace(inputs, costs=costs))


@dataclass
class CurvePoint:
    """The adapted policy after ``overrides`` overrides (``missions`` operator missions)."""

    overrides: int
    missions: int
    agreement: float
    steps: float
    q_updates: int
    online_agreement: float


def guided_curve(base, preference: HiddenPreference, *, checkpoints=range(51), train_seed: int,
                 eval_seed: int, eval_episodes: int = 300, max_missions: int = 400,
                 quiet_missions: int = 100, params: GuidedParams = GuidedParams()):
    """Teach a :class:`GuidedAdapter` by a simulated operator; evaluate at each checkpoint.

    Operator missions (and the operator's own generator) are drawn from ``train_seed``,
    evaluation missions from ``eval_seed`` (the same for every point: paired). A checkpoint
    (an override count) is evaluated after the first mission at whose end the count reached
    it; the stream stops after ``max_missions``, or once ``quiet_missions`` missions in a row
    needed no override, with a last point.
    :returns: ``(points, adapter)``.
    """
    n, m = base.n_agents, base.n_tasks
    adapter = GuidedAdapter(n, 1.0, params)
    policy = adapter.adopt(base)
    operator = SimulatedOperator(preference, np.random.default_rng([train_seed, 3]))
    points, pending = [], sorted(checkpoints)
    window, quiet = [], 0

    def point(missions):
        ev = evaluate(policy, preference, n, m, eval_episodes, eval_seed, adapter=adapter)
        online = sum(a for a, _ in window) / max(sum(t for _, t in window), 1)
        points.append(CurvePoint(adapter.overrides, missions, ev.agreement, ev.steps,
                                 adapter.q_updates, online if window else math.nan))
        window.clear()

    for e in range(max_missions):
        if pending and adapter.overrides >= pending[0]:
            while pending and adapter.overrides >= pending[0]:
                pending.pop(0)
            point(e)
        if not pending or quiet >= quiet_missions:
            break
        mission_rng, wander, tag_rng = episode_rngs(train_seed, e)
        mission = random_mission(mission_rng, n, m)
        tags = mission_tags(tag_rng, m, preference)
        rec, policy = run_mission(policy, mission, wander, preference, adapter=adapter,
                                  operator=operator, learn=True, tags=tags)
        window.append((rec.agreeing, rec.assignments))
        quiet = 0 if rec.overrides else quiet + 1
    if window:
        point(e + 1 if quiet < quiet_missions else e)
    return points, adapter
