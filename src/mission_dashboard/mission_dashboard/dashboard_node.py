# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The dashboard node: the stack's topics into a :class:`MissionView`, the page's commands out.

It subscribes to what the page draws (task poses, names, status and windows, allocations, each
robot's pose, ``mission/explanation``, ``operator/state``, ``/diagnostics``, ``map``), serves
the page (:class:`~mission_dashboard.web_server.DashboardServer`, in a thread of its own) and
publishes the page's commands on the topics ``mission-planner op`` uses, where the task server
validates them. Commands cross from the web thread to the executor's through a queue and a
guard condition, so every rclpy call happens on the executor's thread; the answer goes back
through a ``concurrent.futures.Future``. Malformed input is rejected with a counter (the last
good value kept); refused command requests are counted as ``rejected/dashboard:<reason>``.
"""

import concurrent.futures
import json
import math
from pathlib import Path
import queue
import sys
import time

from diagnostic_msgs.msg import DiagnosticStatus
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float32MultiArray, Int32, Int32MultiArray

from mission_common import messages
from mission_common.input_guard import (
    diagnostic_array,
    diagnostic_status,
    InputGuard,
    RateLimiter,
)
from mission_common.node_main import help_text, run_node
from mission_common.node_params import configure, guard_updates
from mission_common.operator_state import parse_state_message
from mission_common.pose_sources import pose_sources, subscribe_poses
from mission_common.task_windows import windows_from_msg
from mission_common.topics import (
    ALLOCATIONS,
    AMCL_POSE,
    DIAGNOSTICS,
    EXPLANATION,
    MAP,
    ODOM,
    OPERATOR_ALLOW,
    OPERATOR_ASSIGN,
    OPERATOR_FORBID,
    OPERATOR_PRIORITY,
    OPERATOR_STATE,
    TASK_ADD,
    TASK_CANCEL,
    TASK_NAMES,
    TASK_POSES,
    TASK_STATUS,
    TASK_WINDOWS,
)
from mission_dashboard.access import AccessError, AccessGate, is_loopback, resolve_token
from mission_dashboard.commands import parse_request, PendingAnswers
from mission_dashboard.dashboard_params import DashboardParams
from mission_dashboard.mission_view import GridImage, MissionView, parse_explanation, reduce_grid
from mission_dashboard.web_server import DashboardServer

COMMAND_TOPICS = (TASK_CANCEL, OPERATOR_ASSIGN, OPERATOR_FORBID, OPERATOR_ALLOW,
                  OPERATOR_PRIORITY, TASK_ADD)
PUBLISHES = (*COMMAND_TOPICS, DIAGNOSTICS)
SUBSCRIBES = (TASK_POSES, TASK_NAMES, TASK_STATUS, TASK_WINDOWS, ALLOCATIONS, ODOM, AMCL_POSE,
              EXPLANATION, OPERATOR_STATE, DIAGNOSTICS, MAP)
#: Seconds between two ``/diagnostics`` of the dashboard.
DIAGNOSTICS_PERIOD = 1.0
#: The ``/diagnostics`` status names (suffixes) of the planner and the task server.
PLANNER_STATUS, TASK_SERVER_STATUS = ': allocation', ': tasks'
ADD_REJECTED = f'rejected/{TASK_ADD.name}:'
SUMMARY = """\
The operator's dashboard: serves one web page (http://host:port/) with the live mission (map,
robots, tasks, allocations, explanations, forecast, late tasks, the planner's status) and the
operator's commands (cancel, pin, release, forbid, allow, priority, add a task by clicking the
map), sent on the same topics as `mission-planner op`. Binds 127.0.0.1 unless told otherwise;
any other address needs token or token_file (docs/security.md)."""


def yaw_of(qx: float, qy: float, qz: float, qw: float) -> float:
    """Heading (rad) of a quaternion, about z."""
    return math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


class DashboardStartupError(ValueError):
    """The dashboard cannot start (address in use, unreadable token file): one line."""


class Dashboard(Node):
    """The dashboard node (``--help`` lists its parameters and topics).

    :ivar url: where the page is served (``http://127.0.0.1:8080/``).
    """

    def __init__(self, **kwargs):
        super().__init__('dashboard', **kwargs)
        self._server = None
        configure(self, DashboardParams, self._setup)

    def _setup(self, cfg: DashboardParams) -> None:
        self._cfg = cfg
        self._guard = InputGuard(self.get_logger())
        names = tuple(a.strip('/') for a in cfg.agents)
        self._view = MissionView(names, cfg.world_size, clock=self._seconds)
        self._pending = PendingAnswers()
        self._outbox = queue.SimpleQueue()
        self._sources = pose_sources(cfg.pose_sources, len(names))
        try:
            token_text = (Path(cfg.token_file).expanduser().read_text() if cfg.token_file
                          else None)
        except OSError as exc:
            raise DashboardStartupError(f'token_file: {exc}') from None
        token, embed = resolve_token(cfg.host, cfg.token, token_text)
        self._gate = AccessGate(token, None, RateLimiter(cfg.command_rate, cfg.command_rate))
        self._pubs = {topic.name: self.create_publisher(topic.msg_type, topic.name, topic.qos)
                      for topic in PUBLISHES}
        self._subs = [self._subscribe(topic, handler) for topic, handler in (
            (TASK_POSES, self._on_poses), (TASK_NAMES, self._on_names),
            (TASK_STATUS, self._on_status), (TASK_WINDOWS, self._on_windows),
            (ALLOCATIONS, self._on_allocations), (EXPLANATION, self._on_explanation),
            (OPERATOR_STATE, self._on_operator_state), (DIAGNOSTICS, self._on_diagnostics),
            (MAP, self._on_map))]
        self._pose_topics = subscribe_poses(self, names, self._sources, self._on_pose)
        self._pose_at = [-math.inf] * len(names)
        self._wake = self.create_guard_condition(self._on_outbox)
        self._diag_timer = self.create_timer(DIAGNOSTICS_PERIOD, self._publish_diagnostics)
        guard_updates(self, DashboardParams, self._on_config)
        self._server = DashboardServer(
            cfg.host, cfg.port, gate=self._gate, page_token=token if embed else '',
            snapshot=self._snapshot, map_dict=self._view.map_dict, submit=self._submit,
            forget=self._forget, answer_timeout=cfg.answer_timeout,
            update_period=cfg.update_period)
        try:
            host, port = self._server.start()
        except OSError as exc:
            raise DashboardStartupError(f'cannot serve on {cfg.host}:{cfg.port}: {exc}') from None
        self._gate.set_hosts(self._allowed_hosts(cfg.host, port))
        shown = f'[{host}]' if ':' in host else host
        self.url = f'http://{shown}:{port}/'
        self.get_logger().info(f'dashboard at {self.url}' + (
            '' if embed else ' (commands need the token)'))

    @staticmethod
    def _allowed_hosts(host: str, port: int):
        if host in ('0.0.0.0', '::'):
            return None
        names = {host, f'[{host}]'} | ({'localhost', '127.0.0.1'} if is_loopback(host) else set())
        return {f'{name}:{port}' for name in names}

    def _snapshot(self) -> dict:
        # The refusal counters as they are now (the view's copy is refreshed once a second).
        return {**self._view.snapshot(), 'dashboard': self._gate.counters()}

    def _seconds(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _subscribe(self, topic, handler):
        return self.create_subscription(topic.msg_type, topic.name, handler, topic.qos)

    @property
    def view(self) -> MissionView:
        """The mission as the page shows it (to read)."""
        return self._view

    @property
    def rejected(self) -> dict:
        """Rejected inputs and refused command requests so far, by ``topic:reason``."""
        refused = {f'dashboard:{k}': v for k, v in self._gate.counters().items()}
        return {**self._guard.rejected, **refused}

    def destroy_node(self):
        # The web thread first: no request reaches a node that is going.
        if self._server is not None:
            self._server.stop()
            self._server = None
        return super().destroy_node()

    def _changed(self, urgent: bool = True) -> None:
        # Urgent: the page gets it at once; poses and diagnostics within update_period.
        if self._server is not None:
            self._server.notify(urgent)

    # -- the stack's topics --------------------------------------------------------------------

    def _checked(self, topic, convert, *args):
        return self._guard.check(topic.name, convert, *args)

    def _on_poses(self, msg):
        xy = self._checked(TASK_POSES, messages.xy_from_pose_array, msg, self._cfg.frame_id)
        if xy is None:
            return
        self._view.set_task_poses(xy.tolist())
        self._answer(self._pending.on_task_count(len(xy)))
        self._changed()

    def _on_names(self, msg):
        names = self._checked(TASK_NAMES, messages.task_names_from_msg, msg)
        if names is not None:
            self._view.set_task_names(names)
            self._changed()

    def _on_status(self, msg):
        status = self._checked(TASK_STATUS, messages.status_from_msg, msg)
        if status is not None:
            self._view.set_status(status.tolist())
            self._changed()

    def _on_windows(self, msg):
        windows = self._checked(TASK_WINDOWS, windows_from_msg, msg)
        if windows is not None:
            self._view.set_deadlines(windows[2].tolist())
            self._changed()

    def _on_allocations(self, msg):
        alloc = self._checked(ALLOCATIONS, messages.allocation_from_msg, msg,
                              len(self._view.agents))
        if alloc is not None:
            self._view.set_allocation(alloc.tolist())
            self._changed()

    def _on_explanation(self, msg):
        try:
            explanation = parse_explanation(msg.data)
        except ValueError as exc:
            self._guard.reject(EXPLANATION.name, 'malformed_explanation', str(exc))
            return
        self._view.set_explanation(explanation)
        self._changed()

    def _on_operator_state(self, msg):
        try:
            _, agents, last = parse_state_message(msg.data)
        except ValueError as exc:
            self._guard.reject(OPERATOR_STATE.name, 'malformed_state', str(exc))
            return
        if len(agents) != len(self._view.agents):
            self._guard.reject(OPERATOR_STATE.name, 'wrong_agents', f'{agents}')
            return
        self._view.set_operator(json.loads(msg.data))
        self._answer(self._pending.on_operator_state(last))
        self._changed()

    def _on_diagnostics(self, msg):
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if status.name.endswith(PLANNER_STATUS):
                self._view.set_planner_status(ord(status.level), status.message, values)
                self._changed(urgent=False)
            elif status.name.endswith(TASK_SERVER_STATUS):
                counts = {}
                for key, value in values.items():
                    if key.startswith(ADD_REJECTED) and value.isdigit():
                        counts[key[len(ADD_REJECTED):]] = int(value)
                self._answer(self._pending.on_add_rejections(counts))

    def _on_map(self, msg):
        info = msg.info
        q = info.origin.orientation
        cells = np.asarray(msg.data, dtype=np.int8)
        if info.width * info.height != len(cells) or not info.width or not info.height:
            self._guard.reject(MAP.name, 'wrong_size', f'{len(cells)} cells for '
                               f'{info.width} x {info.height}')
            return
        if abs(yaw_of(q.x, q.y, q.z, q.w)) > 1e-6 or not math.isfinite(info.resolution) \
                or info.resolution <= 0:
            self._guard.reject(MAP.name, 'unsupported_origin', 'rotated origin or bad resolution')
            return
        reduced, factor = reduce_grid(cells.reshape(info.height, info.width), self._cfg.map_cells)
        self._view.set_map(GridImage(
            int(reduced.shape[1]), int(reduced.shape[0]), float(info.resolution) * factor,
            float(info.origin.position.x), float(info.origin.position.y),
            tuple(reduced.ravel().tolist())))
        self._changed()

    def _on_pose(self, i: int, msg):
        # The page is updated at most once per update_period: poses in between are not read
        # (odometry comes at 50 Hz per robot, in the executor the planner may share).
        now = time.monotonic()
        if now - self._pose_at[i] < self._cfg.update_period:
            return
        self._pose_at[i] = now
        topic = self._pose_topics[i]
        xy = self._guard.check(topic, self._sources[i].convert, msg, self._cfg.frame_id)
        if xy is None:
            return
        if isinstance(msg, (bytes, bytearray, memoryview)):
            read = messages.odometry_pose_from_cdr(bytes(msg))
            if read is None:
                o = deserialize_message(bytes(msg), Odometry).pose.pose.orientation
                q = (o.x, o.y, o.z, o.w)
            else:
                q = read[1][3:]
        else:
            o = msg.pose.pose.orientation
            q = (o.x, o.y, o.z, o.w)
        self._view.set_agent_pose(i, xy[0], xy[1], yaw_of(*q))
        self._changed(urgent=False)

    # -- the page's commands -------------------------------------------------------------------

    def _submit(self, body) -> concurrent.futures.Future:
        """Check a command request (web thread) and hand it to the executor's thread."""
        request = parse_request(body, self._view.agents, self._view.task_count,
                                self._view.bounds())
        future = concurrent.futures.Future()
        self._outbox.put(('send', request, future))
        self._wake.trigger()
        return future

    def _forget(self, future) -> None:
        self._outbox.put(('forget', None, future))
        self._wake.trigger()

    def _on_outbox(self) -> None:
        while True:
            try:
                what, request, future = self._outbox.get_nowait()
            except queue.Empty:
                return
            if what == 'forget':
                self._pending.forget(future)
                continue
            self._pending.sent(request, future)
            self._pubs[request.topic].publish(self._command_msg(request))
            self.get_logger().info(f'operator command from the page: '
                                   f'{request.describe(self._view.agents)}')

    def _command_msg(self, request):
        if request.kind == 'cancel':
            return Int32(data=request.task)
        if request.kind == 'priority':
            return Float32MultiArray(data=[float(request.task), float(request.value)])
        if request.kind == 'add':
            return messages.pose_stamped_msg(request.x, request.y, self._cfg.frame_id,
                                             self.get_clock().now().to_msg())
        task = -1 if request.kind == 'release' else request.task
        return Int32MultiArray(data=[request.agent, task])

    def _answer(self, answered) -> None:
        for future, answer in answered:
            if not future.done():
                future.set_result(answer)

    # -- diagnostics and parameters ------------------------------------------------------------

    def _publish_diagnostics(self):
        refused = self._gate.counters()
        self._view.set_dashboard_counters(refused)
        values = {'url': self.url, 'commands_waiting': len(self._pending),
                  **{f'rejected/dashboard:{k}': v for k, v in sorted(refused.items())}}
        status = diagnostic_status(f'{self.get_name()}: web', self.get_fully_qualified_name(),
                                   values, message=f'serving {self.url}')
        if refused:
            status.level = max(status.level, DiagnosticStatus.WARN)
            status.message += f'; {sum(refused.values())} command requests refused'
        self._pubs[DIAGNOSTICS.name].publish(diagnostic_array(
            self.get_clock().now().to_msg(), self._guard.annotate(status)))
        self._changed(urgent=False)

    def _on_config(self, cfg: DashboardParams) -> None:
        self._cfg = cfg
        self._gate.set_limiter(RateLimiter(cfg.command_rate, cfg.command_rate))


def describe(prog: str) -> str:
    """Return the ``--help`` text of the dashboard."""
    return help_text(prog, SUMMARY, DashboardParams, publishes=PUBLISHES, subscribes=SUBSCRIBES)


def main(args=None):
    return run_node('dashboard', Dashboard, describe,
                    (AccessError, DashboardStartupError, ParameterException, ValueError), args)


if __name__ == '__main__':
    sys.exit(main())
