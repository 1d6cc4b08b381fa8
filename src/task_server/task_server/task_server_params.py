# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The task server's parameters (:class:`TaskServerConfig`) and the mission it starts from.

Defaults and descriptions live here only: ``config/task_server.yaml`` is generated from
:class:`TaskServerConfig` (``make params``). :func:`build_mission` is also what the one-process
runner and the launch file use to place the agents where the server's mission says.
"""

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from mission_common.costs import CostWeights
from mission_common.fleet import apply_fleet, Fleet, fleet_from_params
from mission_common.map_gen import sample_free
from mission_common.map_source import (
    map_file_param,
    MapSettings,
    path_costs_param,
    planning_resolution_param,
    resolve_map_file,
    robot_radius_param,
    shared_map_file,
    world_bounds,
    world_bounds_param,
)
from mission_common.mission import (
    AgentSpec,
    check_tasks_in_world,
    load_mission,
    Mission,
    MissionError,
    random_mission,
)
from mission_common.node_params import (
    agent_names,
    check_agent_names,
    fleet_file_param,
    fleet_param,
    param,
    require_non_negative,
    require_positive,
)
from mission_common.package_files import package_file
from mission_common.pose_sources import (
    amcl_pose_timeout_param,
    pose_sources,
    pose_sources_param,
    pose_timeouts,
)


@dataclass(frozen=True)
class TaskServerConfig:
    """Parameters of the task server node."""

    agents: tuple[str, ...] = param(
        ('robot1', 'robot2'), 'agent names (namespaces); cost matrix rows in this order (with '
        'a fleet: its names)', read_only=True)
    fleet: str = fleet_param()
    fleet_file: str = fleet_file_param()
    mission_file: str = param(
        '', 'mission YAML file (relative paths are also looked up in the package config/missions'
        '); empty = a seeded random mission', read_only=True)
    random_tasks: int = param(3, 'number of tasks of the random mission', read_only=True)
    seed: int = param(0, 'seed of the random mission', read_only=True)
    world_size: float = param(
        4.0, 'side of the square world (m) of the random mission (a mission file gives its '
        'own); a task must lie in the world, within its radius', read_only=True)
    world_bounds: tuple[float, ...] = world_bounds_param()
    map_file: str = map_file_param()
    path_costs: bool = path_costs_param()
    robot_radius: float = robot_radius_param()
    planning_resolution: float = planning_resolution_param()
    frame_id: str = param('map', 'frame of task poses; odometry and tasks/add must use it',
                          read_only=True)
    task_radius: float = param(
        0.05, 'completion radius (m) of random and added tasks; minimum radius of file tasks',
        read_only=True)
    cost_rate: float = param(10.0, 'Hz at which costs are recomputed (published if changed)')
    wait_weight: float = param(0.0, 'cost per second until a task time window opens')
    lateness_weight: float = param(0.0, 'cost per second past a task deadline')
    dwell_weight: float = param(0.0, 'cost per second of dwell still to do')
    database: str = param('', 'SQLite file keeping the mission across restarts; empty = memory',
                          read_only=True)
    odom_timeout: float = param(
        1.0, 'seconds after which an agent without odometry stops accumulating dwell')
    pose_sources: tuple[str, ...] = pose_sources_param()
    amcl_pose_timeout: float = amcl_pose_timeout_param()
    max_message_rate: float = param(
        1000.0, 'per-topic limit (Hz) on odom and allocations; excess is rejected as flood')
    max_add_rate: float = param(20.0, 'limit (Hz) on tasks/add; excess is rejected as flood')
    max_command_rate: float = param(
        20.0, 'limit (Hz) on each operator command topic (tasks/cancel, operator/assign, '
        'forbid, allow, priority); excess is rejected as flood')
    max_tasks: int = param(
        100, 'most tasks (mission and added); a tasks/add beyond it is rejected as '
        'too_many_tasks')

    def validate(self) -> None:
        check_agent_names(self.agents)
        if self.random_tasks < 0:
            raise ValueError(f'random_tasks must be >= 0, got {self.random_tasks}')
        if self.max_tasks < 0:
            raise ValueError(f'max_tasks must be >= 0, got {self.max_tasks}')
        if not self.frame_id:
            raise ValueError('frame_id must not be empty')
        require_positive('world_size', self.world_size)
        world_bounds(self.world_size, self.world_bounds, None)
        require_non_negative('robot_radius', self.robot_radius)
        require_non_negative('planning_resolution', self.planning_resolution)
        require_non_negative('task_radius', self.task_radius)
        for name in ('cost_rate', 'odom_timeout', 'max_message_rate', 'max_add_rate',
                     'max_command_rate'):
            require_positive(name, getattr(self, name))
        require_non_negative('amcl_pose_timeout', self.amcl_pose_timeout)
        if not (self.fleet or self.fleet_file):  # else with_fleet takes both from the fleet
            self.pose_timeouts()
        self.weights()

        if self.fleet and self.fleet_file:
            raise ValueError('give the fleet once: fleet or fleet_file, not both')

    def fleet_spec(self) -> Fleet | None:
        """Return the fleet of ``fleet`` / ``fleet_file`` (None without one); FleetError."""
        return fleet_from_params(self.fleet, self.fleet_file)

    def with_fleet(self, fleet: Fleet | None) -> 'TaskServerConfig':
        """Return this config with ``agents`` and ``pose_sources`` from ``fleet``.

        :raises FleetError: one of them is set to something the fleet does not say.
        """
        if fleet is None:
            return self
        return apply_fleet(self, {'agents': fleet.names, 'pose_sources': fleet.pose_sources},
                           fleet.source)

    def pose_timeouts(self) -> np.ndarray:
        """Seconds after which each agent's last pose is stale (it then earns no dwell)."""
        sources = pose_sources(self.pose_sources, len(self.agents))
        return pose_timeouts(sources, self.odom_timeout, self.amcl_pose_timeout)

    def map_settings(self) -> MapSettings:
        return MapSettings(self.map_file, self.path_costs, self.robot_radius,
                           self.planning_resolution, self.frame_id)

    def weights(self) -> CostWeights:
        return CostWeights(wait=self.wait_weight, lateness=self.lateness_weight,
                           dwell=self.dwell_weight)


