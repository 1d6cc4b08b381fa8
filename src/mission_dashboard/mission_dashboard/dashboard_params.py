# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The dashboard node's parameters (:class:`DashboardParams`), defaults and descriptions."""

from dataclasses import dataclass

from mission_common.node_params import check_agent_names, param, require_positive
from mission_common.pose_sources import pose_sources, pose_sources_param


@dataclass(frozen=True)
class DashboardParams:
    """Parameters of the dashboard node."""

    agents: tuple[str, ...] = param(
        ('robot1', 'robot2'), 'agent names (namespaces), in allocations order', read_only=True)
    world_size: float = param(
        4.0, 'side of the square world (m) drawn when no map comes on the map topic',
        read_only=True)
    frame_id: str = param('map', 'frame of task poses and tasks/add', read_only=True)
    pose_sources: tuple[str, ...] = pose_sources_param()
    host: str = param(
        '127.0.0.1', 'address the web server binds; anything but loopback needs token or '
        'token_file', read_only=True)
    port: int = param(8080, 'TCP port of the web server (0 = any free port)', read_only=True)
    token: str = param(
        '', 'token every command request must carry (X-Dashboard-Token); empty on loopback = '
        'a new one per run, written into the page it serves', read_only=True)
    token_file: str = param('', 'file holding the token (wins over token); empty = none',
                            read_only=True)
    command_rate: float = param(
        5.0, 'commands per second the page may send (a burst of as many); more get 429 and '
        'count as rejected/dashboard:flood')
    answer_timeout: float = param(
        3.0, "seconds a command waits for the task server's answer (then 504)",
        read_only=True)
    update_period: float = param(
        0.2, 'least seconds between two updates sent to a page (changes in between are '
        "coalesced) and between two reads of a robot's pose", read_only=True)
    map_cells: int = param(
        256, 'largest side (cells) of the occupancy grid sent to the page (coarser by max '
        'pooling)', read_only=True)

    def validate(self) -> None:
        check_agent_names(self.agents)
        require_positive('world_size', self.world_size)
        if not self.frame_id:
            raise ValueError('frame_id must not be empty')
        if not self.host:
            raise ValueError('host must not be empty')
        if not 0 <= self.port <= 65535:
            raise ValueError(f'port must be in [0, 65535], got {self.port}')
        for name in ('command_rate', 'answer_timeout', 'update_period'):
            require_positive(name, getattr(self, name))
        if self.map_cells < 8:
            raise ValueError(f'map_cells must be >= 8, got {self.map_cells}')
        pose_sources(self.pose_sources, len(self.agents))
