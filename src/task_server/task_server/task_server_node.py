# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The task server node: publishes the mission's tasks, costs and status, decides completion.

A thin shell over the pure core: tasks come from :mod:`mission_common.mission` (a mission file or
a seeded random mission), their progress, status and completion live on a
:class:`~task_server.task_board.TaskBoard`, messages are converted by
:mod:`mission_common.messages`, and every change is kept in :mod:`task_server.store` (SQLite) so
a restarted server resumes the mission. Time is seconds since the mission start, on the node
clock; the start (stored, so a restart keeps it) and the tasks' time windows are published on
the latched ``tasks/windows`` (:mod:`mission_common.task_windows`).

Topics: see docs/design.md; ``--help`` lists them. Odometry from an agent that is not in
``agents`` cannot arrive: there is one subscription per listed agent and nothing else is
subscribed. A ``tasks/add`` outside the world or beyond ``max_tasks`` is rejected
(:meth:`TaskBoard.refusal`); tasks nobody can do are reported at start; a second publisher on
``allocations`` turns ``/diagnostics`` ERROR; the database is the server's alone
(:class:`~task_server.store.MissionStore` with a holder).

Operator commands (:mod:`task_server.operator_topics`) are validated by the board against the
current status; an accepted one is applied, appended to the mission log and replayed after a
restart; every one is reported on the latched ``operator/state``. The log is compacted to the
commands that still stand (:func:`~mission_common.operator_state.essential_commands`) at start
and whenever it has grown past twice that plus :data:`LOG_SLACK`.
"""

import math
import sqlite3
import sys
import time

from diagnostic_msgs.msg import DiagnosticStatus
import numpy as np
from rclpy.exceptions import ParameterException
from rclpy.node import Node

from mission_common import messages
from mission_common.graph_watch import endpoints, node_list, PublisherWatch, WatchReport
from mission_common.input_guard import (
    diagnostic_array,
    diagnostic_status,
    InputGuard,
    RateLimiter,
)
from mission_common.map_source import MapSource
from mission_common.maps import MapError
from mission_common.mission import Mission, MissionError, TaskSpec
from mission_common.node_main import help_text, run_node
from mission_common.node_params import configure, guard_updates
from mission_common.operator_state import Command, essential_commands
from mission_common.pose_sources import pose_sources, subscribe_poses
from mission_common.task_windows import windows_msg
from mission_common.topics import (
    ALLOCATIONS,
    AMCL_POSE,
    DIAGNOSTICS,
    MAP,
    ODOM,
    OPERATOR_STATE,
    TASK_ADD,
    TASK_COSTS,
    TASK_NAMES,
    TASK_POSES,
    TASK_STATUS,
    TASK_WINDOWS,
)
from task_server.operator_topics import COMMAND_TOPICS, OperatorTopics
from task_server.store import MissionStore, StoreError, TaskRecord
from task_server.task_board import BoardChange, TaskBoard
from task_server.task_server_params import (  # noqa: F401 (build_mission: used by the runner)
    build_mission,
    resolve_mission_file,
    TaskServerConfig,
)

DIAGNOSTICS_PERIOD = 1.0
#: The operator log is compacted when it holds this many commands more than twice the ones
#: that stood at the last compaction (bounded by the state's size, linear time overall).
LOG_SLACK = 64
PUBLISHES = (TASK_POSES, TASK_NAMES, TASK_COSTS, TASK_STATUS, TASK_WINDOWS, OPERATOR_STATE,
             DIAGNOSTICS)
#: The publishers the node makes itself (operator/state is OperatorTopics').
OWN_PUBLISHES = tuple(topic for topic in PUBLISHES if topic is not OPERATOR_STATE)
SUBSCRIBES = (ODOM, AMCL_POSE, ALLOCATIONS, TASK_ADD, MAP,
              *(topic for topic, _ in COMMAND_TOPICS))
SUMMARY = """
Task server: publishes the tasks, the agents x tasks cost matrix and the task
status (latched), decides completion from odometry and allocations, applies the
operator's commands (cancel, assign, forbid, allow, priority) and keeps the
mission in SQLite."""


class TaskServer(Node):
    """Task server node: a TaskBoard behind the task topics (``--help`` lists them)."""

    def __init__(self, **kwargs):
        super().__init__('task_server', **kwargs)
        configure(self, TaskServerConfig, self._setup)

    def _setup(self, cfg: TaskServerConfig):
        self._fleet = cfg.fleet_spec()
        cfg = cfg.with_fleet(self._fleet)
        self._cfg = cfg
        self._guard = InputGuard(self.get_logger())
        self._set_limits(cfg)
        self._weights = cfg.weights()

        self._board = None
        # With map_file the map is published (latched) here, else it is read from `map`.
        self._map = MapSource(self, self._guard, cfg.map_settings(), self._on_map, publish=True)
        mission = build_mission(cfg, self._fleet, self._map.paths if self._map.on_map else None)
        # Exclusive: a second task server on this database refuses to start (StoreError).
        self._store = MissionStore(cfg.database, holder=self.get_fully_qualified_name())
        if self._store.was_empty:
            self.get_logger().warning(
                f'database {self._store.path} was an empty file: starting a fresh mission in it')
        now = self._now()
        resumed = self._store.start_time() is not None
        self._t0 = self._store.ensure_start_time(now)
        records = self._stored_tasks(mission)
        try:
            self._board = TaskBoard(mission, records)
        except ValueError as exc:
            raise StoreError(f'{self._store.path}: {exc}') from exc
        commands = self._store.commands()
        for at, cmd, reason in self._board.replay(commands):
            self.get_logger().warning(f'stored operator command {cmd.to_dict()} (t={at:.2f} s) '
                                      f'no longer applies: {reason}')
        # The operator log as stored, compacted to what still stands (the state is what
        # matters; a long log would make every start slow).
        self._log = list(commands)
        self._compact_log()
        # A task in progress when the server stopped is open until it is allocated again.
        self._persist(self._board.changed_since(records))
        self._xy = mission.agent_xy()
        if self._map.on_map:
            self._board.set_paths(self._map.paths, self._map.grid.bounds)
        self._report_unreachable(self._board.update_reachability(self._xy))
        self._odom_at = np.full(len(cfg.agents), -math.inf)
        self._progress_at = now
        self._last_costs = None
        # Infeasible tasks keep the mission from completing: say so once, and in /diagnostics.
        self._problems = self._board.problems()
        for problem in self._problems:
            self.get_logger().warning(f'{problem}: the mission cannot complete as it is'
                                      if problem.reason != 'unknown_agent' else str(problem))

        self._pubs = {topic: self.create_publisher(topic.msg_type, topic.name, topic.qos)
                      for topic in OWN_PUBLISHES}
        self._sources = pose_sources(cfg.pose_sources, len(cfg.agents))
        self._timeouts = cfg.pose_timeouts()
        self._odom_topics = subscribe_poses(self, cfg.agents, self._sources, self._on_odom)
        self._alloc_sub = self.create_subscription(ALLOCATIONS.msg_type, ALLOCATIONS.name,
                                                   self._on_allocations, ALLOCATIONS.qos)
        self._add_sub = self.create_subscription(TASK_ADD.msg_type, TASK_ADD.name, self._on_add,
                                                 TASK_ADD.qos)
        self._operator = OperatorTopics(self, self._guard, lambda: self._command_limiter,
                                        self._on_command, lambda: self._board.operator,
                                        self._board.agent_names)
        # Only the planner may publish allocations: another publisher is an ERROR.
        self._alloc_watch = PublisherWatch(self._alloc_sub.topic_name, allowed=1)
        self._cost_timer = self.create_timer(1.0 / cfg.cost_rate, self._on_cost_timer)
        self._diag_timer = self.create_timer(DIAGNOSTICS_PERIOD, self._publish_diagnostics)
        guard_updates(self, TaskServerConfig, self._on_config)

        counts = self._board.counts()
        self.get_logger().info(
            f'{counts["tasks"]} tasks ({counts["done"]} done) for agents '
            f'{list(self._board.agent_names)}, database {self._store.path}'
            + (f', resumed mission started {now - self._t0:.1f} s ago' if resumed else '')
            + (f' with {len(commands)} operator commands' if commands else ''))
        self._publish_poses()
        self._publish_windows()
        self._publish_status()
        self._publish_costs(force=True)
        self._operator.publish()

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
    def config(self) -> TaskServerConfig:
        """The parameters in force (with the fleet's agents and pose sources)."""
        return self._cfg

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
    def map_grid(self):
        """The map the server uses (:class:`mission_common.maps.GridMap`), None without one."""
        return self._map.grid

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

    def _on_map(self, grid, paths) -> None:
        if self._board is None:
            return      # the map of map_file, before the board: set up with it
        self._board.set_paths(paths, grid.bounds)
        self._problems = self._board.problems()
        self.get_logger().info(f'map {grid.width} x {grid.height} at {grid.resolution:g} m, '
                               f'world {self._board.mission.bounds.describe()}')
        self._report_unreachable(self._board.update_reachability(self._xy))
        self._publish_costs(force=True)

    def _report_unreachable(self, indices) -> None:
        for j in indices:
            task = self._board.tasks[j]
            self.get_logger().warning(
                f'task {j} ({task.name}) at ({task.x:.2f}, {task.y:.2f}) is unreachable on the '
                'map: left out of completion until a path opens')

    def _persist(self, indices) -> None:
        records = self._board.records(indices)
        if not records:
            return
        try:
            self._store.update_progress(records)
        except sqlite3.Error as exc:
            self._db_failure(exc)

    def _compact_log(self) -> None:
        """Keep only the stored commands that still stand; compact again at twice as many."""
        essential = essential_commands(self._log, self._board.operator)
        if len(essential) < len(self._log):
            try:
                self._store.replace_commands(essential)
            except sqlite3.Error as exc:
                self._db_failure(exc)
            else:
                self._log = essential
        self._compact_at = 2 * len(self._log) + LOG_SLACK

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
        if change.operator_changed:
            self._operator.publish()    # a pin released: its task is finished

    # -- publishing ------------------------------------------------------------------------

    def _stamp(self):
        return self.get_clock().now().to_msg()

    def _publish_poses(self):
        arrays = self._board.arrays
        self._pubs[TASK_POSES].publish(messages.pose_array_msg(
            arrays.xy, self._cfg.frame_id, self._stamp(), yaw=arrays.yaw))
        # The names go with the poses (same index): the operator's CLI and dashboard use them.
        self._pubs[TASK_NAMES].publish(messages.task_names_msg(self._board.task_names))

    def _publish_windows(self):
        # The deadlines the planner warns about, in mission time from the stored start.
        arrays = self._board.arrays
        self._pubs[TASK_WINDOWS].publish(windows_msg(self._t0, arrays.window_open,
                                                     arrays.window_close))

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
        self._report_unreachable(self._board.update_reachability(self._xy))
        self._publish_costs()

    def _publish_diagnostics(self):
        now = self._now()
        counts = self._board.counts()
        operator = self._board.operator
        unreachable = self._board.unreachable
        stale = [name for name, at, timeout in zip(self._board.agent_names, self._odom_at,
                                                   self._timeouts) if now - at > timeout]
        values = {
            **counts,
            'mission_time': f'{now - self._t0:.2f}',
            'allocation': ' '.join(str(int(a)) for a in self._board.allocation),
            'agents_without_odom': ' '.join(stale),
            'database': self._store.path,
            'infeasible_tasks': ' '.join(f'{p.index}:{p.reason}' for p in self._problems),
            'unreachable_tasks': ' '.join(str(j) for j in np.flatnonzero(unreachable)),
            'map': (f'{self._map.grid.width}x{self._map.grid.height}@{self._map.grid.resolution:g}'
                    if self._map.on_map else 'none'),
            'operator_commands': str(self._operator.seq),
            'operator_log': str(len(self._log)),
            'operator_floods': str(self._operator.floods),
            'pins': ' '.join(f'{i}:{j}' for i, j in sorted(operator.pins.items())),
            'forbidden': ' '.join(f'{i}:{j}' for i, j in sorted(operator.forbidden)),
        }
        watch = self._watch_allocations()
        values['allocations_publishers'] = node_list(self._alloc_watch.publishers)
        status = diagnostic_status(
            f'{self.get_name()}: tasks', self.get_fully_qualified_name(), values,
            message=f'{counts["done"]}/{counts["tasks"]} tasks done'
            + (f', {counts["cancelled"]} cancelled' if counts['cancelled'] else ''))
        if self._problems:
            status.level = DiagnosticStatus.WARN
            status.message += f'; {len(self._problems)} task problems (infeasible_tasks)'
        if unreachable.any():
            status.level = max(status.level, DiagnosticStatus.WARN)
            status.message += f'; {int(unreachable.sum())} tasks unreachable (unreachable_tasks)'
        if not watch.ok:
            status.level = DiagnosticStatus.ERROR
            status.message = f'{watch.message}; {status.message}'
        self._pubs[DIAGNOSTICS].publish(
            diagnostic_array(self._stamp(), self._guard.annotate(status)))

    def _watch_allocations(self) -> WatchReport:
        """Look at the publishers of ``allocations`` (1 Hz, with the diagnostics); log changes."""
        infos = self.get_publishers_info_by_topic(self._alloc_watch.topic)
        report = self._alloc_watch.update(endpoints(infos), time.monotonic())
        if report.log and report.ok:
            self.get_logger().info(report.log)
        elif report.log:
            self.get_logger().error(report.log)
        return report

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
        yaw = messages.heading_from_pose_stamped(msg)   # RViz's goal tool gives one
        task = TaskSpec(f'task{j}', float(xy[0]), float(xy[1]), radius=self._cfg.task_radius,
                        yaw=None if math.isnan(yaw) else yaw)
        # Outside the world (within the radius), over max_tasks, in an obstacle, unreachable.
        refusal = self._board.refusal(task, self._cfg.max_tasks, self._xy)
        if refusal is not None:
            self._guard.reject(TASK_ADD.name, *refusal)
            return
        try:
            self._store.add_tasks([(j, task)], 'added')
        except sqlite3.Error as exc:
            self._db_failure(exc)
        self._board.add(task, 'added')
        self.get_logger().info(f'task {j} added at ({xy[0]:.2f}, {xy[1]:.2f})')
        self._publish_poses()
        self._publish_windows()
        self._publish_status()
        self._publish_costs(force=True)

    def _on_command(self, topic, cmd: Command):
        """Validate and apply an operator command; return ``(reason, detail)`` if rejected."""
        now = self._now()
        # The interval so far counts under the old commands (a task cancelled now earns no more).
        self._apply(self._advance(now))
        refusal, change = self._board.command(cmd)
        if refusal is not None:
            return refusal
        try:
            self._store.append_command(now - self._t0, cmd,
                                       self._board.records(change.changed))
        except sqlite3.Error as exc:
            self._db_failure(exc)
        else:
            self._log.append((now - self._t0, cmd))
            if len(self._log) >= self._compact_at:
                self._compact_log()
        self.get_logger().info(f'operator command on {topic.name} applied: {cmd.to_dict()}')
        if change.status_changed:
            self._publish_status()
        self._publish_costs(force=True)
        return None

    def _set_limits(self, config: TaskServerConfig, old=None):
        """Build the flood limiters whose rate is new (all of them at startup)."""
        if old is None or config.max_message_rate != old.max_message_rate:
            self._msg_limiter = RateLimiter(config.max_message_rate, config.max_message_rate)
        if old is None or config.max_add_rate != old.max_add_rate:
            self._add_limiter = RateLimiter(config.max_add_rate, config.max_add_rate)
        if old is None or config.max_command_rate != old.max_command_rate:
            self._command_limiter = RateLimiter(config.max_command_rate, config.max_command_rate)

    def _on_config(self, config: TaskServerConfig):
        config = config.with_fleet(self._fleet)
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


def main(args=None, stop=None):
    """Run the task server (``stop``: the entry point's StopSignals, see node_main)."""
    return run_node('task_server', TaskServer, describe,
                    (MissionError, MapError, StoreError, ParameterException, ValueError), args,
                    stop=stop)


if __name__ == '__main__':
    sys.exit(main())
