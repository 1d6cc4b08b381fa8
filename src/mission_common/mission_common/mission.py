# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Mission model: agents, tasks and their constraint sets (spatial, temporal, coupling).

Pure Python + numpy + yaml. A :class:`Mission` is immutable; :meth:`Mission.task_arrays` gives the
struct-of-arrays view that the cost model and the simulators use.
"""

from dataclasses import asdict, dataclass, field, replace
import math
from pathlib import Path

import numpy as np
import yaml

from mission_common.world import WorldBounds, WorldError


@dataclass(frozen=True)
class AgentSpec:
    """One agent: a name (its ROS namespace), a start pose and a speed in world units / s.

    ``pose_source`` says where a node reads its map pose (``odom`` or ``amcl_pose``),
    ``goal_interface`` how the planner sends it goals (``auto``, ``topic``, ``action``; see
    :mod:`mission_common.fleet`).
    """

    name: str
    x: float = 0.0
    y: float = 0.0
    speed: float = 0.185
    capabilities: tuple[str, ...] = ()
    pose_source: str = 'odom'
    goal_interface: str = 'auto'


@dataclass(frozen=True)
class Coupling:
    """Which agents may or should do a task (the j_nm term of the cost).

    :ivar forbidden: agents that must never be allocated (cost ``inf``).
    :ivar penalties: extra cost per agent name, as ``((name, cost), ...)``.
    :ivar preferred: if non-empty, every other agent pays ``preference_cost``.
    :ivar required_capability: agents lacking it are forbidden.
    """

    forbidden: tuple[str, ...] = ()
    penalties: tuple[tuple[str, float], ...] = ()
    preferred: tuple[str, ...] = ()
    preference_cost: float = 0.0
    required_capability: str = ''


@dataclass(frozen=True)
class TaskSpec:
    """One task: where (spatial), when (temporal) and by whom (coupling).

    Times are seconds from mission start; ``window_close`` is the deadline (``inf`` = none).
    ``yaw`` (rad) is the heading a robot should have there (None: whatever it arrives with).
    """

    name: str
    x: float
    y: float
    radius: float = 0.0
    dwell: float = 0.0
    window_open: float = 0.0
    window_close: float = math.inf
    priority: float = 1.0
    coupling: Coupling = field(default_factory=Coupling)
    yaw: float | None = None


@dataclass(frozen=True)
class TaskArrays:
    """Struct-of-arrays view of the tasks, shape ``(m,)`` or ``(m, 2)``."""

    xy: np.ndarray
    radius: np.ndarray
    dwell: np.ndarray
    window_open: np.ndarray
    window_close: np.ndarray
    priority: np.ndarray
    yaw: np.ndarray | None = None   # (m,) headings, nan = none (None: no task has one)


@dataclass(frozen=True)
class Mission:
    """A set of agents and a set of tasks in the world ``[0, world_size]^2`` or ``world_bounds``.

    :ivar world_bounds: ``(x_min, y_min, x_max, y_max)``, or empty for the square.
    """

    agents: tuple[AgentSpec, ...]
    tasks: tuple[TaskSpec, ...]
    world_size: float = 1.0
    world_bounds: tuple = ()

    @property
    def bounds(self) -> WorldBounds:
        """The world's rectangle (:class:`~mission_common.world.WorldBounds`)."""
        if self.world_bounds:
            return WorldBounds(*self.world_bounds)
        return WorldBounds.square(self.world_size)

    def __post_init__(self):
        validate_mission(self)

    @property
    def agent_names(self) -> tuple[str, ...]:
        return tuple(a.name for a in self.agents)

    def agent_xy(self) -> np.ndarray:
        return np.array([[a.x, a.y] for a in self.agents], dtype=float).reshape(-1, 2)

    def agent_speeds(self) -> np.ndarray:
        return np.array([a.speed for a in self.agents], dtype=float)

    def task_arrays(self) -> TaskArrays:
        t = self.tasks
        return TaskArrays(
            xy=np.array([[k.x, k.y] for k in t], dtype=float).reshape(-1, 2),
            radius=np.array([k.radius for k in t], dtype=float),
            dwell=np.array([k.dwell for k in t], dtype=float),
            window_open=np.array([k.window_open for k in t], dtype=float),
            window_close=np.array([k.window_close for k in t], dtype=float),
            priority=np.array([k.priority for k in t], dtype=float),
            yaw=np.array([math.nan if k.yaw is None else k.yaw for k in t], dtype=float),
        )

    def with_tasks(self, tasks) -> 'Mission':
        return replace(self, tasks=tuple(tasks))


