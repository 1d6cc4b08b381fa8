# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""A simulated agent: publishes odometry, drives to its goal, wanders when unallocated.

One agent per node, run in the agent's namespace (e.g. ``/robot1``). A thin shell over
:mod:`mission_common.motion`: every odometry period it moves ``speed x`` the time since the
last one (capped at :data:`MAX_TICKS_MOVED` periods, so a late timer on a busy machine does not
make the agent slower than ``speed``, as a real robot would not be) straight toward its goal
(:func:`~mission_common.motion.step_toward`, holding at the goal), or, when its allocation is
-1, along a random heading held for ``wander_period`` (:func:`~mission_common.motion.wander`,
inside the world square). It holds still until it has a goal or an allocation.

On a map (``map_file``, or the ``map`` topic: remap it to the server's, ``map:=/map``) the agent
drives the grid's shortest path to its goal (:meth:`~mission_common.path_costs.PathCosts.route`,
never through an occupied or inflated cell, shortened where a straight segment is free), holds
still when the goal has no path, and wanders only along free segments.

``speed`` is the agent's true speed; the planner's ``agent_speed`` is the modelled one, so the
two apart are a speed mismatch its observer learns. ``detour_zones`` (rectangles, 5 numbers
each: ``x0, y0, x1, y1, factor``) scale the step of an agent inside them, as a path around an
obstacle would; factors multiply where zones overlap.

Topics: see docs/design.md; ``--help`` lists them. Remap ``allocations`` to the planner's
(``allocations:=/allocations``).

