"""The task server node: publishes the mission's tasks, costs and status, decides completion.

A thin shell over the pure core: tasks come from :mod:`mission_common.mission` (a mission file or
a seeded random mission), costs from :func:`mission_common.costs.cost_matrix`, completion (radius,
dwell, time windows) from :func:`mission_common.progress.update_progress`, messages from
:mod:`mission_common.messages`, and the mission is kept in :mod:`task_server.store` (SQLite) so a
restarted server resumes it. Time is seconds since the mission start, on the node clock.

Topics (relative names, see docs/design.md):

- publishes ``tasks/poses`` (PoseArray), ``tasks/costs`` (Float32MultiArray, dims ``agents``,
  ``tasks``), ``tasks/status`` (UInt8MultiArray), all latched, republished on every change;
  ``/diagnostics`` (DiagnosticArray) at 1 Hz.
- subscribes ``<agent>/odom`` (Odometry) for every name in ``agents``, ``allocations``
  (Int32MultiArray, latched) and ``tasks/add`` (PoseStamped, e.g. RViz's goal tool).

Odometry from an agent that is not in ``agents`` cannot arrive: there is one subscription per
listed agent and nothing else is subscribed.
"""

from dataclasses import dataclass, replace
import math
from pathlib import Path
import sqlite3
import sys

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseArray, PoseStamped
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from std_msgs.msg import Float32MultiArray, Int32MultiArray, UInt8MultiArray

from mission_common import messages, qos
from mission_common.costs import cost_matrix, CostWeights, coupling_costs
from mission_common.input_guard import diagnostic_status, InputGuard, RateLimiter
from mission_common.mission import (
    AgentSpec,
    load_mission,
    Mission,
    MissionError,
    random_mission,
    TaskSpec,
)
from mission_common.node_main import run_node, setup_or_destroy
from mission_common.node_params import (
    check_agent_names,
    declare_config,
    guard_updates,
    param,
    read_config,
    require_non_negative,
    require_positive,
    usage_lines,
)
from mission_common.progress import task_status, update_progress
from task_server.store import MissionStore, StoreError, TaskRecord

DIAGNOSTICS_PERIOD = 1.0

TOPICS = """topics (relative names):
  publishes  tasks/poses   geometry_msgs/PoseArray          latched, task index = array index
  publishes  tasks/costs   std_msgs/Float32MultiArray       latched, agents x tasks, row-major
  publishes  tasks/status  std_msgs/UInt8MultiArray         latched, 0 open, 1 in progress, 2 done
  publishes  /diagnostics  diagnostic_msgs/DiagnosticArray  1 Hz: task counts, rejected inputs
  subscribes <agent>/odom  nav_msgs/Odometry                sensor QoS, one per name in agents
  subscribes allocations   std_msgs/Int32MultiArray         latched, task per agent, -1 = none
  subscribes tasks/add     geometry_msgs/PoseStamped        appends a task (RViz goal tool)"""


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
        self.weights()

    def weights(self) -> CostWeights:
        return CostWeights(wait=self.wait_weight, lateness=self.lateness_weight,
                           dwell=self.dwell_weight)


def resolve_mission_file(path: str) -> Path:
    """``path`` as given if it exists, else the same name in the package's config/missions."""
    given = Path(path).expanduser()
    if given.is_absolute() or given.exists():
        return given
    candidates = []
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.append(Path(get_package_share_directory('task_server')) / 'config'
                          / 'missions')
    except Exception:  # not installed (source tree) or no ament index
        pass
    candidates.append(Path(__file__).resolve().parents[1] / 'config' / 'missions')
    for folder in candidates:
        if (folder / given).exists():
            return folder / given
    return given


def build_mission(config: TaskServerConfig) -> Mission:
    """Build the mission the server starts from: the mission file's or a seeded random one.

    Rows follow ``config.agents``: an agent the file describes keeps its spec (start, speed,
    capabilities, which the couplings use), any other gets a default spec. Random missions use
    ``numpy.random.default_rng(seed)`` and place the agents too, so a one-process stack can start
    its agents where the server's mission says.
    """
    if not config.mission_file:
        return random_mission(np.random.default_rng(config.seed), len(config.agents),
                              config.random_tasks, world_size=config.world_size,
                              radius=config.task_radius,
                              agent_names=[a.strip('/') for a in config.agents])
    loaded = load_mission(resolve_mission_file(config.mission_file))
    by_name = {a.name: a for a in loaded.agents}
    agents = tuple(by_name.get(name.strip('/'), AgentSpec(name.strip('/')))
                   for name in config.agents)
    tasks = tuple(replace(k, radius=max(k.radius, config.task_radius)) for k in loaded.tasks)
    return Mission(agents, tasks, loaded.world_size)


