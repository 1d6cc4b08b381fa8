# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Model mismatch in the simulator: the observer's correction on against off, paired.

The planner's model says every agent drives at the mission's speed in a straight line. Here the
world disagrees: agent ``i`` truly moves ``speed * true_speed[i]`` (``true_speed`` cycles over
the fleet: ``(1.5, 0.5)`` makes 3 agents 1.5, 0.5, 1.5), and a :class:`DetourZone` (a
rectangle) scales the step of every agent that starts a step inside it (a path around an
obstacle closes the distance more slowly; zones multiply where they overlap). Policies are told
nothing: they decide from the modelled costs (correction off) or from the costs the planner's
:class:`~mission_planner.observer.correction.ModelCorrection` makes of them (on): the same
observer, fed each step by the agents' progress toward their tasks, the same
:meth:`~mission_planner.observer.correction.ModelCorrection.correct` (costs, and a route planner's
per-agent step).

Episode ``e`` of seed ``s`` is :func:`~.evaluation.episode_mission` with the wander
stream :func:`~.evaluation.wander_rng`, so the two arms meet the same missions
and the same random motion (paired). One decision step is
:meth:`~.MissionSim.step` (the one dynamics), with the agents' true
step lengths set before it. Pure: numpy only.
"""

from dataclasses import dataclass, replace
import math

import numpy as np

from mission_planner.experiments.evaluation import episode_mission, PolicyResult, wander_rng
from mission_planner.learning.simulator import MissionSim
from mission_planner.observer.correction import ModelCorrection
from mission_planner.observer.estimator import ObserverParams
from mission_planner.policy.protocol import DecisionInputs, Scene

#: Step cap of a mismatch episode (slow agents take longer than the paper's 100).
MISMATCH_MAX_STEPS = 200


@dataclass(frozen=True)
class DetourZone:
    """A rectangle ``[x0, x1] x [y0, y1]`` (world units) where progress is ``factor`` x speed."""

    x0: float
    y0: float
    x1: float
    y1: float
    factor: float

    def __post_init__(self):
        if not (self.x0 < self.x1 and self.y0 < self.y1 and 0.0 < self.factor):
            raise ValueError(f'a detour zone needs x0 < x1, y0 < y1 and factor > 0: {self}')

    def contains(self, xy) -> np.ndarray:
        xy = np.asarray(xy, dtype=float)
        x, y = xy[..., 0], xy[..., 1]
        return (self.x0 <= x) & (x <= self.x1) & (self.y0 <= y) & (y <= self.y1)


def parse_zones(text: str) -> tuple[DetourZone, ...]:
    """Parse ``'x0,y0,x1,y1,factor;...'`` (empty: no zone); ValueError naming the problem."""
    zones = []
    for part in (p for p in text.split(';') if p.strip()):
        values = [float(v) for v in part.split(',')]
        if len(values) != 5:
            raise ValueError(f'a detour zone is x0,y0,x1,y1,factor, got {part!r}')
        zones.append(DetourZone(*values))
    return tuple(zones)


def zone_factor(xy, zones) -> np.ndarray:
    """Return the progress factor at each point of ``xy (..., 2)`` (1 outside every zone)."""
    factor = np.ones(np.asarray(xy).shape[:-1])
    for zone in zones:
        factor = np.where(zone.contains(xy), factor * zone.factor, factor)
    return factor


def zone_scale(from_xy, to_xy, zones, points: int = 32) -> np.ndarray:
    """Per segment, its true travel time over its zone-free time: ``(len(from), len(to))``.

    The mean of ``1 / factor`` over ``points`` evenly spaced points of the straight segment
    (an agent drives straight through a zone, ``factor`` x as fast).
    """
    a = np.asarray(from_xy, dtype=float).reshape(-1, 2)
    b = np.asarray(to_xy, dtype=float).reshape(-1, 2)
    frac = (np.arange(points) + 0.5) / points
    pts = a[:, None, None, :] + (b[None, :, None, :] - a[:, None, None, :]) * frac[:, None]
    return (1.0 / zone_factor(pts, zones)).mean(-1)


class OracleCorrection:
    """The correction from the true world (what a perfect observer could learn): the oracle arm.

    Like :meth:`~mission_planner.observer.correction.ModelCorrection.correct`, from the true speeds
    and zones: costs times the true time scale per pair, and a route planner's scene the true
    step per agent and the true zone factor of every leg (``start_factor``, ``between_factor``).
    """

    def __init__(self, spec, n_agents: int):
        self.speeds = spec.speeds(n_agents)
        self.zones = spec.zones

    def correct(self, inputs: DecisionInputs, agent_xy, task_xy) -> DecisionInputs:
        start = zone_scale(agent_xy, task_xy, self.zones)
        costs = inputs.costs * (start / self.speeds[:, None]) if inputs.costs.size \
            else inputs.costs
        scene = inputs.scene
        if scene is not None:
            scene = replace(scene, step=np.asarray(scene.step, dtype=float) * self.speeds,
                            start_factor=start,
                            between_factor=zone_scale(task_xy, task_xy, self.zones))
        return replace(inputs, costs=costs, scene=scene)


@dataclass(frozen=True)
class MismatchSpec:
    """What differs between the model and the simulated world.

    :ivar true_speed: each agent's true speed over the modelled one (cycled over the fleet).
    :ivar zones: detour zones; :ivar observer: the observer's gains.
    """

    true_speed: tuple[float, ...] = (1.0,)
    zones: tuple[DetourZone, ...] = ()
    observer: ObserverParams = ObserverParams()

    def __post_init__(self):
        if not self.true_speed or min(self.true_speed) <= 0:
            raise ValueError(f'true speeds must be positive, got {self.true_speed}')

    def speeds(self, n_agents: int) -> np.ndarray:
        return np.array([self.true_speed[i % len(self.true_speed)] for i in range(n_agents)])


def run_episode(policy, mission, rng, spec: MismatchSpec, correction,
                max_steps: int = MISMATCH_MAX_STEPS, forecasts: list | None = None,
                leg_overhead: float = 0.5,
                model: ModelCorrection | None = None) -> tuple[int, ModelCorrection]:
    """Run one mismatched episode; return its steps and the observer it trained.

    :param model: the observer to go on training (an earlier episode's: one planner, one world,
        missions in sequence); None: a new one.

    :param correction: True: the observer's correction; False: none; ``'oracle'``: the
        :class:`OracleCorrection` (the observer still learns, unused).

    :param forecasts: when given, ``(t, predicted completion time)`` is appended at the first
        decision with at least half the tasks done (the observer's
        :meth:`~mission_planner.observer.correction.ModelCorrection.forecast`, in steps, with a
        route planner's plan and ``leg_overhead`` steps per leg, the current one included: a
        leg of whole steps takes half a step more than its distance on average).
    """
    sim = MissionSim()
    sim.reset(mission, rng)
    n = len(mission.agents)
    modelled = mission.agent_speeds() * sim.dt
    true_step = modelled * spec.speeds(n)
    if model is None:
        model = ModelCorrection(n, mission.world_size, float(modelled.mean()) / sim.dt,
                                spec.observer)
    for i in range(n):
        model.reset(i)
    oracle = OracleCorrection(spec, n) if correction == 'oracle' else None
    tasks = sim.tasks
    radius = tasks.radius
    while not sim.finished and sim.steps < max_steps:
        alloc, costs, done = sim.observe()
        xy, task_xy = sim.xy[0], sim.task_xy[0]
        inputs = DecisionInputs(alloc, costs, done, np.ones(n, dtype=bool),
                                Scene(xy.copy(), task_xy, modelled.copy(), radius,
                                      tasks.dwell - sim.dwell_done[0], sim.dt))
        if oracle is not None:
            inputs = oracle.correct(inputs, xy, task_xy)
        elif correction:
            inputs = model.correct(inputs, xy, task_xy)
        action = np.asarray(policy.decide(inputs), dtype=np.int64).reshape(n)
        if forecasts is not None and 2 * done.sum() >= len(done) and not done.all():
            f = model.forecast(xy, task_xy, action, done, np.ones(n, dtype=bool),
                               np.isfinite(costs), routes=policy.plan,
                               leg_overhead=leg_overhead * sim.dt,
                               current_overhead=leg_overhead * sim.dt)
            forecasts.append((float(sim.t[0]), float(sim.t[0]) + f.remaining))
            forecasts = None
        driving = [(i, j) for i, j in enumerate(action.tolist()) if j >= 0 and not done[j]]
        for i in set(range(n)) - {i for i, _ in driving}:
            model.reset(i)
        t = float(sim.t[0])
        for i, j in driving:
            model.observe(i, t, xy[i], tuple(task_xy[j].tolist()), 0.0)
        sim.step_len = (true_step * zone_factor(xy, spec.zones))[None]
        sim.step(action)
        t, xy = float(sim.t[0]), sim.xy[0]
        for i, j in driving:
            model.observe(i, t, xy[i], tuple(task_xy[j].tolist()), 0.0)
    return sim.steps, model


def run_paired(policy_factory, n_agents: int, n_tasks: int, episodes: int, seed: int,
               spec: MismatchSpec, *, max_steps: int = MISMATCH_MAX_STEPS,
               name: str = '', arms=('off', 'on'), warm: bool = False) -> dict:
    """Run every episode with the correction off and on (a fresh policy each run).

    :param arms: which of ``'off'``, ``'on'`` and ``'oracle'`` (:class:`OracleCorrection`) run.
    :param warm: the on arm's observer goes on from one episode to the next (what a running
        planner does: it keeps its observer across missions in one world), else each episode
        starts a new one.
    :returns: ``{'off': PolicyResult, 'on': PolicyResult, 'speed_factor': (E, n),
        'forecast_error': (E,)}``: what the observer estimated by the end of each episode and
        its forecast's error at half-way, ``(predicted - actual completion) / actual completion``
        (both of the on arm; nan where the episode had no half-way decision).
    """
    steps = {arm: np.zeros(episodes, dtype=np.int64) for arm in arms}
    kind = {'off': False, 'on': True, 'oracle': 'oracle'}
    carried = None
    factors = np.full((episodes, n_agents), math.nan)
    forecast_error = np.full(episodes, math.nan)
    for e in range(episodes):
        mission = episode_mission(seed, e, n_agents, n_tasks)
        for arm in arms:
            half = []
            taken, model = run_episode(policy_factory(), mission, wander_rng(seed, e), spec,
                                       kind[arm], max_steps, half,
                                       model=carried if arm == 'on' else None)
            if warm and arm == 'on':
                carried = model
            steps[arm][e] = taken
            if arm == 'on' or 'on' not in arms:
                factors[e] = model.observer.speed_factor
                if half:
                    forecast_error[e] = (half[0][1] - taken) / taken
    out = {arm: PolicyResult(f'{name} correction {arm}', s, s >= max_steps)
           for arm, s in steps.items()}
    out['speed_factor'] = factors
    out['forecast_error'] = forecast_error
    return out


def summary(runs: dict, arm: str = 'on') -> dict:
    """Mean steps off / ``arm``, the paired difference (arm - off), its 95% half width, gain %."""
    off, on = runs['off'], runs[arm]
    diff = on.steps.astype(float) - off.steps
    half = 1.96 * diff.std(ddof=1) / math.sqrt(diff.size) if diff.size > 1 else math.nan
    return {'off': off.mean, 'on': on.mean, 'diff': float(diff.mean()), 'ci95': float(half),
            'gain_pct': float(-100.0 * diff.mean() / off.mean),
            'livelocks_off': off.livelocks, 'livelocks_on': on.livelocks}
