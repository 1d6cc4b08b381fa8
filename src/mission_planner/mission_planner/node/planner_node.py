# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The planner node: the learned (or greedy) task allocation over standard topics.

A thin shell over :class:`~.planner_core.PlannerCore`: messages are converted and
validated by :mod:`mission_common.messages` through an
:class:`~mission_common.input_guard.InputGuard` (a bad message is counted per reason and dropped;
the last good state stays), parameters are a frozen dataclass (:class:`PlannerParams`, declared
and guarded by :mod:`mission_common.node_params`), and which policy decides each task count is
resolved by :mod:`mission_planner.policy.resolution`.

Decisions are made at ``decision_rate`` (timer, phased to the first decision: the simulator's
step grid) and, event-driven, in the callback of the input that changed the reduced state
(``event_decisions``): by default at once when an agent drops out or its odometry resumes, or
the task count changes (``urgent``); with ``all`` also when a task is done or odometry moves a
cost level (see :mod:`mission_planner.core.trigger` for why that is not the default; there
a new allocation is held for one decision period against chattering). A decision that changes
the allocation publishes ``allocations`` (latched: no heartbeat is needed, a late joiner gets
the last one; the first decision publishes too) and then the ``goal_pose`` of every agent whose
allocation changed to a task. A goal is sent again when
the agent's odometry shows no progress toward it for ``goal_retry_s``.

Topics: see docs/design.md; ``--help`` lists them.

Reliability: an agent whose odometry is older than ``odom_timeout`` is unavailable (masked to
-1, its task goes back to the others; a WARN line) and rejoins when odometry resumes (an INFO
line); a restarted planner recovers tasks, costs and status from the latched topics; the
live-lock watchdog switches to greedy after ``livelock_steps`` decisions without task progress,
until progress resumes. Once a second the planner checks the graph
(:mod:`mission_planner.node.graph_check`): another publisher on ``allocations`` is an ERROR in
``/diagnostics`` and a log line naming its node; the task topics are re-subscribed (their
latched samples delivered again by the publishers that remain) when a publisher of them goes
away or they disagree on the task count for longer than ``resync_timeout``. A task
count no Q-table policy covers is decided by the learned ``fleet`` layer (greedy with
``fallback:=greedy``); a policy file that is missing, corrupt or mismatched stops the planner
with one line naming the file and problem (exit code 2), unless ``fallback:=greedy``.

The operator (``operator/state``, latched JSON from the task server) is honoured in every
policy: pins held, forbidden pairs never allocated, cancelled tasks finished; with
``guided_learning`` its overrides adapt the policy (:mod:`mission_planner.guided.learning`,
composed into the core), written as a new versioned file on ``operator/save_policy`` and at
shutdown. Every decision
publishes ``mission/explanation`` (latched JSON, :mod:`mission_planner.core.explanation`).
"""

from collections import deque
import sys
import time

from diagnostic_msgs.msg import DiagnosticStatus
import numpy as np
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.task import Future
from std_msgs.msg import String

from mission_common import messages
from mission_common.fleet import check_goal_interfaces
from mission_common.input_guard import diagnostic_array, diagnostic_status, InputGuard, RateLimiter
from mission_common.map_source import MapSource
from mission_common.node_main import (
    EXECUTORS,
    EXIT_STARTUP,
    help_text,
    run_node,
)
from mission_common.node_params import (
    agent_names,
    configure,
    guard_updates,
)
from mission_common.pose_sources import (
    pose_sources,
    subscribe_poses,
)
from mission_common.task_windows import windows_from_msg
from mission_common.topics import (
    ALLOCATIONS,
    AMCL_POSE,
    DIAGNOSTICS,
    EXPLANATION,
    GOAL_POSE,
    MAP,
    MARKERS,
    ODOM,
    OPERATOR_STATE,
    SAVE_POLICY,
    TASK_COSTS,
    TASK_NAMES,
    TASK_POSES,
    TASK_STATUS,
    TASK_WINDOWS,
)
from mission_common.world import WorldBounds
from mission_planner.core.explanation import explanation_json, with_field
from mission_planner.core.planner_core import check_allocation, PlannerCore
from mission_planner.guided.learning import GuidedLearning, SAVE_RATE
from mission_planner.learning.policy_file import PolicyFileError
from mission_planner.node.graph_check import GraphChecks
from mission_planner.node.markers import mission_markers
from mission_planner.node.navigate_action import NavigateGoals
from mission_planner.node.params import PlannerParams
from mission_planner.observer.deadlines import DeadlineMonitor, with_late
from mission_planner.observer.store import ModelFile
from mission_planner.policy.protocol import DecidedBy
from mission_planner.policy.resolution import PolicyResolver

PUBLISHES = (ALLOCATIONS, GOAL_POSE, EXPLANATION, MARKERS, DIAGNOSTICS)
SUBSCRIBES = (TASK_POSES, TASK_COSTS, TASK_STATUS, TASK_WINDOWS, TASK_NAMES, OPERATOR_STATE,
              SAVE_POLICY, ODOM, AMCL_POSE, MAP)
SUMMARY = """
Planner: allocates tasks to agents with the learned policy (or a peer planner) from
the task server's latched topics, the operator's state and the agents' odometry."""
EXECUTOR_OPTION = (f'--executor {{{",".join(EXECUTORS)}}}',
                   'rclpy executor (default events: lowest latency)')


