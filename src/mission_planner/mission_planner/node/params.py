# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The planner node's parameters: one frozen dataclass, the only place their defaults live."""

from dataclasses import dataclass
import math
from pathlib import Path

from mission_common.fleet import apply_fleet, check_goal_interfaces, Fleet, fleet_from_params
from mission_common.map_source import (
    map_file_param,
    MapSettings,
    path_costs_param,
    planning_resolution_param,
    robot_radius_param,
    world_bounds,
    world_bounds_param,
)
from mission_common.node_params import (
    check_agent_names,
    fleet_file_param,
    fleet_param,
    param,
    require_non_negative,
    require_positive,
)
from mission_common.pose_sources import (
    amcl_pose_timeout_param,
    pose_sources,
    pose_sources_param,
    pose_timeouts,
)
from mission_planner.core.planner_core import Configuration, EVENT_MODES, Options
from mission_planner.learning.encoding import make_encoding
from mission_planner.learning.policy_file import DEFAULT_ENCODING
from mission_planner.observer.estimator import ObserverParams
from mission_planner.peers.registry import ALL_PEER_NAMES, MISSING_ORTOOLS, ORTOOLS, PEER_NAMES
from mission_planner.policy.resolution import POLICY_CHOICES


@dataclass(frozen=True)
class PlannerParams:
    """Parameters of the planner node."""

    agents: tuple[str, ...] = param(
        ('robot1', 'robot2'), 'agent names (namespaces), in cost-matrix row order (with a '
        'fleet: its names)', read_only=True)
    fleet: str = fleet_param()
    fleet_file: str = fleet_file_param()
    decision_rate: float = param(
        2.0, 'regular decisions per second (inputs that change the reduced state also decide)')
    policy: str = param(
        'learned', "'learned' (policy_file or the shipped policy; the learned fleet layer where "
        "none covers the fleet shape), or a peer planner: " + ', '.join(ALL_PEER_NAMES)
        + f' ({ORTOOLS}: with the optional ortools package)',
        read_only=True)
    policy_file: str = param(
        '', 'policy file (.npz); empty = the shipped policy for the agent and task count',
        read_only=True)
    encoding: str = param(
        DEFAULT_ENCODING, 'encoding of the shipped policy to load (and expected of policy_file)',
        read_only=True)
    fallback: str = param(
        'none', "'none': no usable policy is a startup error; 'greedy': decide greedy instead",
        read_only=True)
    world_size: float = param(
        4.0, 'side of the world (m); costs are divided by it for the policy', read_only=True)
    world_bounds: tuple[float, ...] = world_bounds_param()
    map_file: str = map_file_param()
    path_costs: bool = path_costs_param()
    robot_radius: float = robot_radius_param()
    planning_resolution: float = planning_resolution_param()
    frame_id: str = param('map', 'frame of task poses, goal poses and markers', read_only=True)
    odom_frame_id: str = param('', 'frame odometry poses must be in; empty = frame_id',
                               read_only=True)
    goal_retry_s: float = param(
        1.0, 'send the goal again when its agent made no progress toward it for this long (s)')
    goal_interfaces: tuple[str, ...] = param(
        (), "per agent, in agents order: 'auto' (Nav2's NavigateToPose action where nav2_msgs "
        "is importable and the robot's action server answers, else goal_pose), 'topic' "
        "(goal_pose) or 'action'; empty = auto for all", read_only=True)
    stuck_timeout_s: float = param(
        5.0, 'an agent whose pose is fresh (an amcl_pose one: whatever its pose age) and that '
        'made no progress toward its goal for this long (s) is stuck: masked out until it '
        'moves again, its task to the others (0 = never)')
    stuck_penalty_s: float = param(
        30.0, "seconds a stuck agent's pair with its task stays penalised: forbidden while "
        'another available agent may do the task, else its cost + one world side')
    odom_timeout: float = param(
        1.0, 'an agent whose odometry is older (s) is unavailable until it resumes')
    pose_sources: tuple[str, ...] = pose_sources_param()
    amcl_pose_timeout: float = amcl_pose_timeout_param()
    event_decisions: str = param(
        'urgent', "decide at once on 'urgent' input changes (an agent's availability, the task "
        "count; a task done for a route planner), on 'all' reduced-state changes (also task "
        "done, cost levels), or 'none'")
    livelock_steps: int = param(
        20, 'decisions without task progress before greedy takes over (0 = no watchdog)')
    max_input_rate: float = param(
        2000.0, 'per-topic limit (Hz) on every subscription; excess is rejected as flood')
    agent_speed: float = param(
        1.48, "the agents' modelled speed (m/s), a fleet agent's without one of its own: the "
        "route planners' step is speed / decision_rate")
    task_radius: float = param(
        0.05, "a task's completion radius (m), for the route planners", read_only=True)
    model_correction: bool = param(
        True, "the observer (Fig. 2) corrects every policy's costs by the speed factor of each "
        'agent and the progress factor of each region, learned from odometry (off: it still '
        'learns and predicts, the costs stay nominal)')
    model_gain: float = param(
        0.01, "the observer's gain K in (0, 1): an agent's old progress samples decay by 1 - K "
        'per new sample of it (about 1 / K samples per agent are remembered)')
    model_clip: float = param(
        3.0, 'a progress sample counts at most this factor (> 1) away from the model: bounds '
        'what one outlier (a stop, a pose jump) moves the estimate')
    model_grid: int = param(
        4, "the observer's regions per side of the world (progress factor each)", read_only=True)
    model_region_prior: float = param(
        0.5, "samples' worth of prior pulling each region's factor to 1", read_only=True)
    model_file: str = param(
        '', "the observer's model on disk (JSON): read at start when it exists, written when "
        'the mission completes and at shutdown, so a restarted planner goes on from what it '
        'learned of the world (empty = none)', read_only=True)
    guided_learning: bool = param(
        True, "learn from the operator's overrides (a new pin against the planner's choice, a "
        "forbid): a learned per-(agent, region) preference term on every policy's costs and "
        'human-reward Q updates of the learned policy (off: neither)')
    guided_policy_dir: str = param(
        '', 'directory the adapted policy is written to as <base>.guided-<N>.npz (next free '
        'N, never a shipped file) on operator/save_policy and at shutdown; empty = '
        '$ROS_HOME/mission_planner/policies (ROS_HOME defaults to ~/.ros)')
    resync_timeout: float = param(
        3.0, 'the task topics may disagree on the task count this long (s) before the planner '
        're-subscribes them (also done when a publisher of them goes away)')

    def validate(self) -> None:
        check_agent_names(self.agents)
        for name in ('decision_rate', 'world_size', 'goal_retry_s', 'odom_timeout',
                     'max_input_rate', 'resync_timeout', 'agent_speed'):
            require_positive(name, getattr(self, name))
        if self.policy not in POLICY_CHOICES:
            raise ValueError(f'policy must be one of {", ".join(POLICY_CHOICES)}, got '
                             f'{self.policy!r}')
        if self.policy == ORTOOLS and ORTOOLS not in PEER_NAMES:
            raise ValueError(MISSING_ORTOOLS)
        if self.fallback not in ('none', 'greedy'):
            raise ValueError(f"fallback must be 'none' or 'greedy', got {self.fallback!r}")
        make_encoding(self.encoding, 1, 1)  # ValueError naming the known encodings
        if not self.frame_id:
            raise ValueError('frame_id must not be empty')
        if self.event_decisions not in EVENT_MODES:
            raise ValueError(f'event_decisions must be one of {", ".join(EVENT_MODES)}, got '
                             f'{self.event_decisions!r}')
        if self.livelock_steps < 0:
            raise ValueError(f'livelock_steps must be >= 0, got {self.livelock_steps}')
        require_non_negative('amcl_pose_timeout', self.amcl_pose_timeout)
        require_non_negative('stuck_timeout_s', self.stuck_timeout_s)
        require_non_negative('stuck_penalty_s', self.stuck_penalty_s)
        require_non_negative('task_radius', self.task_radius)
        if not (self.fleet or self.fleet_file):  # else with_fleet takes them from the fleet
            pose_sources(self.pose_sources, len(self.agents))
            check_goal_interfaces(self.goal_interfaces, len(self.agents))
        if not 0.0 < self.model_gain < 1.0:
            raise ValueError(f'model_gain must be in (0, 1), got {self.model_gain}')
        if not 1.0 < self.model_clip < math.inf:
            raise ValueError(f'model_clip must be > 1 and finite, got {self.model_clip}')
        if self.model_grid < 1:
            raise ValueError(f'model_grid must be >= 1, got {self.model_grid}')
        require_positive('model_region_prior', self.model_region_prior)
        world_bounds(self.world_size, self.world_bounds, None)
        require_non_negative('robot_radius', self.robot_radius)
        require_non_negative('planning_resolution', self.planning_resolution)
        if self.fleet and self.fleet_file:
            raise ValueError('give the fleet once: fleet or fleet_file, not both')
        guided_dir = Path(self.guided_policy_dir).expanduser()
        if self.guided_policy_dir and guided_dir.exists() and not guided_dir.is_dir():
            raise ValueError(f'guided_policy_dir {self.guided_policy_dir} is not a directory '
                             f'(the adapted policies are written into it)')

    def map_settings(self) -> MapSettings:
        return MapSettings(self.map_file, self.path_costs, self.robot_radius,
                           self.planning_resolution, self.frame_id)

    def fleet_spec(self) -> Fleet | None:
        """Return the fleet of ``fleet`` / ``fleet_file`` (None without one); FleetError."""
        return fleet_from_params(self.fleet, self.fleet_file)

    def with_fleet(self, fleet: Fleet | None) -> 'PlannerParams':
        """Return these parameters with ``agents`` and ``pose_sources`` from ``fleet``.

        :raises FleetError: one of them is set to something the fleet does not say.
        """
        if fleet is None:
            return self
        return apply_fleet(self, {'agents': fleet.names, 'pose_sources': fleet.pose_sources,
                                  'goal_interfaces': fleet.goal_interfaces}, fleet.source)

    def observer_params(self) -> ObserverParams:
        return ObserverParams(gain=self.model_gain, region_prior=self.model_region_prior,
                              clip=math.log(self.model_clip), grid=self.model_grid)

    def core_configuration(self, fleet: Fleet | None = None) -> Configuration:
        """Return the planner core's :class:`~.settings.Configuration` (start-up parameters).

        ``fleet`` gives each agent's modelled speed.
        """
        speeds = fleet.speeds(self.agent_speed) if fleet is not None else ()
        cost_scale = world_bounds(self.world_size, self.world_bounds, None).cost_scale
        return Configuration(world_size=cost_scale, speed=self.agent_speed,
                             task_radius=self.task_radius, speeds=speeds)

    def core_options(self) -> Options:
        """Return the planner core's :class:`~.settings.Options` (the parameters in force)."""
        timeouts = pose_timeouts(pose_sources(self.pose_sources, len(self.agents)),
                                 self.odom_timeout, self.amcl_pose_timeout)
        return Options(odom_timeout=tuple(timeouts.tolist()), goal_retry_s=self.goal_retry_s,
                       livelock_steps=self.livelock_steps, hold_s=1.0 / self.decision_rate,
                       events=self.event_decisions, step=self.agent_speed / self.decision_rate,
                       model_correction=self.model_correction,
                       stuck_timeout_s=self.stuck_timeout_s,
                       stuck_penalty_s=self.stuck_penalty_s, observer=self.observer_params())