A goal_pose is followed whatever the allocation says (a Nav2-style robot never reads
``allocations``); an allocations message whose entry for this agent is -1 drops the goal, and one
that names a task keeps the current goal (the planner sends the new task's goal_pose with it).
"""

from dataclasses import dataclass
import math
import sys

import numpy as np
from rclpy.exceptions import ParameterException
from rclpy.node import Node

from mission_common import messages
from mission_common.fleet import apply_fleet, Fleet, fleet_from_params
from mission_common.input_guard import (
    diagnostic_array,
    diagnostic_status,
    InputGuard,
    RateLimiter,
)
from mission_common.map_source import (
    map_file_param,
    MapSettings,
    MapSource,
    planning_resolution_param,
    robot_radius_param,
    world_bounds,
    world_bounds_param,
)
from mission_common.maps import MapError
from mission_common.motion import step_toward
from mission_common.node_main import help_text, run_node
from mission_common.node_params import (
    agent_names,
    check_agent_names,
    configure,
    fleet_file_param,
    fleet_param,
    guard_updates,
    param,
    require_non_negative,
    require_positive,
)
from mission_common.path_costs import advance
from mission_common.topics import ALLOCATIONS, DIAGNOSTICS, GOAL_POSE, MAP, ODOM

DIAGNOSTICS_PERIOD = 1.0
#: A tick moves the agent for at most this many odometry periods (a stalled process loses time).
MAX_TICKS_MOVED = 3
PUBLISHES = (ODOM, DIAGNOSTICS)
SUBSCRIBES = (GOAL_POSE, ALLOCATIONS, MAP)
SUMMARY = """
Simulated agent: publishes odometry, drives straight to its goal_pose, wanders when
its allocation is -1. Run it in the agent's namespace."""
ROS_ARGS = ('[--ros-args -r __ns:=/robot1 -p NAME:=VALUE --params-file FILE '
            '-r allocations:=/allocations -r map:=/map ...]')


@dataclass(frozen=True)
class AgentConfig:
    """Parameters of the agent node."""

    speed: float = param(
        1.48, "true speed (m/s) when driving to the goal and when wandering (the planner's "
        'agent_speed is the modelled one)')
    detour_zones: tuple[float, ...] = param(
        (), 'detour zones, 5 numbers each: x0, y0, x1, y1 (m), factor: inside the rectangle the '
        'agent moves at factor x speed (factors multiply where zones overlap)')
    start_x: float = param(0.0, 'start position x (m)', read_only=True)
    start_y: float = param(0.0, 'start position y (m)', read_only=True)
    odom_rate: float = param(50.0, 'Hz at which the agent moves and publishes odom')
    frame_id: str = param('map', 'odom header frame; goal_pose must be in this frame')
    child_frame_id: str = param('base_link', 'odom child frame (the twist is in it)')
    position_noise: float = param(0.0, 'std dev (m) of the noise on the published position')
    seed: int = param(0, 'seed of the wander headings and the position noise', read_only=True)
    world_size: float = param(4.0, 'side (m) of the square world the agent wanders in')
    world_bounds: tuple[float, ...] = world_bounds_param()
    map_file: str = map_file_param()
    robot_radius: float = robot_radius_param()
    planning_resolution: float = planning_resolution_param()
    wander_period: float = param(0.5, 'seconds a random wander heading is held')
    agents: tuple[str, ...] = param(
        ('robot1', 'robot2'), 'all agent names, in allocations order (with a fleet: its names)',
        read_only=True)
    fleet: str = fleet_param()
    fleet_file: str = fleet_file_param()
    agent_name: str = param(
        '', 'this agent in agents; empty = the node namespace without the leading /',
        read_only=True)
    max_message_rate: float = param(
        1000.0, 'per-topic limit (Hz) on goal_pose and allocations; excess is rejected as flood')

    def validate(self) -> None:
        for name in ('speed', 'odom_rate', 'world_size', 'wander_period', 'max_message_rate'):
            require_positive(name, getattr(self, name))
        require_non_negative('position_noise', self.position_noise)
        world_bounds(self.world_size, self.world_bounds, None)
        require_non_negative('robot_radius', self.robot_radius)
        if not (math.isfinite(self.start_x) and math.isfinite(self.start_y)):
            raise ValueError('start_x and start_y must be finite')
        if not self.frame_id or not self.child_frame_id:
            raise ValueError('frame_id and child_frame_id must not be empty')
        self.zones()
        check_agent_names(self.agents)
        if self.fleet and self.fleet_file:
            raise ValueError('give the fleet once: fleet or fleet_file, not both')
        names = list(agent_names(self.agents))
        fleet_given = self.fleet or self.fleet_file  # the fleet's names are checked at setup
        if self.agent_name and not fleet_given and self.own_name('') not in names:
            raise ValueError(f'agent_name {self.agent_name!r} is not in agents {names}')

    def zones(self) -> tuple:
        """Return ``detour_zones`` as ``(x0, y0, x1, y1, factor)`` tuples; ValueError if bad."""
        z = self.detour_zones
        if len(z) % 5 or not all(math.isfinite(v) for v in z):
            raise ValueError(f'detour_zones must be finite numbers, 5 per zone, got {list(z)}')
        zones = tuple(tuple(z[k:k + 5]) for k in range(0, len(z), 5))
        for x0, y0, x1, y1, factor in zones:
            if not (x0 < x1 and y0 < y1 and factor > 0):
                raise ValueError(f'a detour zone needs x0 < x1, y0 < y1 and factor > 0, got '
                                 f'{[x0, y0, x1, y1, factor]}')
        return zones

    def zone_factor(self, xy) -> float:
        """Return the product of the factors of the zones ``xy`` is in (1 outside every zone)."""
        factor = 1.0
        for x0, y0, x1, y1, f in self.zones():
            if x0 <= xy[0] <= x1 and y0 <= xy[1] <= y1:
                factor *= f
        return factor

    def own_name(self, namespace: str) -> str:
        """Return this agent's name: ``agent_name``, else ``namespace``, without slashes."""
        return agent_names([self.agent_name or namespace])[0]

    def with_fleet(self, fleet: Fleet | None, name: str, strict: bool = True) -> 'AgentConfig':
        """Return this config with ``agents`` and agent ``name``'s speed and start from ``fleet``.

        :param strict: a parameter set to something else is an error (at start); else (a run
            time update of ``speed``) the parameter wins.
        :raises FleetError: ``name`` is not in the fleet, or (strict) a parameter disagrees.
        """
        if fleet is None:
            return self
        own = fleet.agent(name)
        return apply_fleet(self, {'agents': fleet.names, 'speed': own.speed, 'start_x': own.x,
                                  'start_y': own.y}, fleet.source, strict=strict)


class Agent(Node):
    """Simulated agent node (``--help`` lists its parameters and topics)."""

    def __init__(self, **kwargs):
        super().__init__('agent', **kwargs)
        configure(self, AgentConfig, self._setup)

    def _setup(self, cfg: AgentConfig):
        self._name = cfg.own_name(self.get_namespace())
        self._fleet = fleet_from_params(cfg.fleet, cfg.fleet_file)
        cfg = cfg.with_fleet(self._fleet, self._name)
        self._cfg = cfg
        names = list(agent_names(cfg.agents))
        if self._name not in names:
            raise ValueError(f'agent name {self._name!r} (from '
                             f'{"agent_name" if cfg.agent_name else "the namespace"}) is not in '
                             f'agents {names}; set agent_name or agents')
        self._index = names.index(self._name)
        self._n_agents = len(names)
        self._rng = np.random.default_rng(cfg.seed)
        self._guard = InputGuard(self.get_logger())
        self._set_limit(cfg)
        self._xy = np.array([cfg.start_x, cfg.start_y], dtype=float)
        self._yaw = 0.0
        self._goal = None
        self._allocation = None  # None until an allocations message names this agent
        self._heading = 0.0
        self._heading_ticks = 0
        self._ticked = None  # node-clock seconds of the last motion tick
        self._route = None   # waypoints left to the goal on the map (None: not planned)
        self._bounds = world_bounds(cfg.world_size, cfg.world_bounds, None)
        self._map = MapSource(self, self._guard, MapSettings(
            cfg.map_file, True, cfg.robot_radius, cfg.planning_resolution, cfg.frame_id),
            self._on_map)

        self._pubs = {topic: self.create_publisher(topic.msg_type, topic.name, topic.qos)
                      for topic in PUBLISHES}
        self._goal_sub = self.create_subscription(GOAL_POSE.msg_type, GOAL_POSE.name,
                                                  self._on_goal, GOAL_POSE.qos)
        self._alloc_sub = self.create_subscription(ALLOCATIONS.msg_type, ALLOCATIONS.name,
                                                   self._on_allocations, ALLOCATIONS.qos)
        self._odom_timer = self.create_timer(1.0 / cfg.odom_rate, self._on_tick)
        self._diag_timer = self.create_timer(DIAGNOSTICS_PERIOD, self._publish_diagnostics)
        guard_updates(self, AgentConfig, self._on_config)
        self.get_logger().info(
            f'agent {self._name} (index {self._index} of {names}) at ({cfg.start_x:.2f}, '
            f'{cfg.start_y:.2f}), speed {cfg.speed} m/s, odom {cfg.odom_rate} Hz')
        self._publish_odom(0.0, 0.0)

    # -- state -----------------------------------------------------------------------------

    @property
    def agent_name(self) -> str:
        return self._name

    @property
    def config(self) -> AgentConfig:
        """The parameters in force (with the fleet's agents, speed and start)."""
        return self._cfg

    @property
    def position(self) -> np.ndarray:
        """True (noise-free) position."""
        return self._xy.copy()

    @property
    def map_updates(self) -> int:
        """Maps taken so far (map_file, or each ``map`` message)."""
        return self._map.updates

    @property
    def goal(self):
        return None if self._goal is None else self._goal.copy()

    @property
    def rejected(self) -> dict:
        """Rejected inputs so far, by ``topic:reason`` (as in ``/diagnostics``)."""
        return dict(self._guard.rejected)

    @property
    def mode(self) -> str:
        """``goal`` (driving or holding at it), ``wander``, or ``idle`` (holding, no goal)."""
        if self._goal is not None:
            return 'goal'
        if self._allocation == -1:
            return 'wander'
        return 'idle'

    # -- motion ----------------------------------------------------------------------------

    def _elapsed(self, period: float) -> float:
        """Seconds to move for this tick: the node clock's time since the last, capped."""
        now = self.get_clock().now().nanoseconds * 1e-9
        last, self._ticked = self._ticked, now
        if last is None:
            return period
        return min(max(now - last, 0.0), MAX_TICKS_MOVED * period)

    def _on_tick(self):
        cfg = self._cfg
        dt = self._elapsed(1.0 / cfg.odom_rate)
        step = cfg.speed * dt * (cfg.zone_factor(self._xy) if cfg.detour_zones else 1.0)
        before = self._xy
        mode = self.mode
        if mode == 'goal' and not self._map.on_map:
            self._xy = step_toward(self._xy, self._goal, step)
        elif mode == 'goal':
            if self._route is None:
                self._route = self._map.paths.route(self._xy, self._goal)
            if self._route is not None and len(self._route):
                self._xy, self._route = advance(self._route, self._xy, step)
        elif mode == 'wander':
            if self._heading_ticks <= 0:
                self._heading = float(self._rng.uniform(0.0, 2.0 * math.pi))
                self._heading_ticks = max(1, round(cfg.wander_period * cfg.odom_rate))
            self._heading_ticks -= 1
            self._wander(step)
        moved = self._xy - before
        dist = float(np.hypot(moved[0], moved[1]))
        yaw_before = self._yaw
        if dist > 0:
            self._yaw = math.atan2(moved[1], moved[0])
        if dt > 0.0:
            yaw_rate = math.remainder(self._yaw - yaw_before, 2.0 * math.pi) / dt
            self._publish_odom(dist / dt, yaw_rate)
        else:  # the clock stood still (simulated time not running yet)
            self._publish_odom(0.0, 0.0)

    def _wander(self, step: float) -> None:
        heading = np.array([math.cos(self._heading), math.sin(self._heading)])
        target = self._bounds.clip(self._xy + step * heading)
        if self._map.on_map and not self._map.paths.grid.line_free(self._xy, target):
            self._heading_ticks = 0     # a wall ahead: a new heading next tick
            return
        self._xy = target

    def _on_map(self, grid, paths) -> None:
        self._bounds = world_bounds(self._cfg.world_size, (), grid)
        self._route = None              # plan again on the new map

    def _publish_odom(self, speed, yaw_rate):
        cfg = self._cfg
        x, y = self._xy
        if cfg.position_noise > 0:
            x, y = (x, y) + self._rng.normal(0.0, cfg.position_noise, 2)
        self._pubs[ODOM].publish(messages.odometry_msg(
            x, y, self._yaw, speed, cfg.frame_id, cfg.child_frame_id,
            self.get_clock().now().to_msg(), yaw_rate=yaw_rate,
            position_variance=cfg.position_noise ** 2))

    # -- subscriptions ---------------------------------------------------------------------

    def _on_goal(self, msg):
        if not self._guard.admit(GOAL_POSE.name, self._limiter):
            return
        xy = self._guard.check(GOAL_POSE.name, messages.xy_from_pose_stamped, msg,
                               self._cfg.frame_id)
        if xy is not None:
            goal = np.array(xy, dtype=float)
            if self._goal is None or not np.array_equal(goal, self._goal):
                self._route = None
            self._goal = goal

    def _on_allocations(self, msg):
        if not self._guard.admit(ALLOCATIONS.name, self._limiter):
            return
        alloc = self._guard.check(ALLOCATIONS.name, messages.allocation_from_msg, msg,
                                  self._n_agents)
        if alloc is None:
            return
        own = int(alloc[self._index])
        if own == -1 and self._allocation != -1:
            self._heading_ticks = 0  # a fresh heading for this wander
        if own == -1:
            self._goal = None
            self._route = None
        self._allocation = own

    def _set_limit(self, config: AgentConfig, old=None):
        """Build the flood limiter if its rate is new (always at startup)."""
        if old is None or config.max_message_rate != old.max_message_rate:
            self._limiter = RateLimiter(config.max_message_rate, config.max_message_rate)

    def _on_config(self, config: AgentConfig):
        config = config.with_fleet(self._fleet, self._name, strict=False)
        old, self._cfg = self._cfg, config
        self._set_limit(config, old)
        if config.odom_rate != old.odom_rate:
            self.destroy_timer(self._odom_timer)
            self._odom_timer = self.create_timer(1.0 / config.odom_rate, self._on_tick)

    def _publish_diagnostics(self):
        values = {
            'mode': self.mode, 'x': f'{self._xy[0]:.3f}', 'y': f'{self._xy[1]:.3f}',
            'goal': '' if self._goal is None else f'{self._goal[0]:.3f} {self._goal[1]:.3f}',
            'allocation': '' if self._allocation is None else str(self._allocation),
            'speed': self._cfg.speed, 'odom_rate': self._cfg.odom_rate,
            'zone_factor': f'{self._cfg.zone_factor(self._xy):.3f}',
            'map': 'yes' if self._map.on_map else 'none',
            'route_waypoints': '' if self._route is None else str(len(self._route)),
        }
        status = diagnostic_status(f'agent {self._name}', self._name, values,
                                   message=self.mode)
        self._pubs[DIAGNOSTICS].publish(diagnostic_array(self.get_clock().now().to_msg(),
                                                         self._guard.annotate(status)))


def describe(prog: str) -> str:
    """Return the ``--help`` text of the agent."""
    return help_text(prog, SUMMARY, AgentConfig, publishes=PUBLISHES, subscribes=SUBSCRIBES,
                     ros_args=ROS_ARGS)


def main(args=None, stop=None):
    """Run one agent (``stop``: the entry point's StopSignals, see node_main)."""
    return run_node('agent', Agent, describe, (ParameterException, MapError, ValueError), args,
                    stop=stop)


if __name__ == '__main__':
    sys.exit(main())