class PlannerStartupError(RuntimeError):
    """The planner cannot start; ``str`` is one line naming the problem (and the file)."""


class Planner(Node):
    """The planner node (see the module docstring for its topics and behaviour).

    :ivar core: the :class:`PlannerCore` (state, counters) this node is a shell around.
    :ivar finished: a Future that gets an exit code when the planner must stop (a startup
        error found once the task count is known); ``main`` spins until it is done.
    """

    def __init__(self, **kwargs):
        super().__init__('planner', **kwargs)
        self._started = False
        configure(self, PlannerParams, self._setup)

    def _setup(self, cfg: PlannerParams):
        self._fleet = cfg.fleet_spec()
        cfg = cfg.with_fleet(self._fleet)
        self._cfg = cfg
        self._names = agent_names(cfg.agents)
        self._now = time.monotonic
        self._input_at = 0.0
        #: seconds from an input callback's entry to its event decision's allocations publish.
        self._event_latency = deque(maxlen=1000)
        #: ``(wall s, thread CPU s)`` of recent regular decisions (``core.decide``).
        self._decision_s = deque(maxlen=1000)
        self._guard = InputGuard(self.get_logger())
        self._limiter = RateLimiter(cfg.max_input_rate, cfg.max_input_rate)
        self.finished = Future()
        self._failed = False
        self._operator_seen = False
        self._failure = ''
        self._policy_desc = {}
        try:
            self._resolver = PolicyResolver(len(self._names), policy=cfg.policy,
                                            policy_file=cfg.policy_file, encoding=cfg.encoding,
                                            fallback=cfg.fallback, live=True)
        except PolicyFileError as exc:
            raise PlannerStartupError(str(exc)) from None
        if self._resolver.explicit_error:
            self.get_logger().warning(f'{self._resolver.explicit_error}; deciding greedy '
                                      '(fallback:=greedy)')
        # The operator's overrides adapt the policy (composed into the core);
        # operator/save_policy writes it.
        self._guided = GuidedLearning(self._names, cfg.world_size, cfg.guided_policy_dir,
                                      cfg.guided_learning)
        self.core = PlannerCore(self._names, cfg.core_configuration(self._fleet),
                                cfg.core_options(), guided=self._guided)
        if cfg.world_bounds:     # a rectangle without a map: the regions tile it
            bounds = WorldBounds(*cfg.world_bounds)
            self.core.model.observer.set_world(bounds)
            self._guided.set_world(bounds)
        # The map (map_file, else the map topic): every policy's costs and legs are its paths.
        self._map = MapSource(self, self._guard, cfg.map_settings(), self._on_map)
        self._save_limiter = RateLimiter(SAVE_RATE, 1.0)
        self._sub_save = self.create_subscription(SAVE_POLICY.msg_type, SAVE_POLICY.name,
                                                  self._on_save_policy, SAVE_POLICY.qos)
        self._model_file = ModelFile(cfg.model_file, self._names)   # the observer's memory
        self._model_file.load_or_warn(self.core.model.observer, self.get_logger())

        # The task topics' subscriptions, and the graph checks (allocations' own publisher).
        self._deadlines = DeadlineMonitor()   # tasks/windows: deadlines against the forecast
        # operator/state and tasks/windows too: only the task server may publish them.
        self._graph = GraphChecks(self, self.core, (self._on_poses, self._on_costs,
                                                    self._on_status), cfg.resync_timeout,
                                  clock=lambda: self._now(),
                                  on_others_gone=self._republish_allocation,
                                  single_source=(self._on_operator, self._on_windows),
                                  reject=self._guard.reject)
        self._pubs = {topic: self.create_publisher(topic.msg_type, topic.name, topic.qos)
                      for topic in PUBLISHES if not topic.per_agent and topic is not ALLOCATIONS}
        self._pubs[ALLOCATIONS] = self._graph.create_allocations_publisher()
        # goal_pose is per agent: one publisher each, in agent order. goal_pose is volatile (Nav2
        # subscribes it so): a goal sent before the robot's subscription matched is lost, so a
        # new match gets the current goal at once rather than at the next goal retry.
        self._pub_goal = [self.create_publisher(
            GOAL_POSE.msg_type, GOAL_POSE.of(a), GOAL_POSE.qos,
            event_callbacks=PublisherEventCallbacks(matched=lambda st, i=i: (
                st.current_count_change > 0 and self._send_goal(i))))
            for i, a in enumerate(cfg.agents)]
        # NavigateToPose where it can be used (goal_interfaces), else goal_pose above.
        self._nav = NavigateGoals(self, cfg.agents,
                                  check_goal_interfaces(cfg.goal_interfaces, len(cfg.agents)),
                                  self._on_goal_failure)
        self._sources = pose_sources(cfg.pose_sources, len(cfg.agents))
        self._odom_topics = subscribe_poses(self, cfg.agents, self._sources, self._on_odom)
        self._task_names = ()   # tasks/names: the markers' labels
        self._sub_names = self.create_subscription(
            TASK_NAMES.msg_type, TASK_NAMES.name, self._on_task_names, TASK_NAMES.qos)
        self._decision_timer = self.create_timer(1.0 / cfg.decision_rate, self._on_tick)
        guard_updates(self, PlannerParams, self._on_config)
        what = (cfg.policy if cfg.policy != 'learned' else
                f'policy file {cfg.policy_file}' if self._resolver.explicit is not None else
                f'shipped {cfg.encoding} policies' if not cfg.policy_file else 'greedy')
        self.get_logger().info(
            f'planner for agents {list(self._names)}: {what}, {cfg.decision_rate} Hz, '
            f'odom timeout {cfg.odom_timeout} s, fallback {cfg.fallback}')
        self._started = True

    def destroy_node(self):
        if self._started:  # not when the setup failed before it was done
            self._save_guided('shutdown')  # the adapted policy, as a new file (never a shipped)
            self._model_file.save_or_warn(self.core.model.observer, self.get_logger(), 'shutdown')
            self._resolver.close()
        return super().destroy_node()

    # -- public state ----------------------------------------------------------------------

    @property
    def config(self) -> PlannerParams:
        return self._cfg

    @property
    def rejected(self) -> dict:
        """Rejected inputs so far, by ``topic:reason`` (as in ``/diagnostics``)."""
        return dict(self._guard.rejected)

    @property
    def failed(self) -> bool:
        return self._failed

    @property
    def failure(self) -> str:
        """The one-line startup error once :attr:`failed` (else empty)."""
        return self._failure

    def policy_description(self) -> str:
        """Describe what decides the current task count: a policy file, greedy, or why greedy."""
        m = self.core.n_tasks
        return self._policy_desc.get(m, '') if m is not None else ''

    # -- policy ----------------------------------------------------------------------------

    def _resolve_policy(self, m: int) -> bool:
        """Pick the policy for ``m`` tasks; False after a fatal startup error."""
        cfg = self._cfg
        found = self._resolver.resolve(m, mission_started=self.core.last is not None)
        self._policy_desc[m] = found.description
        log = self.get_logger()
        if found.fatal:
            self._fail(found.problem)
            return False
        if found.problem is None:
            if found.loaded:
                log.info(f'{m} tasks: {found.loaded}')
        elif cfg.fallback == 'greedy':
            log.warning(f'{m} tasks decided greedy (fallback:=greedy): {found.problem}')
        else:
            # Mid-mission (a task was added): stopping would strand the robots.
            log.error(f'{m} tasks decided greedy until the count is covered: {found.problem}')
        self.core.set_policy(m, found.policy, found.decided_by)
        return True

    def _fail(self, problem: str) -> None:
        self._failed = True
        self._failure = problem
        self.get_logger().error(problem)
        if not self.finished.done():
            self.finished.set_result(EXIT_STARTUP)

    def _policy_ready(self) -> bool:
        if self._failed:
            return False
        m = self.core.n_tasks
        if m is None:
            return False
        return self.core.has_policy_for(m) or self._resolve_policy(m)

    # -- decisions -------------------------------------------------------------------------

    def _apply(self, decision, event: bool) -> None:
        # Published when it changes (and once at the first decision): the topic is latched, so
        # a late joiner or a restarted node gets the last allocation without a heartbeat.
        if decision.changed or self.core.counters['decisions'] == 1:
            # The one place allocations are published: never a dual allocation.
            check_allocation(decision.alloc, len(self._names))
            self._pubs[ALLOCATIONS].publish(messages.allocation_msg(decision.alloc))
            if event:
                self._event_latency.append(time.perf_counter() - self._input_at)
        # Goals after the allocation (latency): an agent told its new task keeps driving to
        # its previous goal, or holds, for the moment until its goal_pose arrives.
        for i in decision.goals:
            self._send_goal(i)
        for i, (j, before) in enumerate(zip(decision.alloc.tolist(),
                                            decision.previous.tolist())):
            if j < 0 <= before:
                self._nav.cancel(i)   # no task: an action goal is cancelled (goal_pose: none)
        late = self._deadlines.check(self.core, decision.time, self._clock_s())
        text = with_field(with_late(explanation_json(self._names, decision), late),
                          'unreachable', self.core.unreachable_tasks())
        failures = self.core.goal_failures(decision.time)
        if failures:
            text = with_field(text, 'goal_failures', failures)
        self._pubs[EXPLANATION].publish(String(data=text))
        if decision.changed:
            text = ', '.join(f'{a} -> {"none" if j < 0 else f"task {j}"}'
                             for a, j in zip(self._names, decision.alloc.tolist()))
            self.get_logger().info(f'allocation {text} ({decision.decided_by}, '
                                   f'{decision.trigger})')

    def _on_map(self, grid, paths) -> None:
        self.core.set_paths(paths, WorldBounds(*grid.bounds))
        self._guided.set_world(WorldBounds(*grid.bounds))
        self.get_logger().info(
            f'map {grid.width} x {grid.height} at {grid.resolution:g} m from '
            f'({grid.origin_x:g}, {grid.origin_y:g}): '
            + ('path costs' if self._cfg.path_costs else 'straight-line costs on the map'))

    def _republish_allocation(self) -> None:
        # Another publisher's message was the last one everybody got: say ours again, with the
        # goals (a robot may have been sent elsewhere meanwhile).
        if self.core.counters['decisions'] == 0:
            return
        self._pubs[ALLOCATIONS].publish(messages.allocation_msg(self.core.alloc))
        for i, j in enumerate(self.core.alloc.tolist()):
            if j >= 0:
                self._send_goal(i)
        self.get_logger().info('allocation re-published: the other publishers are gone')

    def _send_goal(self, i: int) -> None:
        pose = self.core.goal_pose(i)
        if pose is None:
            return
        msg = messages.pose_stamped_msg(pose[0], pose[1], self._cfg.frame_id,
                                        self.get_clock().now().to_msg(), yaw=pose[2])
        if self._nav.uses_action(i):
            task = self.core.goal_task(i)
            if not self._nav.active(i, task):   # the action goal has an outcome: sent once
                self._nav.send(i, task, msg)
            return
        self._pub_goal[i].publish(msg)

    def _on_goal_failure(self, i: int, task: int, outcome: str) -> None:
        """Agent ``i``'s navigation rejected, aborted or cancelled its goal for ``task``."""
        if self.core.alloc[i] != task:
            return   # it has other work already
        now = self._now()
        self.get_logger().warning(self.core.goal_failed(i, task, now, outcome))
        if self._policy_ready():
            self._apply(self.core.decide(now, 'goal_result'), event=False)

    def _poll(self, trigger: str) -> None:
        self._model_file.on_progress(self.core.mission_complete, self.core.model.observer,
                                     self.get_logger())   # written when a task input completes
        if not self._policy_ready():
            return
        now = self._now()
        decision = self.core.poll(now, trigger)
        if decision is not None:
            self._report_availability(now)  # an urgent decision: maybe someone dropped out
            self._apply(decision, event=True)
            if self.core.counters['decisions'] == 1:
                # The regular decisions follow the first one a period apart (the simulator's
                # step grid starts with the mission).
                self._start_timer()

    def _start_timer(self) -> None:
        self.destroy_timer(self._decision_timer)
        self._decision_timer = self.create_timer(1.0 / self._cfg.decision_rate, self._on_tick)

    def _on_tick(self):
        now = self._now()
        self._report_availability(now)
        if self._policy_ready():
            was_active = self.core.watchdog_active
            began, began_cpu = time.perf_counter(), time.thread_time()
            decision = self.core.decide(now, 'timer')
            self._decision_s.append((time.perf_counter() - began, time.thread_time() - began_cpu))
            if self.core.watchdog_active != was_active:
                if self.core.watchdog_active:
                    self.get_logger().warning(
                        f'live-lock watchdog: no task progress for {self._cfg.livelock_steps} '
                        'decisions; deciding greedy until progress resumes')
                else:
                    self.get_logger().info('live-lock watchdog: progress resumed, '
                                           'back to the policy')
            self._apply(decision, event=False)
            for i in self.core.goals_due(now):
                self._send_goal(i)
            self._publish_markers(now)
        self._publish_diagnostics(now)

    def _report_availability(self, now: float) -> None:
        log = self.get_logger()
        for dropped, line in [*self.core.availability_news(now), *self.core.stuck_news()]:
            # Two calls: rclpy's logger refuses two severities from one call site.
            if dropped:
                log.warning(line)
            else:
                log.info(line)

    # -- subscriptions ---------------------------------------------------------------------

    def _admit(self, topic: str, convert, msg, *args, **kwargs):
        """Return ``msg`` converted, or None when it is rejected (flood, invalid, stopped)."""
        self._input_at = time.perf_counter()
        if self._failed or not self._guard.admit(topic, self._limiter):
            return None
        return self._guard.check(topic, convert, msg, *args, **kwargs)

    def _on_odom(self, i: int, msg):
        source = self._sources[i]
        # Odometry may come in a frame of its own (odom_frame_id); AMCL poses are map poses.
        frame = self._cfg.frame_id
        if source.topic is ODOM:
            frame = self._cfg.odom_frame_id or frame
        xy = self._admit(self._odom_topics[i], source.convert, msg, frame)
        if xy is not None:
            self.core.set_odom(i, xy, self._now())
            self._poll('odom')

    def _on_poses(self, msg):
        xy = self._admit(TASK_POSES.name, messages.xy_from_pose_array, msg, self._cfg.frame_id)
        if xy is not None:
            self.core.set_tasks(xy, messages.headings_from_pose_array(msg))
            self._poll(TASK_POSES.name)

    def _on_costs(self, msg):
        costs = self._admit(TASK_COSTS.name, messages.cost_matrix_from_msg, msg,
                            n_agents=len(self._names))
        if costs is not None:
            self.core.set_costs(costs)
            self._poll(TASK_COSTS.name)

    def _on_operator(self, msg):
        names = messages.state_agents(msg)
        if (not self._operator_seen and not self._failed and names is not None
                and len(names) == len(self._names) and list(names) != list(self._names)):
            # The first state: the task server was started with the agents in another order.
            self._fail(f'{OPERATOR_STATE.name}: {messages.agents_mismatch(names, self._names)}; '
                       f'give the task server and the planner the same agents')
            return
        state = self._admit(OPERATOR_STATE.name, messages.operator_state_from_msg, msg,
                            n_agents=len(self._names), agents=self._names)
        if state is not None:
            self._operator_seen = True
            for line in self.core.set_operator(state):  # what guided learning learned
                self.get_logger().info(line)
            self._poll(OPERATOR_STATE.name)

    def _on_windows(self, msg):
        windows = self._admit(TASK_WINDOWS.name, windows_from_msg, msg, now=self._clock_s())
        if windows is not None:
            self._deadlines.set_windows(*windows)

    def _on_save_policy(self, msg) -> None:
        if self._guard.admit(SAVE_POLICY.name, self._save_limiter):
            self._save_guided('request')

    def _save_guided(self, reason: str) -> list:
        paths, line = self._guided.save(reason)
        if line and paths:  # one severity per call site: rclpy's rule
            self.get_logger().info(line)
        elif line:
            self.get_logger().warning(line)
        return paths

    def _clock_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_status(self, msg):
        status = self._admit(TASK_STATUS.name, messages.status_from_msg, msg)
        if status is not None:
            self.core.set_status(status)
            self._poll(TASK_STATUS.name)

    # -- parameters ------------------------------------------------------------------------

    def _on_config(self, cfg: PlannerParams) -> None:
        cfg = cfg.with_fleet(self._fleet)
        old, self._cfg = self._cfg, cfg
        self.core.set_options(cfg.core_options())
        if cfg.decision_rate != old.decision_rate:
            self._start_timer()
        if cfg.max_input_rate != old.max_input_rate:
            self._limiter = RateLimiter(cfg.max_input_rate, cfg.max_input_rate)
        self._graph.sync.timeout = cfg.resync_timeout
        self._guided.configure(cfg.guided_learning, cfg.guided_policy_dir)

    # -- outputs ---------------------------------------------------------------------------

    def _publish_markers(self, now: float) -> None:
        snap = self.core.snapshot
        self._pubs[MARKERS].publish(mission_markers(
            snap.xy, snap.status, self.core.odom_xy, self.core.alloc, self._names,
            frame_id=self._cfg.frame_id, stamp=self.get_clock().now().to_msg(),
            available=self.core.available(now), world_size=self.core.cost_scale,
            operator=self.core.operator, routes=self._planned_routes(),
            unreachable=set(self.core.unreachable_tasks()), task_names=self._task_names))

    def _planned_routes(self):
        """Each allocated agent's path to its task on the map (None off the map)."""
        paths, snap = self.core.paths, self.core.snapshot
        if not paths.on_map or snap is None:
            return None
        xy = self.core.odom_xy
        return {i: paths.route(xy[i], snap.xy[j]) for i, j in enumerate(self.core.alloc.tolist())
                if 0 <= j < snap.n_tasks and np.isfinite(xy[i]).all()}

    def _on_task_names(self, msg) -> None:
        names = self._admit(TASK_NAMES.name, messages.task_names_from_msg, msg)
        if names is not None:
            self._task_names = tuple(names)

    @property
    def task_names(self) -> tuple:
        """The latest ``tasks/names`` (task order), for labels."""
        return self._task_names

    def _publish_diagnostics(self, now: float) -> None:
        level, notes, values = allocation_report(
            self.core, now, policy=self.policy_description(),
            decision_rate=self._cfg.decision_rate, event_latency=self._event_latency,
            failed=self._failed, deadlines=self._deadlines, clock_s=self._clock_s())
        values.update(self._guided.stats())
        values.update(decision_time_values(self._decision_s))
        values['model_file'] = self._model_file.state
        for outcome, count in self._nav.counts.items():
            values[f'action_goals_{outcome}'] = count
        for name, i in zip(self._names, range(len(self._names))):
            if self._nav.uses_action(i):
                values[f'distance_remaining/{name}'] = f'{self._nav.distance_remaining[i]:.3f}'

        level = self._graph.annotate(level, notes, values)
        status = diagnostic_status(f'{self.get_name()}: allocation',
                                   self.get_fully_qualified_name(), values, level=level,
                                   message='; '.join(notes))
        self._pubs[DIAGNOSTICS].publish(diagnostic_array(self.get_clock().now().to_msg(),
                                                         self._guard.annotate(status)))


