# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The planner node's parameters: one frozen dataclass, the only place their defaults live."""

from dataclasses import dataclass

from mission_common.node_params import (
    check_agent_names,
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
from mission_planner.encoding import make_encoding
from mission_planner.planner_core import CoreSettings, EVENT_MODES
from mission_planner.policy_file import DEFAULT_ENCODING


@dataclass(frozen=True)
class PlannerParams:
    """Parameters of the planner node."""

    agents: tuple[str, ...] = param(
        ('robot1', 'robot2'), 'agent names (namespaces), in cost-matrix row order',
        read_only=True)
    decision_rate: float = param(
        2.0, 'regular decisions per second (inputs that change the reduced state also decide)')
    policy: str = param('learned', "'learned' (policy_file or the shipped policy) or 'greedy'",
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
    frame_id: str = param('map', 'frame of task poses, goal poses and markers', read_only=True)
    odom_frame_id: str = param('', 'frame odometry poses must be in; empty = frame_id',
                               read_only=True)
    goal_retry_s: float = param(
        1.0, 'send the goal again when its agent made no progress toward it for this long (s)')
    odom_timeout: float = param(
        1.0, 'an agent whose odometry is older (s) is unavailable until it resumes')
    pose_sources: tuple[str, ...] = pose_sources_param()
    amcl_pose_timeout: float = amcl_pose_timeout_param()
    event_decisions: str = param(
        'urgent', "decide at once on 'urgent' input changes (an agent's availability, the task "
        "count), on 'all' reduced-state changes (also task done, cost levels), or 'none'")
    livelock_steps: int = param(
        20, 'decisions without task progress before greedy takes over (0 = no watchdog)')
    max_input_rate: float = param(
        2000.0, 'per-topic limit (Hz) on every subscription; excess is rejected as flood')

    def validate(self) -> None:
        check_agent_names(self.agents)
        for name in ('decision_rate', 'world_size', 'goal_retry_s', 'odom_timeout',
                     'max_input_rate'):
            require_positive(name, getattr(self, name))
        if self.policy not in ('learned', 'greedy'):
            raise ValueError(f"policy must be 'learned' or 'greedy', got {self.policy!r}")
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
        pose_sources(self.pose_sources, len(self.agents))

    def core_settings(self) -> CoreSettings:
        timeouts = pose_timeouts(pose_sources(self.pose_sources, len(self.agents)),
                                 self.odom_timeout, self.amcl_pose_timeout)
        return CoreSettings(world_size=self.world_size, odom_timeout=tuple(timeouts.tolist()),
                            goal_retry_s=self.goal_retry_s, livelock_steps=self.livelock_steps,
                            hold_s=1.0 / self.decision_rate, events=self.event_decisions)