def resolve_mission_file(path: str) -> Path:
    """``path`` as given if it exists, else the same name in the package's config/missions."""
    given = Path(path).expanduser()
    if given.is_absolute() or given.exists():
        return given
    shipped = package_file('task_server', Path('config', 'missions', given),
                           Path(__file__).resolve().parents[1])
    return given if shipped is None else shipped


def build_mission(config: TaskServerConfig, fleet: Fleet | None = None, paths=None) -> Mission:
    """Build the mission the server starts from: the mission file's or a seeded random one.

    Rows follow ``config.agents`` (with a fleet, its names, ``fleet`` or else the config's
    ``fleet_spec()``): a fleet agent gets the fleet's start, speed and capabilities; without a
    fleet, every name must be one of the mission file's agents when it has any (a mismatch is
    a :class:`MissionError`, never a default spec in its place), a file without agents gives
    each a default spec. A mission file that describes agents besides a fleet must agree with
    it. Random missions use ``numpy.random.default_rng(seed)`` and place the agents too, so a
    one-process stack can start its agents where the server's mission says.

    :param paths: the map's :class:`~mission_common.path_costs.PathCosts` (None: no map): the
        world is the map's rectangle and random poses are free cells a robot can reach.
    """
    fleet = config.fleet_spec() if fleet is None else fleet
    config = config.with_fleet(fleet)
    names = agent_names(config.agents)
    grid = None if paths is None or not paths.on_map else paths.grid
    bounds = world_bounds(config.world_size, config.world_bounds,
                          None if grid is None else grid.map)
    square = not config.world_bounds and grid is None
    if not config.mission_file:
        sample = None if grid is None else (lambda rng, k: sample_free(rng, grid, k))
        mission = random_mission(np.random.default_rng(config.seed), len(names),
                                 config.random_tasks, world_size=config.world_size,
                                 radius=config.task_radius, agent_names=list(names),
                                 world_bounds=() if square else bounds.as_list(), sample=sample)
        if fleet is None:
            return mission
        return Mission(fleet_agents(fleet, mission.agents), mission.tasks, mission.world_size,
                       mission.world_bounds)
    path = resolve_mission_file(config.mission_file)
    loaded = load_mission(path)
    by_name = {a.name: a for a in loaded.agents}
    if fleet is not None:
        agents = fleet_agents(fleet)
        if loaded.agents:
            check_file_agrees(path, by_name, fleet)
            agents = tuple(by_name[name] for name in fleet.names)
    elif loaded.agents:
        missing = [name for name in names if name not in by_name]
        if missing:
            raise MissionError(
                f'{path}: agents {", ".join(missing)} not in the file (its agents: '
                f'{", ".join(by_name)}); set agents to its names, or fleet_file:={path} for '
                'every node')
        agents = tuple(by_name[name] for name in names)
    else:
        agents = tuple(AgentSpec(name) for name in names)
    tasks = tuple(replace(k, radius=max(k.radius, config.task_radius)) for k in loaded.tasks)
    mission = Mission(agents, tasks, loaded.world_size,
                      loaded.world_bounds if square else tuple(bounds.as_list()))
    try:
        check_tasks_in_world(mission)
    except MissionError as exc:
        raise MissionError(f'{path}: {exc}') from exc
    return mission