def describe(prog: str) -> str:
    """Return the ``--help`` text of the planner."""
    return help_text(prog, SUMMARY, PlannerParams, publishes=PUBLISHES, subscribes=SUBSCRIBES,
                     options=(EXECUTOR_OPTION,))


def add_options(parser) -> None:
    """Add the planner's own option: ``--executor`` (the EventsExecutor by default)."""
    parser.add_argument('--executor', choices=EXECUTORS, default='events')


def decision_time_values(times) -> dict:
    """Return ``decision_ms_p50`` / ``_p99`` (thread CPU, as the bar) and ``decision_wall_ms_p99``.

    :param times: ``(wall s, thread CPU s)`` per recent regular decision; none: no values.
    """
    if not times:
        return {}
    wall, cpu = (sorted(column) for column in zip(*times))
    k = int(0.99 * (len(cpu) - 1))
    return {'decision_ms_p50': f'{cpu[len(cpu) // 2] * 1e3:.3f}',
            'decision_ms_p99': f'{cpu[k] * 1e3:.3f}',
            'decision_wall_ms_p99': f'{wall[k] * 1e3:.3f}'}


def allocation_report(core, now: float, *, policy: str, decision_rate: float, event_latency,
                      failed: bool, deadlines=None, clock_s: float = 0.0) -> tuple:
    """Return ``(level, notes, values)`` of the planner's status at ``now``.

    :param core: the :class:`~mission_planner.core.planner_core.PlannerCore`.
    :param policy: what decides the current task count (the node's description).
    :param event_latency: seconds from input to allocations publish of recent event decisions
        (``input_to_allocation_ms_*``); the core's ``decision_compute_s`` gives
        ``decision_compute_ms_*``, what the deciding itself took (every decision).
    :param deadlines: a :class:`~.deadlines.DeadlineMonitor` (None: none), with
        ``clock_s`` the ROS clock (s) for mission time.
    """
    stats = core.stats(now)
    m = core.n_tasks
    values = dict(stats)
    values['policy'] = policy
    values['policy_now'] = core.policy_label() if m is not None else ''
    values['decision_rate'] = decision_rate
    for name, seconds in (('input_to_allocation', event_latency),
                          ('decision_compute', core.decision_compute_s)):
        if seconds:
            lat = sorted(seconds)
            values[f'{name}_ms_median'] = f'{lat[len(lat) // 2] * 1e3:.3f}'
            values[f'{name}_ms_p99'] = f'{lat[int(0.99 * (len(lat) - 1))] * 1e3:.3f}'
            values[f'{name}_ms_max'] = f'{lat[-1] * 1e3:.3f}'
    level, notes = DiagnosticStatus.OK, []
    if failed:
        level, notes = DiagnosticStatus.ERROR, ['stopped: no usable policy']
    elif m is None:
        level, notes = DiagnosticStatus.WARN, ['waiting for tasks/poses, costs and status']
    else:
        label = core.policy_label()
        cancelled = f', {stats["tasks_cancelled"]} cancelled' if stats['tasks_cancelled'] else ''
        notes.append(f'{stats["tasks_done"]}/{m} tasks done{cancelled}, {label} deciding')
        if label in (DecidedBy.GREEDY_WATCHDOG, DecidedBy.GREEDY_NO_POLICY):
            level = DiagnosticStatus.WARN
        if stats['stuck']:
            level = DiagnosticStatus.WARN
            notes.append(f'stuck: {stats["stuck"]}')
        if stats['unavailable']:
            level = DiagnosticStatus.WARN
            notes.append(f'unavailable: {stats["unavailable"]}')
    if deadlines is not None and not failed:
        note = deadlines.report(core, now, clock_s, values)
        if note:
            level = max(level, DiagnosticStatus.WARN)
            notes.append(note)
    return level, notes, values


# -- running ---------------------------------------------------------------------------------

def main(args=None, stop=None):
    """Run the planner (``stop``: the entry point's StopSignals, see node_main)."""
    return run_node('planner', Planner, describe,
                    (PlannerStartupError, ParameterException, ValueError), args,
                    add_options=add_options, stop=stop)


if __name__ == '__main__':
    sys.exit(main())