class MissionError(ValueError):
    """A mission file or mission value that cannot be used, with the reason."""


def _finite(value, what):
    if not isinstance(value, (int, float)) or not math.isfinite(value):
        raise MissionError(f'{what} must be a finite number, got {value!r}')


def validate_mission(mission: Mission) -> None:
    """Raise :class:`MissionError` naming the first problem found."""
    if not mission.agents:
        raise MissionError('a mission needs at least one agent')
    _finite(mission.world_size, 'world_size')
    if mission.world_size <= 0:
        raise MissionError('world_size must be > 0')
    if mission.world_bounds:
        try:
            WorldBounds(*mission.world_bounds)
        except (TypeError, WorldError) as exc:
            raise MissionError(f'world_bounds: {exc}') from exc
    names = [a.name for a in mission.agents]
    if len(set(names)) != len(names):
        raise MissionError(f'agent names must be unique, got {names}')
    for a in mission.agents:
        if not a.name:
            raise MissionError('agent name must not be empty')
        _finite(a.x, f'agent {a.name} x')
        _finite(a.y, f'agent {a.name} y')
        _finite(a.speed, f'agent {a.name} speed')
        if a.speed <= 0:
            raise MissionError(f'agent {a.name} speed must be > 0')
    for k in mission.tasks:
        _finite(k.x, f'task {k.name} x')
        _finite(k.y, f'task {k.name} y')
        for what in ('radius', 'dwell', 'window_open'):
            _finite(getattr(k, what), f'task {k.name} {what}')
            if getattr(k, what) < 0:
                raise MissionError(f'task {k.name} {what} must be >= 0')
        if math.isnan(k.window_close) or k.window_close < k.window_open:
            raise MissionError(f'task {k.name} window_close must be >= window_open')
        _finite(k.priority, f'task {k.name} priority')
        if k.yaw is not None:
            _finite(k.yaw, f'task {k.name} yaw')
        if k.priority <= 0:
            raise MissionError(f'task {k.name} priority must be > 0')
        for _, cost in k.coupling.penalties:
            _finite(cost, f'task {k.name} penalty')
            if cost < 0:
                raise MissionError(f'task {k.name} penalties must be >= 0')
        _finite(k.coupling.preference_cost, f'task {k.name} preference_cost')
        if k.coupling.preference_cost < 0:
            raise MissionError(f'task {k.name} preference_cost must be >= 0')


def pose_outside_world(x: float, y: float, world_size: float, margin: float = 0.0) -> str:
    """Return why ``(x, y)`` lies outside the world square grown by ``margin``, or ``''``.

    A task whose completion radius reaches into ``[0, world_size]^2`` can be done by an agent
    inside the world, so a task is checked with its radius as ``margin``. Non-finite
    coordinates are outside.
    """
    lo, hi = -margin, world_size + margin
    if not (lo <= x <= hi and lo <= y <= hi):   # False for nan too
        return (f'({x:.6g}, {y:.6g}) is outside the world [0, {world_size:g}]^2'
                + (f' grown by {margin:g}' if margin else ''))
    return ''


@dataclass(frozen=True)
class TaskProblem:
    """A task the fleet can never do, or one whose coupling names an agent it does not have.

    :ivar reason: the diagnostics name: ``outside_world``, ``no_capable_agent`` (no agent has
        the required capability), ``forbidden_for_all`` (every agent is forbidden, by name or
        for lack of the capability) or ``unknown_agent`` (forbidden, preferred or penalties
        name an agent the fleet lacks: a typo the cost model silently ignores).
    """

    index: int
    task: str
    reason: str
    detail: str

    def __str__(self) -> str:
        return f'task {self.index} ({self.task}): {self.reason} ({self.detail})'