class TaskServer(Node):
    """Task server node (see the module docstring for its topics)."""

    def __init__(self, **kwargs):
        super().__init__('task_server', **kwargs)
        setup_or_destroy(self, self._setup)

    def _setup(self):
        declare_config(self, TaskServerConfig)
        self._cfg = read_config(self, TaskServerConfig)
        cfg = self._cfg
        self._guard = InputGuard(self.get_logger())
        self._msg_limiter = RateLimiter(cfg.max_message_rate, cfg.max_message_rate)
        self._add_limiter = RateLimiter(cfg.max_add_rate, cfg.max_add_rate)
        self._weights = cfg.weights()
        self._agent_names = tuple(a.strip('/') for a in cfg.agents)

        mission = build_mission(cfg)
        self._store = MissionStore(cfg.database)
        now = self._now()
        resumed = self._store.start_time() is not None
        self._t0 = self._store.ensure_start_time(now)
        self._store.add_tasks(enumerate(mission.tasks), 'mission')
        records = self._store.tasks()
        if [r.index for r in records] != list(range(len(records))):
            raise StoreError(f'{self._store.path}: task indices are not 0..m-1')
        for r, task in zip(records, mission.tasks):
            if r.spec != task:
                self.get_logger().warning(
                    f'database {self._store.path} keeps its stored task {r.index} '
                    f'({r.spec.name}), which differs from the mission')
                break
        self._mission = mission.with_tasks(r.spec for r in records)
        self._records_source = [r.source for r in records]
        self._tasks_changed()
        m = len(records)
        self._done = np.array([r.done for r in records], dtype=bool).reshape(m)
        self._dwell = np.array([r.dwell_done for r in records], dtype=float).reshape(m)
        self._completed_at = np.array(
            [math.nan if r.completed_at is None else r.completed_at for r in records],
            dtype=float).reshape(m)
        self._completed_by = [r.completed_by for r in records]
        n = len(self._agent_names)
        self._xy = self._mission.agent_xy()
        self._odom_at = np.full(n, -math.inf)
        self._alloc = np.full(n, -1, dtype=np.int64)
        self._progress_at = now
        self._status = task_status(self._done, self._alloc, self._dwell, m)
        self._last_costs = None
        # A task in progress when the server stopped is open until it is allocated again.
        self._persist([r.index for r in records if r.status != self._status[r.index]])

        self._pub_poses = self.create_publisher(PoseArray, 'tasks/poses', qos.LATCHED)
        self._pub_costs = self.create_publisher(Float32MultiArray, 'tasks/costs', qos.LATCHED)
        self._pub_status = self.create_publisher(UInt8MultiArray, 'tasks/status', qos.LATCHED)
        self._pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', qos.RELIABLE)
        self._odom_topics = [f'{name.rstrip("/")}/odom' for name in cfg.agents]
        self._odom_subs = [
            self.create_subscription(Odometry, topic,
                                     lambda msg, i=i: self._on_odom(i, msg), qos.SENSOR)
            for i, topic in enumerate(self._odom_topics)]
        self._alloc_sub = self.create_subscription(Int32MultiArray, 'allocations',
                                                   self._on_allocations, qos.LATCHED)
        self._add_sub = self.create_subscription(PoseStamped, 'tasks/add', self._on_add,
                                                 qos.RELIABLE)
        self._cost_timer = self.create_timer(1.0 / cfg.cost_rate, self._on_cost_timer)
        self._diag_timer = self.create_timer(DIAGNOSTICS_PERIOD, self._publish_diagnostics)
        guard_updates(self, TaskServerConfig, self._on_config)

        self.get_logger().info(
            f'{m} tasks ({int(self._done.sum())} done) for agents {list(self._agent_names)}, '
            f'database {self._store.path}'
            + (f', resumed mission started {now - self._t0:.1f} s ago' if resumed else ''))
        self._publish_poses()
        self._publish_status()
        self._publish_costs(force=True)

    # -- state helpers ---------------------------------------------------------------------

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _tasks_changed(self):
        self._arrays = self._mission.task_arrays()
        self._coupling = coupling_costs(self._mission)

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
        return self._status.copy()

    def destroy_node(self):
        result = super().destroy_node()
        store = getattr(self, '_store', None)
        if store is not None:
            store.close()
        return result

    def _persist(self, indices):
        records = [TaskRecord(int(j), self._mission.tasks[j], status=int(self._status[j]),
                              done=bool(self._done[j]), dwell_done=float(self._dwell[j]),
                              completed_at=float(self._completed_at[j]),
                              completed_by=self._completed_by[j]) for j in indices]
        if not records:
            return
        try:
            self._store.update_progress(records)
        except sqlite3.Error as exc:
            self._db_failure(exc)

    def _db_failure(self, exc):
        # Keep serving the mission from memory; a throttled log line and a diagnostics counter.
        self._guard.reject('database', 'write_failed', str(exc))

    def _advance(self, now: float):
        """Credit dwell / completion for the interval since the last update (last allocation)."""
        m = len(self._mission.tasks)
        dt = min(max(now - self._progress_at, 0.0), self._cfg.odom_timeout)
        self._progress_at = now
        fresh = (now - self._odom_at) <= self._cfg.odom_timeout
        alloc = np.where(fresh, self._alloc, -1)
        if m == 0 or not (alloc >= 0).any():
            return
        t = now - self._t0
        done, dwell, by = update_progress(self._xy, alloc, self._arrays.xy, self._arrays,
                                          self._done, self._dwell, t, dt)
        changed = (done != self._done) | (dwell != self._dwell)
        if not changed.any():
            return
        for j in np.flatnonzero(done & ~self._done):
            self._completed_at[j] = t
            self._completed_by[j] = self._agent_names[by[j]]
            self.get_logger().info(f'task {j} ({self._mission.tasks[j].name}) done by '
                                   f'{self._completed_by[j]} at t={t:.2f} s')
        self._done, self._dwell = done, dwell
        self._refresh_status(changed)

    def _refresh_status(self, changed=None):
        """Recompute the status; persist changed tasks; republish status and costs on change."""
        m = len(self._mission.tasks)
        status = task_status(self._done, self._alloc, self._dwell, m)
        status_changed = status != self._status
        self._status = status
        rows = status_changed if changed is None else (changed | status_changed)
        self._persist(np.flatnonzero(rows))
        if status_changed.any():
            self._publish_status()
            self._publish_costs(force=True)

    # -- publishing ------------------------------------------------------------------------

    def _publish_poses(self):
        self._pub_poses.publish(messages.pose_array_msg(
            self._arrays.xy, self._cfg.frame_id, self.get_clock().now().to_msg()))

    def _publish_status(self):
        self._pub_status.publish(messages.status_msg(self._status))

    def costs(self) -> np.ndarray:
        """Compute the current cost matrix, agents x tasks."""
        return cost_matrix(self._xy, self._arrays, self._done, t=self.mission_time,
                           dwell_done=self._dwell, coupling=self._coupling,
                           weights=self._weights)

    def _publish_costs(self, force=False):
        costs = self.costs().astype(np.float32)
        if not force and self._last_costs is not None and np.array_equal(costs,
                                                                         self._last_costs):
            return
        self._last_costs = costs
        self._pub_costs.publish(messages.cost_matrix_msg(costs))

    def _on_cost_timer(self):
        self._publish_costs()

    def _publish_diagnostics(self):
        now = self._now()
        m = len(self._mission.tasks)
        counts = np.bincount(self._status, minlength=3) if m else np.zeros(3, dtype=int)
        stale = [name for name, at in zip(self._agent_names, self._odom_at)
                 if now - at > self._cfg.odom_timeout]
        values = {
            'tasks': m, 'open': int(counts[0]), 'in_progress': int(counts[1]),
            'done': int(counts[2]),
            'tasks_added': sum(s == 'added' for s in self._records_source),
            'mission_time': f'{now - self._t0:.2f}',
            'allocation': ' '.join(str(int(a)) for a in self._alloc),
            'agents_without_odom': ' '.join(stale),
            'database': self._store.path,
        }
        status = diagnostic_status(
            f'{self.get_name()}: tasks', self.get_fully_qualified_name(), values,
            message=f'{int(counts[2])}/{m} tasks done')
        status.values += self._guard.key_values()
        if self._guard.total:
            status.level = DiagnosticStatus.WARN
            status.message += f', {self._guard.total} inputs rejected'
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.status = [status]
        self._pub_diag.publish(msg)

    # -- subscriptions ---------------------------------------------------------------------

    def _flooded(self, limiter, topic) -> bool:
        if limiter.allow(topic):
            return False
        self._guard.reject(topic, 'flood')
        return True

    def _on_odom(self, i: int, msg: Odometry):
        topic = self._odom_topics[i]
        if self._flooded(self._msg_limiter, topic):
            return
        xy = self._guard.check(topic, messages.xy_from_odometry, msg, self._cfg.frame_id)
        if xy is None:
            return
        now = self._now()
        # Credit the interval up to now at the previous positions, then move the agent.
        self._advance(now)
        self._xy[i] = xy
        self._odom_at[i] = now
        self._advance(now)

    def _on_allocations(self, msg: Int32MultiArray):
        if self._flooded(self._msg_limiter, 'allocations'):
            return
        alloc = self._guard.check('allocations', messages.allocation_from_msg, msg,
                                  len(self._agent_names), len(self._mission.tasks))
        if alloc is None:
            return
        self._advance(self._now())
        self._alloc = alloc
        self._advance(self._progress_at)
        self._refresh_status()

    def _on_add(self, msg: PoseStamped):
        if self._flooded(self._add_limiter, 'tasks/add'):
            return
        xy = self._guard.check('tasks/add', messages.xy_from_pose_stamped, msg,
                               self._cfg.frame_id)
        if xy is None:
            return
        j = len(self._mission.tasks)
        task = TaskSpec(f'task{j}', float(xy[0]), float(xy[1]), radius=self._cfg.task_radius)
        try:
            self._store.add_tasks([(j, task)], 'added')
        except sqlite3.Error as exc:
            self._db_failure(exc)
        self._mission = self._mission.with_tasks(self._mission.tasks + (task,))
        self._records_source.append('added')
        self._tasks_changed()
        self._done = np.append(self._done, False)
        self._dwell = np.append(self._dwell, 0.0)
        self._completed_at = np.append(self._completed_at, math.nan)
        self._completed_by.append('')
        self._status = np.append(self._status, np.uint8(0)).astype(np.uint8)
        self.get_logger().info(f'task {j} added at ({xy[0]:.2f}, {xy[1]:.2f})')
        self._publish_poses()
        self._publish_status()
        self._publish_costs(force=True)

    def _on_config(self, config: TaskServerConfig):
        old, self._cfg = self._cfg, config
        if config.cost_rate != old.cost_rate:
            self.destroy_timer(self._cost_timer)
            self._cost_timer = self.create_timer(1.0 / config.cost_rate, self._on_cost_timer)
        if config.max_message_rate != old.max_message_rate:
            self._msg_limiter = RateLimiter(config.max_message_rate, config.max_message_rate)
        if config.max_add_rate != old.max_add_rate:
            self._add_limiter = RateLimiter(config.max_add_rate, config.max_add_rate)
        self._weights = config.weights()
        self._publish_costs()



def usage(prog: str = 'task_server') -> str:
    return '\n'.join([
        f'usage: {prog} [--help] [--ros-args -p NAME:=VALUE --params-file FILE -r FROM:=TO ...]',
        '',
        'Task server: publishes the tasks, the agents x tasks cost matrix and the task',
        'status (latched), decides completion from odometry and allocations, and keeps the',
        'mission in SQLite.',
        '',
        'parameters:',
        *usage_lines(TaskServerConfig),
        '',
        TOPICS,
    ])


def main(args=None):
    return run_node('task_server', TaskServer, usage,
                    (MissionError, StoreError, ParameterException, ValueError), args)


if __name__ == '__main__':
    sys.exit(main())
