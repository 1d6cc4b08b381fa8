# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The fleet description every node reads: each robot written once (pure: yaml).

A fleet is a list of agents, each with a ``name`` (its namespace), a ``pose_source`` (``odom``
or ``amcl_pose``), a ``speed`` (m/s), ``capabilities``, a ``goal_interface`` (``auto``,
``topic`` or ``action``: how the planner sends it goals) and, for a simulated robot, a start
pose ``x``, ``y``. It comes from a file (``fleet_file``: a mission file, whose ``agents``
section is the fleet, or a file with only ``agents:``) or inline (``fleet``: the same list as
YAML text, the ``fleet`` entry of a params file's ``/**`` section). Every node that has the
parameters reads it; :func:`apply_fleet` takes the node's parameters from it and refuses, with
one line, a parameter set to something else (a parameter left at its default defers to the
fleet).
"""

from dataclasses import dataclass, fields, MISSING, replace
import math
from pathlib import Path

import yaml

from mission_common.mission import read_yaml_file

#: The pose sources a fleet agent may name (mission_common.pose_sources has their topics).
POSE_SOURCES = ('odom', 'amcl_pose')
_KEYS = {'name', 'pose_source', 'speed', 'capabilities', 'x', 'y', 'goal_interface'}
#: How a planner may send an agent its goals (the planner's goal_interfaces).
GOAL_INTERFACES = ('auto', 'topic', 'action')


def per_agent_choices(names, n_agents: int, default: str, known, what: str,
                      parameter: str) -> tuple[str, ...]:
    """Return one name per agent (``names``, or empty: ``default`` for all), each of ``known``.

    :raises ValueError: a wrong count or an unknown name, saying the ``parameter`` and ``what``.
    """
    names = tuple(names) or (default,) * n_agents
    if len(names) != n_agents:
        raise ValueError(f'{parameter} must name one {what} per agent ({n_agents}) or be '
                         f'empty, got {list(names)}')
    unknown = sorted(set(names) - set(known))
    if unknown:
        raise ValueError(f'unknown {what} {unknown[0]!r}; known: {", ".join(known)}')
    return names


class FleetError(ValueError):
    """A fleet description that cannot be used, or a parameter that disagrees with it."""


@dataclass(frozen=True)
class FleetAgent:
    """One robot of the fleet; None = not given (the node's parameter applies)."""

    name: str
    pose_source: str = 'odom'
    speed: float | None = None
    capabilities: tuple[str, ...] = ()
    x: float | None = None
    y: float | None = None
    goal_interface: str = 'auto'


@dataclass(frozen=True)
class Fleet:
    """The robots, in cost-matrix row order, and where they were described (for messages)."""

    agents: tuple[FleetAgent, ...]
    source: str = 'the fleet'

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(a.name for a in self.agents)

    @property
    def pose_sources(self) -> tuple[str, ...]:
        return tuple(a.pose_source for a in self.agents)

    @property
    def goal_interfaces(self) -> tuple[str, ...]:
        return tuple(a.goal_interface for a in self.agents)

    def speeds(self, default: float) -> tuple[float, ...]:
        """Each agent's speed, ``default`` where the fleet gives none."""
        return tuple(default if a.speed is None else a.speed for a in self.agents)

    def agent(self, name: str) -> FleetAgent:
        """Return the agent called ``name``; FleetError naming the fleet's agents if none is."""
        for agent in self.agents:
            if agent.name == name:
                return agent
        raise FleetError(f'agent {name!r} is not in {self.source} (agents: '
                         f'{", ".join(self.names)})')


def _number(value, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(
            value):
        raise FleetError(f'{what} must be a finite number, got {value!r}')
    return float(value)


def _agent(entry, i: int, source: str) -> FleetAgent:
    if not isinstance(entry, dict):
        raise FleetError(f'{source}: agent {i} must be a mapping, got {entry!r}')
    unknown = sorted(set(entry) - _KEYS)
    if unknown:
        raise FleetError(f'{source}: agent {i} has unknown keys {unknown}; known: '
                         f'{", ".join(sorted(_KEYS))}')
    name = entry.get('name')
    if not isinstance(name, str) or not name.strip('/'):
        raise FleetError(f'{source}: agent {i} needs a name')
    name = name.strip('/')
    what = f'{source}: agent {name}'
    pose_source = entry.get('pose_source', 'odom')
    if pose_source not in POSE_SOURCES:
        raise FleetError(f'{what}: pose_source must be one of {", ".join(POSE_SOURCES)}, got '
                         f'{pose_source!r}')
    goal_interface = entry.get('goal_interface', 'auto')
    if goal_interface not in GOAL_INTERFACES:
        raise FleetError(f'{what}: goal_interface must be one of {", ".join(GOAL_INTERFACES)}, '
                         f'got {goal_interface!r}')
    speed = entry.get('speed')
    if speed is not None and _number(speed, f'{what} speed') <= 0:
        raise FleetError(f'{what}: speed must be > 0, got {speed!r}')
    capabilities = entry.get('capabilities') or ()
    if isinstance(capabilities, str) or not all(isinstance(c, str) for c in capabilities):
        raise FleetError(f'{what}: capabilities must be a list of names, got {capabilities!r}')
    x, y = entry.get('x'), entry.get('y')
    if (x is None) != (y is None):
        raise FleetError(f'{what}: give both x and y of the start pose, or neither')
    return FleetAgent(name, pose_source, None if speed is None else float(speed),
                      tuple(capabilities), None if x is None else _number(x, f'{what} x'),
                      None if y is None else _number(y, f'{what} y'), goal_interface)


def fleet_from_data(data, source: str) -> Fleet:
    """Build a fleet from a list of agent mappings or a mapping with an ``agents`` list."""
    if isinstance(data, dict):
        data = data.get('agents')
    if not isinstance(data, list) or not data:
        raise FleetError(f'{source}: no agents (a fleet is a list of agents, or a mapping with '
                         'an agents list)')
    agents = tuple(_agent(entry, i, source) for i, entry in enumerate(data))
    names = [a.name for a in agents]
    repeated = sorted({name for name in names if names.count(name) > 1})
    if repeated:
        raise FleetError(f'{source}: agent names must be unique, {", ".join(repeated)} repeated')
    return Fleet(agents, source)


def load_fleet(path) -> Fleet:
    """Read the fleet of a fleet file or mission file (its ``agents`` section)."""
    path = Path(path).expanduser()
    data = read_yaml_file(path, FleetError, f'fleet_file {path}: cannot read')
    return fleet_from_data(data, f'fleet_file {path}')


def fleet_from_params(fleet: str, fleet_file: str) -> Fleet | None:
    """Return the fleet of the ``fleet`` / ``fleet_file`` parameters; None when both are empty."""
    if fleet and fleet_file:
        raise FleetError('give the fleet once: fleet or fleet_file, not both')
    if fleet_file:
        return load_fleet(fleet_file)
    if not fleet:
        return None
    try:
        data = yaml.safe_load(fleet)
    except yaml.YAMLError as exc:
        raise FleetError(f'parameter fleet is not YAML: {exc}') from None
    return fleet_from_data(data, 'parameter fleet')


def _shown(value) -> str:
    return str(list(value)) if isinstance(value, tuple) else repr(value)


def apply_fleet(config, values: dict, source: str, *, strict: bool = True):
    """Return ``config`` (a parameter dataclass) with the fields in ``values`` from the fleet.

    A field still at its default, or already equal, takes the fleet's value; any other value is
    a disagreement: :class:`FleetError` naming the parameter, both values and ``source``
    (``strict`` False: the field keeps its value, for a run time update). A value None (the
    fleet does not say) leaves the field alone.
    """
    defaults = {f.name: f for f in fields(config)}
    changes = {}
    for name, wanted in values.items():
        if wanted is None:
            continue
        have = getattr(config, name)
        field = defaults[name]
        default = (field.default if field.default_factory is MISSING
                   else field.default_factory())
        if have != wanted and have != default:
            if not strict:
                continue
            raise FleetError(f'parameter {name} is {_shown(have)} but {source} says '
                             f'{_shown(wanted)}: remove the parameter or make them agree')
        changes[name] = wanted
    return replace(config, **changes)


def check_goal_interfaces(names, n_agents: int) -> tuple[str, ...]:
    """Return one goal interface per agent (empty = ``auto`` for all); ValueError if wrong."""
    return per_agent_choices(names, n_agents, 'auto', GOAL_INTERFACES, 'goal interface',
                             'goal_interfaces')