def task_problems(task: TaskSpec, agents, world_size=None) -> list[tuple]:
    """Return ``(reason, detail)`` of every :class:`TaskProblem` of ``task`` for ``agents``.

    The same rules as :func:`mission_common.costs.coupling_costs`: a task is infeasible when its
    cost is ``inf`` for every agent. ``world_size`` (a side, or
    :class:`~mission_common.world.WorldBounds`) None skips the world check.
    """
    problems = []
    if world_size is not None:
        world = world_size if isinstance(world_size, WorldBounds) else \
            WorldBounds.square(world_size)
        outside = world.outside(task.x, task.y, task.radius)
        if outside:
            problems.append(('outside_world', outside))
    names = [a.name for a in agents]
    c = task.coupling
    for which, named in (('forbidden', c.forbidden), ('preferred', c.preferred),
                         ('penalties', [name for name, _ in c.penalties])):
        unknown = [name for name in named if name not in names]
        if unknown:
            problems.append(('unknown_agent', f'{which} names {", ".join(unknown)}; the agents '
                                              f'are {", ".join(names)}'))
    capable = [a.name for a in agents
               if not c.required_capability or c.required_capability in a.capabilities]
    if not capable:
        problems.append(('no_capable_agent',
                         f'no agent has the capability {c.required_capability!r}'))
    elif all(name in c.forbidden for name in capable):
        problems.append(('forbidden_for_all', f'forbidden for {", ".join(capable)}'
                         + (f', the others lack {c.required_capability!r}'
                            if len(capable) < len(names) else '')))
    return problems


def mission_problems(mission: Mission, *, check_world: bool = True) -> tuple[TaskProblem, ...]:
    """Return the :class:`TaskProblem` s of every task of ``mission``, by task index."""
    world = mission.bounds if check_world else None
    return tuple(TaskProblem(j, task.name, reason, detail)
                 for j, task in enumerate(mission.tasks)
                 for reason, detail in task_problems(task, mission.agents, world))


def check_tasks_in_world(mission: Mission) -> None:
    """Raise :class:`MissionError` naming the first task outside the world (within its radius)."""
    for j, task in enumerate(mission.tasks):
        outside = mission.bounds.outside(task.x, task.y, task.radius)
        if outside:
            raise MissionError(f'task {j} ({task.name}) at {outside}')


def _coupling_from_dict(d) -> Coupling:
    d = dict(d or {})
    penalties = d.pop('penalties', {}) or {}
    unknown = set(d) - {'forbidden', 'preferred', 'preference_cost', 'required_capability'}
    if unknown:
        raise MissionError(f'unknown coupling keys {sorted(unknown)}')
    return Coupling(
        forbidden=tuple(d.get('forbidden', ())),
        penalties=tuple((str(k), float(v)) for k, v in dict(penalties).items()),
        preferred=tuple(d.get('preferred', ())),
        preference_cost=float(d.get('preference_cost', 0.0)),
        required_capability=str(d.get('required_capability', '') or ''),
    )


def _build(cls, d, what):
    names = {f for f in cls.__dataclass_fields__}
    unknown = set(d) - names
    if unknown:
        raise MissionError(f'unknown {what} keys {sorted(unknown)}')
    return d


