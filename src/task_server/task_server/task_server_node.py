# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The task server node: publishes the mission's tasks, costs and status, decides completion.

A thin shell over the pure core: tasks come from :mod:`mission_common.mission` (a mission file or
a seeded random mission), their progress, status and completion live on a
:class:`~task_server.task_board.TaskBoard`, messages are converted by
:mod:`mission_common.messages`, and every change is kept in :mod:`task_server.store` (SQLite) so
a restarted server resumes the mission. Time is seconds since the mission start, on the node
clock.

Topics: see docs/design.md; ``--help`` lists them. Odometry from an agent that is not in
``agents`` cannot arrive: there is one subscription per listed agent and nothing else is
subscribed.
"""

from dataclasses import dataclass, replace
import math
from pathlib import Path
import sqlite3
import sys

import numpy as np
from rclpy.exceptions import ParameterException
from rclpy.node import Node

from mission_common import messages
from mission_common.costs import CostWeights
from mission_common.input_guard import (
    diagnostic_array,
    diagnostic_status,
    InputGuard,
    RateLimiter,
)
from mission_common.mission import (
    AgentSpec,
    load_mission,
    Mission,
    MissionError,
    random_mission,
    TaskSpec,
)
from mission_common.node_main import help_text, run_node
from mission_common.node_params import (
    agent_names,
    check_agent_names,
    configure,
    guard_updates,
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
    subscribe_poses,
)
from mission_common.topics import (
    ALLOCATIONS,
    AMCL_POSE,
    DIAGNOSTICS,
    ODOM,
    TASK_ADD,
    TASK_COSTS,
    TASK_POSES,
    TASK_STATUS,
)
from task_server.store import MissionStore, StoreError, TaskRecord
from task_server.task_board import BoardChange, TaskBoard

DIAGNOSTICS_PERIOD = 1.0
PUBLISHES = (TASK_POSES, TASK_COSTS, TASK_STATUS, DIAGNOSTICS)
SUBSCRIBES = (ODOM, AMCL_POSE, ALLOCATIONS, TASK_ADD)
SUMMARY = """
Task server: publishes the tasks, the agents x tasks cost matrix and the task
status (latched), decides completion from odometry and allocations, and keeps the
mission in SQLite."""


@dataclass(frozen=True)
class TaskServerConfig:
    """Parameters of the task server node."""

    agents: tuple[str, ...] = param(
        ('robot1', 'robot2'), 'agent names (namespaces); cost matrix rows in this order',
        read_only=True)
    mission_file: str = param(
        '', 'mission YAML file (relative paths are also looked up in the package config/missions'
        '); empty = a seeded random mission', read_only=True)
    random_tasks: int = param(3, 'number of tasks of the random mission', read_only=True)
    seed: int = param(0, 'seed of the random mission', read_only=True)
    world_size: float = param(4.0, 'side of the square world (m) of the random mission',
                              read_only=True)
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

    def validate(self) -> None:
        check_agent_names(self.agents)
        if self.random_tasks < 0:
            raise ValueError(f'random_tasks must be >= 0, got {self.random_tasks}')
        if not self.frame_id:
            raise ValueError('frame_id must not be empty')
        require_positive('world_size', self.world_size)
        require_non_negative('task_radius', self.task_radius)
        for name in ('cost_rate', 'odom_timeout', 'max_message_rate', 'max_add_rate'):
            require_positive(name, getattr(self, name))
        require_non_negative('amcl_pose_timeout', self.amcl_pose_timeout)
        self.pose_timeouts()
        self.weights()

    def pose_timeouts(self) -> np.ndarray:
        """Seconds after which each agent's last pose is stale (it then earns no dwell)."""
        sources = pose_sources(self.pose_sources, len(self.agents))
        return pose_timeouts(sources, self.odom_timeout, self.amcl_pose_timeout)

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


def build_mission(config: TaskServerConfig) -> Mission:
    """Build the mission the server starts from: the mission file's or a seeded random one.

    Rows follow ``config.agents``: an agent the file describes keeps its spec (start, speed,
    capabilities, which the couplings use), any other gets a default spec. Random missions use
    ``numpy.random.default_rng(seed)`` and place the agents too, so a one-process stack can start
    its agents where the server's mission says.
    """
    names = agent_names(config.agents)
    if not config.mission_file:
        return random_mission(np.random.default_rng(config.seed), len(names),
                              config.random_tasks, world_size=config.world_size,
                              radius=config.task_radius, agent_names=list(names))
    loaded = load_mission(resolve_mission_file(config.mission_file))
    by_name = {a.name: a for a in loaded.agents}
    agents = tuple(by_name.get(name, AgentSpec(name)) for name in names)
    tasks = tuple(replace(k, radius=max(k.radius, config.task_radius)) for k in loaded.tasks)
    return Mission(agents, tasks, loaded.world_size)