def fleet_agents(fleet: Fleet, placed=None) -> tuple[AgentSpec, ...]:
    """Return the fleet's agents as specs.

    ``placed``: the specs whose start an agent the fleet does not place takes (a random
    mission's); None: the origin.
    """
    specs = []
    for i, a in enumerate(fleet.agents):
        x, y = ((a.x, a.y) if a.x is not None else
                (placed[i].x, placed[i].y) if placed is not None else (0.0, 0.0))
        specs.append(AgentSpec(a.name, x, y, AgentSpec.speed if a.speed is None else a.speed,
                               a.capabilities, a.pose_source, a.goal_interface))
    return tuple(specs)


def check_file_agrees(path, described: dict, fleet: Fleet) -> None:
    """Raise :class:`MissionError` unless the file's agents (by name) are the fleet's.

    Compared: every fleet agent is described, with the fleet's pose source and capabilities,
    and its speed and start where the fleet gives them.
    """
    for a in fleet.agents:
        own = described.get(a.name)
        if own is None:
            raise MissionError(f"{path}: the fleet's agent {a.name} is not among the file's "
                               f'agents ({", ".join(described)})')
        pairs = [('pose_source', own.pose_source, a.pose_source),
                 ('capabilities', list(own.capabilities), list(a.capabilities))]
        if a.speed is not None:
            pairs.append(('speed', own.speed, a.speed))
        if a.x is not None:
            pairs.append(('start', (own.x, own.y), (a.x, a.y)))
        for what, here, there in pairs:
            if here != there:
                raise MissionError(f'{path}: agent {a.name} {what} is {here} in the file but '
                                   f'{there} in {fleet.source}')


def server_mission(config: TaskServerConfig) -> Mission:
    """Return the mission a server with ``config`` starts from, its ``map_file`` read.

    What :func:`build_mission` gives with the map's cost source: random poses on free cells.
    The launch file places the agents with it.
    """
    if not config.map_file:
        return build_mission(config)
    grid = shared_map_file(resolve_map_file(config.map_file), config.frame_id)
    return build_mission(config, paths=config.map_settings().planning(grid))
