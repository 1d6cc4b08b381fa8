# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The whole stack in one process: task server, one agent per name, planner (``mission``).

``mission`` runs the default mission of ``config/mission.yaml``: a seeded random 2-agent x
3-task mission in a 4 m world decided by the shipped policy. It prints one line per allocation
change and per completed task, then a summary (decision steps, seconds, who did what), writes a
PNG of the trajectories and exits 0 when every task is done or SIGINT / SIGTERM stopped it (1 on
timeout, 2 on a startup error). The verdict is the in-process task server's: its task board,
never a topic (anyone on the domain can publish ``tasks/status``). ``--ros-args`` apply to every
node, after the defaults of ``config/mission.yaml`` (the command line wins, an empty list
included)::

    mission --png out.png --ros-args -p seed:=3 -p policy:=greedy
    mission --ros-args --params-file my_mission.yaml

Every node is namespaced as in a real deployment: ``/task_server``, ``/<agent>/agent`` (its
``allocations`` remapped to ``/allocations``), ``/planner``; all run on one executor. The agents
start where the task server's mission puts them (:func:`agent_overrides`, also used by the
launch file). :func:`run_mission` is the same run as a function (tests, benchmarks).
"""

import contextlib
from contextlib import contextmanager
from dataclasses import dataclass, field, fields
import math
import os
from pathlib import Path
import sys
import time

from nav_msgs.msg import Odometry
import numpy as np
import rclpy
from rclpy.context import Context
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.logging import get_logger_level, set_logger_level
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future
from std_msgs.msg import Int32MultiArray

from agent_sim.agent_node import Agent
from mission_common import qos
from mission_common.mission import Mission, MissionError
from mission_common.node_main import (
    CommandLine,
    empty_list_overrides,
    EXECUTORS,
    EXIT_STARTUP,
    init_without_signals,
    make_executor,
    parse_command_line,
    RclError,
    spin_until_done,
    StopSignals,
)
from mission_common.node_params import agent_names
from mission_common.package_files import package_file
from mission_common.params_file import read_section
from mission_planner.node.dashboard_option import start_dashboard
from mission_planner.node.planner_node import Planner, PlannerStartupError
from task_server.store import StoreError
from task_server.task_server_node import build_mission, TaskServer, TaskServerConfig

EXIT_OK, EXIT_TIMEOUT = 0, 1
PACKAGE = 'mission_planner'
#: Seconds between two looks of the monitor at the task server's board.
BOARD_PERIOD = 0.02


def find_config(name: str) -> Path:
    """``config/<name>`` of this package: the installed share directory, else the source tree."""
    source = Path(__file__).resolve().parents[2]
    return package_file(PACKAGE, Path('config', name), source) or source / 'config' / name


def agent_parameters(mission, index: int, seed: int) -> dict:
    """Per-agent parameters of agent ``index``: start pose from ``mission``, its own seed."""
    spec = mission.agents[index]
    return {'start_x': float(spec.x), 'start_y': float(spec.y),
            'seed': int(seed) * 1000 + index}


def agent_overrides(mission, index: int, seed: int) -> list:
    """:func:`agent_parameters` as rclpy Parameters (``parameter_overrides`` of a node)."""
    return [Parameter(k, value=v) for k, v in agent_parameters(mission, index, seed).items()]


def task_server_config_from_file(path) -> TaskServerConfig:
    """Read the task server's parameters as a params file gives them (defaults elsewhere).

    The launch file uses it to start the agents where the task server's mission puts them.
    """
    names = {f.name for f in fields(TaskServerConfig)}
    values = {k: v for k, v in read_section(path, 'task_server').items() if k in names}
    config = TaskServerConfig(**{f.name: _coerce(f, values[f.name])
                                 for f in fields(TaskServerConfig) if f.name in values})
    config.validate()
    return config


def _coerce(field, value):
    if isinstance(value, list):
        return tuple(value)
    return float(value) if field.type is float and isinstance(value, int) else value


@dataclass
class MissionResult:
    """What one run of the stack did.

    :ivar exit_code: 0 complete (or stopped by a signal), 1 timeout, 2 startup error.
    :ivar complete: every task done, as the task server's board says.
    :ivar stopped_by: the signal that stopped the run (``SIGTERM``), or ''.
    :ivar steps: regular (timer) planner decisions while a task was open: the ROS
        counterpart of the simulator's decision steps.
    :ivar seconds: from the planner's first decision to the last task done (or the timeout).
    :ivar completed: ``(task, agent name, seconds)`` in completion order.
    :ivar cancelled: tasks the operator cancelled (finished, not done).
    """

    exit_code: int
    complete: bool = False
    steps: int = 0
    seconds: float = math.nan
    decisions: int = 0
    event_decisions: int = 0
    allocation_changes: int = 0
    greedy_fallbacks: int = 0
    decision_rate: float = math.nan
    policy: str = ''
    agents: tuple = ()
    task_xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    completed: list = field(default_factory=list)
    allocations: list = field(default_factory=list)
    trajectories: dict = field(default_factory=dict)
    error: str = ''
    stopped_by: str = ''
    #: The map the mission ran on (:class:`mission_common.maps.GridMap`), None without one.
    grid: object = None
    cancelled: int = 0


class MissionMonitor(Node):
    """Watches the mission: prints allocation changes and completions, records trajectories.

    Completions and the verdict come from the in-process task server's board (``board()``
    returns it), looked at every :data:`BOARD_PERIOD`: a ``tasks/status`` from anyone else on
    the domain changes nothing. Allocations and odometry are what the topics carry (display).

    :ivar finished: done (True) once every task on the board is done or cancelled.
    :ivar complete_at: ``time.monotonic()`` when the monitor saw that, else None.
    """

    def __init__(self, agents, board, echo=print, **kwargs):
        super().__init__('mission_monitor', **kwargs)
        self._agents = tuple(agents)
        self._board = board
        self._echo = echo or (lambda line: None)
        self._t0 = time.monotonic()
        self._alloc = None
        self._done = set()
        self.finished = Future()
        self.complete_at = None
        self.allocations = []
        self.completed = []
        self.trajectories = {a: [] for a in self._agents}
        self._subs = [
            self.create_subscription(Int32MultiArray, '/allocations', self._on_alloc,
                                     qos.LATCHED),
        ] + [self.create_subscription(Odometry, f'/{a}/odom',
                                      lambda msg, a=a: self._on_odom(a, msg), qos.SENSOR)
             for a in self._agents]
        self._board_timer = self.create_timer(BOARD_PERIOD, self._check_board)

    def _t(self) -> float:
        return time.monotonic() - self._t0

    @property
    def cancelled(self) -> int:
        """Tasks cancelled on the board (finished, never done)."""
        return int(self._board().counts()['cancelled'])

    def _on_alloc(self, msg):
        alloc = list(msg.data)
        self.allocations.append(alloc)
        if alloc == self._alloc or len(alloc) != len(self._agents):
            return
        self._alloc = alloc
        text = ', '.join(f'{a} -> {"none" if j < 0 else f"task {j}"}'
                         for a, j in zip(self._agents, alloc))
        self._echo(f'[{self._t():6.2f} s] allocation: {text}')

    def _check_board(self):
        board = self._board()
        done = board.done
        for j in np.flatnonzero(done):
            if int(j) in self._done:
                continue
            self._done.add(int(j))
            agent = board.record(int(j)).completed_by
            self.completed.append((int(j), agent, self._t()))
            self._echo(f'[{self._t():6.2f} s] task {j} done' + (f' by {agent}' if agent else ''))
        if board.complete and not self.finished.done():
            self.complete_at = time.monotonic()
            self.finished.set_result(True)

    def _on_odom(self, agent, msg):
        p = msg.pose.pose.position
        self.trajectories[agent].append((p.x, p.y))


def write_png(result: MissionResult, path) -> Path:
    """Write the trajectories of the agents and the tasks as a PNG (the shared mission figure)."""
    # Deferred on purpose: matplotlib takes over a second to import and only the PNG needs it.
    from mission_planner.mission_figure import mission_title, save_mission_png

    task_xy = np.asarray(result.task_xy, dtype=float).reshape(-1, 2)
    done_tasks = {j for j, _, _ in result.completed}
    done = [j in done_tasks for j in range(len(task_xy))]
    title = mission_title(result.steps, result.complete, result.seconds)
    return save_mission_png(path, result.trajectories, task_xy, done, title, grid=result.grid,
                            completed=[(j, agent) for j, agent, _ in result.completed])


def summary_lines(result: MissionResult) -> list:
    lines = []
    m = len(result.task_xy)
    # Cancelled tasks are finished, never done: counted apart.
    cancelled = f', {result.cancelled} cancelled' if result.cancelled else ''
    if result.stopped_by and not result.complete:
        lines.append(f'mission stopped by {result.stopped_by} after {result.seconds:.2f} s: '
                     f'{len(result.completed)}/{m} tasks done{cancelled}, '
                     f'{result.steps} decision steps')
    elif result.complete:
        tasks = (f'{len(result.completed)} done, {result.cancelled} cancelled of {m} tasks'
                 if result.cancelled else f'{m} tasks')
        lines.append(f'mission complete: {tasks} in {result.seconds:.2f} s, '
                     f'{result.steps} decision steps at {result.decision_rate:g} Hz '
                     f'({result.decisions} decisions, {result.event_decisions} event-driven, '
                     f'{result.allocation_changes} allocation changes), policy {result.policy}')
    else:
        lines.append(f'mission NOT complete after {result.seconds:.2f} s: '
                     f'{len(result.completed)}/{m} tasks done{cancelled}, '
                     f'{result.steps} decision steps')
    for agent in result.agents:
        did = [f'task {j} ({t:.2f} s)' for j, a, t in result.completed if a == agent]
        lines.append(f'  {agent}: {", ".join(did) if did else "no task"}')
    return lines


def _short(policy: str) -> str:
    return Path(policy).name if policy.endswith('.npz') else policy


#: What keeps the stack from starting: reported as one line, without a traceback.
STARTUP_ERRORS = (PlannerStartupError, MissionError, StoreError, ParameterException, ValueError,
                  RclError)


@dataclass
class Stack:
    """The nodes of one mission in one context (see :func:`create_stack`).

    :ivar finished: done once every task is done or the planner stopped.
    :ivar planner_created: ``time.time()`` when the planner (and its decision timer) was made.
    """

    context: Context
    nodes: list
    mission: Mission
    agents: tuple
    planner: Planner
    monitor: MissionMonitor
    finished: Future
    planner_created: float


def create_stack(context, echo=None, argv=()) -> Stack:
    """Create the task server, one agent per name, the planner and a monitor in ``context``.

    Parameters come from the context's ROS arguments, ``-p NAME:=[]`` in ``argv`` included
    (:func:`~mission_common.node_main.empty_list_overrides`: rcl would let an earlier params
    file win). On an error the nodes already made are destroyed and the error is raised again
    (one of :data:`STARTUP_ERRORS` for bad input, a mission without tasks included).
    """
    nodes = []
    try:
        server = TaskServer(context=context,
                            parameter_overrides=empty_list_overrides(argv, 'task_server'))
        nodes.append(server)
        server_cfg = server.config
        # On a map the server's random mission is drawn on free cells: take the server's own.
        mission = server.board.mission if server.map_grid is not None else \
            build_mission(server_cfg)
        if not mission.tasks:
            source = (f'mission_file {server_cfg.mission_file}' if server_cfg.mission_file
                      else f'random_tasks:={server_cfg.random_tasks}')
            raise MissionError(f'the mission has no tasks ({source}): nothing to do')
        agents = agent_names(server_cfg.agents)
        for i, name in enumerate(agents):
            nodes.append(Agent(context=context, namespace=f'/{name}',
                               cli_args=['--ros-args', '-r', 'allocations:=/allocations',
                                         '-r', 'map:=/map'],
                               parameter_overrides=[*empty_list_overrides(argv, 'agent'),
                                                    *agent_overrides(mission, i,
                                                                     server_cfg.seed)]))
        planner = Planner(context=context,
                          parameter_overrides=empty_list_overrides(argv, 'planner'))
        nodes.append(planner)
        planner_created = time.time()
        monitor = MissionMonitor(agents, lambda: server.board, echo=echo, context=context)
        nodes += [monitor, *start_dashboard(monitor, context, argv)]
    except BaseException:
        for node in reversed(nodes):
            node.destroy_node()
        raise
    finished = Future()
    for f in (monitor.finished, planner.finished):
        f.add_done_callback(lambda _f: finished.done() or finished.set_result(True))
    return Stack(context, nodes, mission, agents, planner, monitor, finished, planner_created)


@contextmanager
def running_stack(args, executor: str = 'single', echo=None):
    """Yield ``(stack, executor)``: the stack in a fresh context initialised with ``args``.

    The executor holds every node of the stack. Afterwards (also after an error) the executor,
    the nodes and the context are shut down, in that order, and the default log level is what
    it was (``--log-level`` in ``args`` sets it for the whole process, not only this context).
    """
    context = Context()
    log_level = get_logger_level('')
    init_without_signals(args, context)
    nodes, spinner = [], None
    try:
        stack = create_stack(context, echo, args)
        nodes = stack.nodes
        spinner = make_executor(executor, context)
        for node in nodes:
            spinner.add_node(node)
        yield stack, spinner
    finally:
        if spinner is not None:
            spinner.shutdown()
        for node in reversed(nodes):
            node.destroy_node()
        rclpy.try_shutdown(context=context)
        set_logger_level('', log_level)


def mission_result(stack: Stack, stopped_by: str = '') -> MissionResult:
    """Summarise what the stack's mission did.

    Exit code 0 complete (or ``stopped_by`` a signal), 1 not yet, 2 the planner stopped.
    """
    planner, monitor, core = stack.planner, stack.monitor, stack.planner.core
    complete = monitor.finished.done()
    end = monitor.complete_at if complete else time.monotonic()
    start = core.first_decision_at if core.first_decision_at is not None else end
    code = EXIT_OK if complete or stopped_by else EXIT_TIMEOUT
    return MissionResult(
        exit_code=EXIT_STARTUP if planner.failed else code, stopped_by=stopped_by,
        complete=complete, steps=core.counters['mission_steps'],
        seconds=end - start, decisions=core.counters['decisions'],
        event_decisions=core.counters['event_decisions'],
        allocation_changes=core.counters['allocation_changes'],
        greedy_fallbacks=core.counters['greedy_fallbacks'],
        decision_rate=planner.config.decision_rate,
        policy=_short(planner.policy_description()),
        agents=stack.agents,
        task_xy=stack.mission.task_arrays().xy if core.snapshot is None else core.snapshot.xy,
        completed=list(monitor.completed), allocations=list(monitor.allocations),
        cancelled=monitor.cancelled,
        trajectories={a: list(xy) for a, xy in monitor.trajectories.items()},
        # A planner that stopped has logged its one-line reason already.
        error='', grid=stack.nodes[0].map_grid)


def run_mission(ros_args=(), *, timeout: float = 120.0, executor: str = 'single',
                echo=print, params_file=None, verbose: bool = False,
                stop=None) -> MissionResult:
    """Run the stack in this process until the mission is complete, ``timeout`` (s) or ``stop``.

    :param ros_args: ROS arguments for every node (``['--ros-args', '-p', 'seed:=3']``), applied
        after ``params_file`` (default ``config/mission.yaml``).
    :param echo: called with each progress line (None = quiet).
    :param verbose: keep the nodes' INFO log lines (else warnings and errors only).
    :param stop: a :class:`~mission_common.node_main.StopSignals`: a signal ends the run (the
        result says which); None = no signal handling here.
    """
    params_file = find_config('mission.yaml') if params_file is None else Path(params_file)
    quiet = [] if verbose else ['--log-level', 'warn']
    args = ['mission', '--ros-args', *quiet, '--params-file', str(params_file), *ros_args]
    try:
        with running_stack(args, executor, echo) as (stack, spinner):
            try:
                spin_until_done(spinner, stack.finished, stack.context,
                                deadline=time.monotonic() + timeout, stop=stop)
            except ExternalShutdownException:
                pass
            return mission_result(stack, stop.name if stop is not None else '')
    except STARTUP_ERRORS as exc:
        return MissionResult(EXIT_STARTUP, error=str(exc))


def usage(prog: str = 'mission') -> str:
    return '\n'.join([
        f'usage: {prog} [--help] [--png PATH] [--timeout S] [--executor {{{",".join(EXECUTORS)}}}]'
        ' [--quiet] [--verbose] [--ros-args -p NAME:=VALUE --params-file FILE ...]',
        '',
        'Runs the whole stack in one process (task server, one agent per name, planner) on',
        'the default mission of config/mission.yaml: a seeded random 2-agent x 3-task mission',
        'decided by the shipped policy. Prints allocation changes and completed tasks, then a',
        'summary; writes a PNG of the trajectories; exits 0 when every task is done or',
        'SIGINT / SIGTERM stopped it (summary printed), 1 on timeout, 2 on a startup error.',
        '--ros-args apply to every node, after (winning over)',
        f'{find_config("mission.yaml")}; e.g. -p seed:=3, -p policy:=greedy,',
        '-p random_tasks:=2, -p dashboard:=true (the web dashboard), --params-file my.yaml.',
        '',
        'options:',
        '  --png PATH     trajectories figure (default ./mission.png; "" = none)',
        '  --timeout S    give up after S seconds (default 120)',
        '  --executor E   rclpy executor: single (default) or events',
        '  --quiet        no progress lines, only the summary',
        "  --verbose      the nodes' INFO log lines too",
    ])


def add_options(parser) -> None:
    parser.add_argument('--png', default='mission.png')
    parser.add_argument('--timeout', type=float, default=120.0)
    parser.add_argument('--executor', choices=EXECUTORS, default='single')
    parser.add_argument('--quiet', action='store_true')
    parser.add_argument('--verbose', action='store_true')


def main(args=None, stop=None):
    """Run ``mission`` (``stop``: the entry point's StopSignals, see mission_common.node_main)."""
    with contextlib.nullcontext(stop) if stop is not None else StopSignals() as stop:
        parsed = parse_command_line(args, 'mission', usage, add_options)
        if not isinstance(parsed, CommandLine):
            return parsed
        return _main(parsed, stop)


def _main(parsed, stop) -> int:
    opts = parsed.options
    os.environ.setdefault('MPLBACKEND', 'Agg')
    result = run_mission(parsed.ros_args, timeout=opts.timeout, executor=opts.executor,
                         echo=None if opts.quiet else lambda line: print(line, flush=True),
                         verbose=opts.verbose, stop=stop)
    if result.exit_code == EXIT_STARTUP:
        if result.error:
            print(f'{parsed.prog}: {result.error}', file=sys.stderr)
        return EXIT_STARTUP
    for line in summary_lines(result):
        print(line, flush=True)
    if opts.png:
        print(f'trajectories: {write_png(result, opts.png)}', flush=True)
    return result.exit_code


if __name__ == '__main__':
    sys.exit(main())