class TaskServer(Node):
    """Task server node: a TaskBoard behind the task topics (``--help`` lists them)."""

    def __init__(self, **kwargs):
        super().__init__('task_server', **kwargs)
        configure(self, TaskServerConfig, self._setup)

    def _setup(self, cfg: TaskServerConfig):
        self._cfg = cfg
        self._guard = InputGuard(self.get_logger())
        self._set_limits(cfg)
        self._weights = cfg.weights()

        mission = build_mission(cfg)
        self._store = MissionStore(cfg.database)
        now = self._now()
        resumed = self._store.start_time() is not None
        self._t0 = self._store.ensure_start_time(now)
        records = self._stored_tasks(mission)
        try:
            self._board = TaskBoard(mission, records)
        except ValueError as exc:
            raise StoreError(f'{self._store.path}: {exc}') from exc
        # A task in progress when the server stopped is open until it is allocated again.
        self._persist(self._board.changed_since(records))
        self._xy = mission.agent_xy()
        self._odom_at = np.full(len(cfg.agents), -math.inf)
        self._progress_at = now
        self._last_costs = None

        self._pubs = {topic: self.create_publisher(topic.msg_type, topic.name, topic.qos)
                      for topic in PUBLISHES}
        self._sources = pose_sources(cfg.pose_sources, len(cfg.agents))
        self._timeouts = cfg.pose_timeouts()
        self._odom_topics = subscribe_poses(self, cfg.agents, self._sources, self._on_odom)
        self._alloc_sub = self.create_subscription(ALLOCATIONS.msg_type, ALLOCATIONS.name,
                                                   self._on_allocations, ALLOCATIONS.qos)
        self._add_sub = self.create_subscription(TASK_ADD.msg_type, TASK_ADD.name, self._on_add,
                                                 TASK_ADD.qos)
        self._cost_timer = self.create_timer(1.0 / cfg.cost_rate, self._on_cost_timer)
        self._diag_timer = self.create_timer(DIAGNOSTICS_PERIOD, self._publish_diagnostics)
        guard_updates(self, TaskServerConfig, self._on_config)

        counts = self._board.counts()
        self.get_logger().info(
            f'{counts["tasks"]} tasks ({counts["done"]} done) for agents '
            f'{list(self._board.agent_names)}, database {self._store.path}'
            + (f', resumed mission started {now - self._t0:.1f} s ago' if resumed else ''))
        self._publish_poses()
        self._publish_status()
        self._publish_costs(force=True)

    def _stored_tasks(self, mission: Mission) -> list[TaskRecord]:
        """Store the mission's tasks unless stored; return the stored ones (they win)."""
        self._store.add_tasks(enumerate(mission.tasks), 'mission')
        records = self._store.tasks()
        for r, task in zip(records, mission.tasks):
            if r.spec != task:
                self.get_logger().warning(
                    f'database {self._store.path} keeps its stored task {r.index} '
                    f'({r.spec.name}), which differs from the mission')
                break
        return records

    # -- state -----------------------------------------------------------------------------

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    @property
    def mission_time(self) -> float:
        """Seconds since the mission start."""
        return self._now() - self._t0

    @property
    def rejected(self) -> dict:
        """Rejected inputs so far, by ``topic:reason`` (as in ``/diagnostics``)."""
        return dict(self._guard.rejected)

    @property
    def task_status(self) -> np.ndarray:
        """The last published status, per task."""
        return self._board.status.copy()

    @property
    def board(self) -> TaskBoard:
        """The task board (to read: only the node changes it)."""
        return self._board

    def costs(self) -> np.ndarray:
        """Compute the current cost matrix, agents x tasks."""
        return self._board.costs(self._xy, self.mission_time, self._weights)

    def destroy_node(self):
        result = super().destroy_node()
        store = getattr(self, '_store', None)
        if store is not None:
            store.close()
        return result

    def _persist(self, indices) -> None:
        records = self._board.records(indices)
        if not records:
            return
        try:
            self._store.update_progress(records)
        except sqlite3.Error as exc:
            self._db_failure(exc)

    def _db_failure(self, exc):
        # Keep serving the mission from memory; a throttled log line and a diagnostics counter.
        self._guard.reject('database', 'write_failed', str(exc))

    def _advance(self, now: float) -> BoardChange:
        """Credit dwell / completion for the interval since the last update (last allocation)."""
        dt = min(max(now - self._progress_at, 0.0), self._cfg.odom_timeout)
        self._progress_at = now
        # An agent without recent odometry may be anywhere: it earns no dwell.
        fresh = (now - self._odom_at) <= self._timeouts
        working = np.where(fresh, self._board.allocation, -1)
        return self._board.advance(now - self._t0, dt, self._xy, working)

    def _apply(self, change: BoardChange) -> None:
        """Log completions, persist the changed tasks, republish status and costs on change."""
        for done in change.completed:
            self.get_logger().info(f'task {done.index} ({self._board.tasks[done.index].name}) '
                                   f'done by {done.agent} at t={done.at:.2f} s')
        self._persist(change.changed)
        if change.status_changed:
            self._publish_status()
            self._publish_costs(force=True)

    # -- publishing ------------------------------------------------------------------------

    def _stamp(self):
        return self.get_clock().now().to_msg()

    def _publish_poses(self):
        self._pubs[TASK_POSES].publish(messages.pose_array_msg(
            self._board.arrays.xy, self._cfg.frame_id, self._stamp()))

    def _publish_status(self):
        self._pubs[TASK_STATUS].publish(messages.status_msg(self._board.status))

    def _publish_costs(self, force=False):
        costs = self.costs().astype(np.float32)
        if not force and self._last_costs is not None and np.array_equal(costs,
                                                                         self._last_costs):
            return
        self._last_costs = costs
        self._pubs[TASK_COSTS].publish(messages.cost_matrix_msg(costs))

    def _on_cost_timer(self):
        self._publish_costs()

    def _publish_diagnostics(self):
        now = self._now()
        counts = self._board.counts()
        stale = [name for name, at, timeout in zip(self._board.agent_names, self._odom_at,
                                                   self._timeouts) if now - at > timeout]
        values = {
            **counts,
            'mission_time': f'{now - self._t0:.2f}',
            'allocation': ' '.join(str(int(a)) for a in self._board.allocation),
            'agents_without_odom': ' '.join(stale),
            'database': self._store.path,
        }
        status = diagnostic_status(
            f'{self.get_name()}: tasks', self.get_fully_qualified_name(), values,
            message=f'{counts["done"]}/{counts["tasks"]} tasks done')
        self._pubs[DIAGNOSTICS].publish(
            diagnostic_array(self._stamp(), self._guard.annotate(status)))

    # -- subscriptions ---------------------------------------------------------------------

    def _on_odom(self, i: int, msg):
        topic = self._odom_topics[i]
        if not self._guard.admit(topic, self._msg_limiter):
            return
        xy = self._guard.check(topic, self._sources[i].convert, msg, self._cfg.frame_id)
        if xy is None:
            return
        now = self._now()
        # Credit the interval up to now at the previous positions, then move the agent.
        self._apply(self._advance(now))
        self._xy[i] = xy
        self._odom_at[i] = now
        self._apply(self._advance(now))

    def _on_allocations(self, msg):
        if not self._guard.admit(ALLOCATIONS.name, self._msg_limiter):
            return
        alloc = self._guard.check(ALLOCATIONS.name, messages.allocation_from_msg, msg,
                                  len(self._board.agent_names), len(self._board))
        if alloc is None:
            return
        # The interval so far counts for the old allocation; an agent already at its new task
        # may complete it at once (no dwell left to do).
        self._apply(self._advance(self._now()))
        change = self._board.set_allocation(alloc)
        self._apply(change.merged(self._advance(self._progress_at)))

    def _on_add(self, msg):
        if not self._guard.admit(TASK_ADD.name, self._add_limiter):
            return
        xy = self._guard.check(TASK_ADD.name, messages.xy_from_pose_stamped, msg,
                               self._cfg.frame_id)
        if xy is None:
            return
        j = len(self._board)
        task = TaskSpec(f'task{j}', float(xy[0]), float(xy[1]), radius=self._cfg.task_radius)
        try:
            self._store.add_tasks([(j, task)], 'added')
        except sqlite3.Error as exc:
            self._db_failure(exc)
        self._board.add(task, 'added')
        self.get_logger().info(f'task {j} added at ({xy[0]:.2f}, {xy[1]:.2f})')
        self._publish_poses()
        self._publish_status()
        self._publish_costs(force=True)

    def _set_limits(self, config: TaskServerConfig, old=None):
        """Build the flood limiters whose rate is new (all of them at startup)."""
        if old is None or config.max_message_rate != old.max_message_rate:
            self._msg_limiter = RateLimiter(config.max_message_rate, config.max_message_rate)
        if old is None or config.max_add_rate != old.max_add_rate:
            self._add_limiter = RateLimiter(config.max_add_rate, config.max_add_rate)

    def _on_config(self, config: TaskServerConfig):
        old, self._cfg = self._cfg, config
        self._set_limits(config, old)
        self._weights = config.weights()
        self._timeouts = config.pose_timeouts()
        if config.cost_rate != old.cost_rate:
            self.destroy_timer(self._cost_timer)
            self._cost_timer = self.create_timer(1.0 / config.cost_rate, self._on_cost_timer)
        self._publish_costs()


def describe(prog: str) -> str:
    """Return the ``--help`` text of the task server."""
    return help_text(prog, SUMMARY, TaskServerConfig, publishes=PUBLISHES, subscribes=SUBSCRIBES)


def main(args=None):
    return run_node('task_server', TaskServer, describe,
                    (MissionError, StoreError, ParameterException, ValueError), args)


if __name__ == '__main__':
    sys.exit(main())