def mission_from_dict(data: dict) -> Mission:
    """Build a mission from plain data (the YAML layout, see ``config/missions/``)."""
    if not isinstance(data, dict):
        raise MissionError('a mission must be a mapping with agents and tasks')
    try:
        agents = []
        for i, a in enumerate(data.get('agents') or []):
            a = dict(_build(AgentSpec, dict(a), 'agent'))
            a.setdefault('name', f'robot{i + 1}')
            a['capabilities'] = tuple(a.get('capabilities', ()))
            agents.append(AgentSpec(**a))
        tasks = []
        for i, k in enumerate(data.get('tasks') or []):
            k = dict(_build(TaskSpec, dict(k), 'task'))
            k.setdefault('name', f'task{i}')
            k['coupling'] = _coupling_from_dict(k.get('coupling'))
            if k.get('window_close') is None:
                k['window_close'] = math.inf
            for key in ('x', 'y', 'radius', 'dwell', 'window_open', 'window_close', 'priority',
                        'yaw'):
                if k.get(key) is not None:
                    k[key] = float(k[key])
            tasks.append(TaskSpec(**k))
        bounds = tuple(float(v) for v in data.get('world_bounds') or ())
        return Mission(tuple(agents), tuple(tasks), float(data.get('world_size', 1.0)), bounds)
    except (TypeError, KeyError) as exc:
        raise MissionError(f'malformed mission: {exc}') from exc


def mission_to_dict(mission: Mission) -> dict:
    """Plain data for :func:`mission_from_dict` (round-trips)."""
    out = {'world_size': mission.world_size, 'agents': [], 'tasks': []}
    if mission.world_bounds:
        out['world_bounds'] = list(mission.world_bounds)
    for a in mission.agents:
        d = asdict(a)
        d['capabilities'] = list(a.capabilities)
        out['agents'].append(d)
    for k in mission.tasks:
        d = asdict(k)
        c = k.coupling
        d['coupling'] = {
            'forbidden': list(c.forbidden), 'penalties': dict(c.penalties),
            'preferred': list(c.preferred), 'preference_cost': c.preference_cost,
            'required_capability': c.required_capability,
        }
        d['window_close'] = None if math.isinf(k.window_close) else k.window_close
        out['tasks'].append(d)
    return out


def read_yaml_file(path, error: type[Exception], what: str):
    """Return the YAML document of the file ``path``; ``error('<what>: <the problem>')``."""
    try:
        return yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise error(f'{what}: {exc}') from None


def load_mission(path) -> Mission:
    """Load a mission YAML file; raise :class:`MissionError` naming the file and problem."""
    path = Path(path)
    data = read_yaml_file(path, MissionError, f'{path}: cannot read mission')
    try:
        return mission_from_dict(data)
    except MissionError as exc:
        raise MissionError(f'{path}: {exc}') from exc


def save_mission(mission: Mission, path) -> None:
    Path(path).write_text(yaml.safe_dump(mission_to_dict(mission), sort_keys=False))


def random_mission(rng: np.random.Generator, n_agents: int, n_tasks: int, *,
                   world_size: float = 1.0, speed: float = 0.185, radius: float = 0.0,
                   agent_names=None, world_bounds=(), sample=None) -> Mission:
    """Agents and tasks placed uniformly at random in the world (the paper's experiment).

    :param world_bounds: the world's rectangle (empty: ``[0, world_size]^2``).
    :param sample: ``sample(rng, k) -> (k, 2)`` poses instead of uniform ones (a map's free
        cells, :func:`mission_common.map_gen.sample_free`).
    """
    names = list(agent_names) if agent_names else [f'robot{i + 1}' for i in range(n_agents)]
    if len(names) != n_agents:
        raise MissionError('agent_names must have n_agents entries')
    if sample is not None:
        pts = np.asarray(sample(rng, n_agents + n_tasks), dtype=float)
    elif world_bounds:
        pts = WorldBounds(*world_bounds).uniform(rng, n_agents + n_tasks)
    else:
        pts = rng.uniform(0.0, world_size, size=(n_agents + n_tasks, 2))
    agents = tuple(AgentSpec(names[i], float(pts[i, 0]), float(pts[i, 1]), speed)
                   for i in range(n_agents))
    tasks = tuple(TaskSpec(f'task{j}', float(pts[n_agents + j, 0]), float(pts[n_agents + j, 1]),
                           radius=radius) for j in range(n_tasks))
    return Mission(agents, tasks, world_size, tuple(float(v) for v in world_bounds))
