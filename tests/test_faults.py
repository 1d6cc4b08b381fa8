"""Faults: agent loss, planner restart, task-server restart; parameter refusal.

The fault scenarios run every node in its own process (``python -m <module> --ros-args ...``,
from the source tree) and watch the mission through a probe node in the test process: task status
and allocations with their arrival times. The faults are SIGKILLs, the way a crash or an OOM kill
ends a process, never a clean shutdown (at teardown every process left is stopped with SIGINT,
then SIGKILL). The scenario functions return what they observed, so ``bench/bench_faults.py``
runs the same scenarios repeatedly.
"""

from collections import Counter
from dataclasses import dataclass, field
import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray
import numpy as np
import pytest
from rclpy.parameter import Parameter
from std_msgs.msg import Int32MultiArray, UInt8MultiArray

from agent_sim.agent_node import Agent
from mission_common import qos
from mission_common.mission import random_mission, save_mission
from mission_planner.learning.policy_file import DEFAULT_ENCODING, shipped_policy_path
from ros_helpers import child_env, NODE_MODULES, spin_until, stop_processes
from task_server.store import MissionStore
from task_server.task_server_node import TaskServer

ROOT = Path(__file__).resolve().parents[1]

AGENTS = ('robot1', 'robot2')
DONE = 2
#: Seconds a child process may take to start and publish (imports on a busy 2-core machine).
START_TIMEOUT = 30.0
MISSION_TIMEOUT = 40.0


@dataclass
class Timeline:
    """Messages of one topic with their arrival times (``time.monotonic``)."""

    times: list = field(default_factory=list)
    values: list = field(default_factory=list)

    def add(self, value):
        self.times.append(time.monotonic())
        self.values.append(value)

    @property
    def last(self):
        return self.values[-1] if self.values else None

    def since(self, t):
        return [(at, v) for at, v in zip(self.times, self.values) if at >= t]

    def at(self, t):
        """Return the last value that arrived by ``t`` (None before the first)."""
        return next((v for at, v in zip(reversed(self.times), reversed(self.values))
                     if at <= t), None)


class Stack:
    """Task server, agents and planner in their own processes, watched by ``probe``.

    :param planner_args: extra ``--ros-args`` for the planner (e.g. ``-p odom_timeout:=1.0``).
    """

    def __init__(self, executor, probe, workdir: Path, *, seed=0, n_tasks=3,
                 planner_args=()):
        self.executor = executor
        self.probe = probe
        self.workdir = Path(workdir)
        self.mission = random_mission(np.random.default_rng(seed), len(AGENTS), n_tasks,
                                      world_size=4.0, radius=0.05, agent_names=list(AGENTS))
        self.mission_file = self.workdir / 'mission.yaml'
        save_mission(self.mission, self.mission_file)
        self.database = str(self.workdir / 'mission.db')
        self.planner_args = list(planner_args)
        self.procs = {}
        self.logs = {}
        self.starts = Counter()
        self._graph_topics = (('/tasks/status', 'task_server'), ('/allocations', 'planner'))
        self._baseline = {t: probe.count_publishers(t) for t, _ in self._graph_topics}
        #: publishers of ours besides the nodes (topic -> count), for check_graph
        self.extra_publishers = {}
        self.status = Timeline()
        self.alloc = Timeline()
        self.poses = Timeline()
        self._subs = [
            probe.create_subscription(UInt8MultiArray, '/tasks/status',
                                      lambda m: self.status.add(list(bytes(m.data))),
                                      qos.LATCHED),
            probe.create_subscription(Int32MultiArray, '/allocations',
                                      lambda m: self.alloc.add(list(m.data)), qos.LATCHED),
            probe.create_subscription(PoseArray, '/tasks/poses',
                                      lambda m: self.poses.add(len(m.poses)), qos.LATCHED),
            probe.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics,
                                      qos.RELIABLE),
        ]
        self.planner_diag = Timeline()

    def _on_diagnostics(self, msg):
        for status in msg.status:
            if status.name.startswith('planner'):
                self.planner_diag.add({kv.key: kv.value for kv in status.values})

    # -- processes -------------------------------------------------------------------------

    def node_args(self, name):
        agents = f'agents:=[{",".join(AGENTS)}]'
        if name == 'task_server':
            return ['-p', agents, '-p', f'mission_file:={self.mission_file}',
                    '-p', f'database:={self.database}']
        if name == 'planner':
            return ['-p', agents, *self.planner_args]
        i = AGENTS.index(name)
        spec = self.mission.agents[i]
        return ['-r', f'__ns:=/{name}', '-r', 'allocations:=/allocations', '-p', agents,
                '-p', f'start_x:={spec.x!r}', '-p', f'start_y:={spec.y!r}', '-p', f'seed:={i}']

    def start(self, name, preexec_fn=None):
        """Start ``name`` (``task_server``, ``planner`` or an agent name) in a new process.

        :param preexec_fn: run in the child before it execs (e.g. to make it inherit SIG_IGN).
        """
        assert name not in self.procs, name
        module = NODE_MODULES.get(name, NODE_MODULES['agent'])
        self.starts[name] += 1
        log = self.workdir / f'{name}.{len(self.logs.get(name, []))}.log'
        self.logs.setdefault(name, []).append(log)
        with open(log, 'w') as out:
            self.procs[name] = subprocess.Popen(
                [sys.executable, '-m', module, '--ros-args', *self.node_args(name)],
                env=child_env(), stdin=subprocess.DEVNULL, stdout=out,
                stderr=subprocess.STDOUT, preexec_fn=preexec_fn)

    def start_all(self, preexec_fn=None, together=False):
        """Start the task server and the planner, then, once the probe sees both, the agents.

        The mission starts when the planner gets the agents' odometry, so the probe's
        timelines cover it from its start (discovery of a new process can take a second here).

        :param together: start the agents at once too (the timelines may miss the start).
        """
        for name in ('task_server', 'planner'):
            self.start(name, preexec_fn)
        if not together:
            self.wait(lambda: None not in (self.status.last, self.poses.last, self.alloc.last),
                      START_TIMEOUT, 'task server and planner')
        for name in AGENTS:
            self.start(name, preexec_fn)

    def kill(self, name):
        """SIGKILL ``name`` and reap it."""
        proc = self.procs.pop(name)
        proc.send_signal(signal.SIGKILL)
        assert proc.wait(timeout=10) == -signal.SIGKILL, f'{name} had already exited'

    def alive(self):
        """Names whose process still runs (a crashed one is reported by ``check_alive``)."""
        return [n for n, p in self.procs.items() if p.poll() is None]

    def check_alive(self):
        dead = {n: p.returncode for n, p in self.procs.items() if p.poll() is not None}
        assert not dead, f'processes exited: {dead}\n{self.log_tail()}'
        self.check_graph()

    def check_graph(self):
        """Fail at once if nodes of another run share the domain (mixed-up timelines).

        A killed process's endpoints stay in the graph until their lease expires, so each start
        of the task server or the planner may account for one publisher, and so may what was
        there when this stack was made (a previous run's killed processes).
        """
        for topic, name in self._graph_topics:
            count = self.probe.count_publishers(topic)
            allowed = (self.starts[name] + self.extra_publishers.get(topic, 0)
                       + self._baseline[topic])
            assert count <= allowed, (
                f'{count} publishers of {topic}, expected at most {allowed}: another run uses '
                f'ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID", "0")}')

    def close(self):
        """Stop every process: SIGINT (a clean exit leaves no stale endpoints), then SIGKILL."""
        stop_processes([self.procs.pop(name) for name in list(self.procs)])
        for sub in self._subs:
            self.probe.destroy_subscription(sub)
        self._subs = []

    def log_tail(self, lines=15):
        out = []
        for name, files in self.logs.items():
            for f in files:
                text = f.read_text(errors='replace').splitlines() if f.exists() else []
                out.append(f'--- {f.name}\n' + '\n'.join(text[-lines:]))
        return '\n'.join(out)

    # -- observation -----------------------------------------------------------------------

    def wait(self, condition, timeout_sec, what):
        """Spin the probe until ``condition()``; fail with ``what`` and the logs otherwise."""
        def check():
            self.check_alive()
            return condition()

        assert spin_until(self.executor, check, timeout_sec, 0.02), (
            f'timed out ({timeout_sec} s) waiting for {what}; status {self.status.last}, '
            f'allocations {self.alloc.last}\n{self.log_tail()}')

    @property
    def n_tasks(self):
        return len(self.mission.tasks)

    def done(self):
        return self.status.last is not None and self.status.last == [DONE] * self.n_tasks

    def wait_started(self) -> float:
        """Wait for the first allocation of an agent; return when the probe got it."""
        self.wait(lambda: any(self.allocated_at()), START_TIMEOUT, 'a first allocation')
        return self.allocated_at()[0]

    def allocated_at(self):
        return [at for at, a in zip(self.alloc.times, self.alloc.values) if max(a) >= 0]

    def wait_done(self, timeout_sec=MISSION_TIMEOUT):
        self.wait(self.done, timeout_sec, 'every task done')

    def records(self):
        with MissionStore(self.database) as store:
            return store.tasks()


@pytest.fixture
def stack(executor, make_node, tmp_path):
    """Yield a :class:`Stack` factory; every process it started is killed at teardown."""
    made = []

    def factory(**kwargs):
        s = Stack(executor, make_node(f'probe{len(made)}'), tmp_path, **kwargs)
        made.append(s)
        return s

    try:
        yield factory
    finally:
        for s in made:
            s.close()


# -- scenarios -------------------------------------------------------------------------------

#: The planner's settings in the scenarios (the defaults of the shipped config).
DECISION_PERIOD = 0.5
ODOM_TIMEOUT = 1.0
#: Scheduling and delivery slack on a loaded 2-core machine (s).
SLACK = 0.5
#: Delivery and processing delay of one message through two nodes to the probe (s).
DELIVERY_SLACK = 0.25
#: The shipped 2 x 3 policy decides (greedy until one is shipped): the same policy must still
#: decide when an agent drops out (the action mask).
POLICY = 'learned' if shipped_policy_path(len(AGENTS), 3, DEFAULT_ENCODING) else 'greedy'
PLANNER_ARGS = ('-p', f'policy:={POLICY}', '-p', f'decision_rate:={1 / DECISION_PERIOD}',
                '-p', f'odom_timeout:={ODOM_TIMEOUT}')


#: Tasks of the planner-restart scenario: enough that more are open than agents at the kill.
RESTART_TASKS = len(AGENTS) + 2


@dataclass
class FaultResult:
    """What a fault scenario observed (``lost``: tasks not done at the end).

    ``held``: the scenario's own checks held (one that measures rather than asserts says so).
    """

    fault: str
    complete: bool
    lost: int
    seconds: float
    notes: dict = field(default_factory=dict)
    held: bool = True

    @property
    def survived(self) -> bool:
        return self.complete and self.lost == 0 and self.held


def _open_tasks(status):
    """Return the open tasks of a status vector (none before the first status arrived)."""
    return [j for j, s in enumerate(status or ()) if s != DONE]


def midway(status) -> bool:
    """Return whether a task is done and another open (False before the first status)."""
    return status is not None and DONE in status and bool(_open_tasks(status))


def agent_kill(stack: Stack, victim=None) -> FaultResult:
    """Kill ``victim`` while it is allocated to an open task; the others must finish.

    ``victim`` None: the first agent seen on an open task (waiting for one given agent can
    outlast a short mission that the other agent does alone).
    """
    stack.start_all()
    t_first = stack.wait_started()
    busy_agent = []

    def busy():
        a, st = stack.alloc.last, stack.status.last
        if time.monotonic() <= t_first + 0.3 or len(_open_tasks(st)) < 2:
            return False
        busy_agent[:] = [k for k, name in enumerate(AGENTS)
                         if victim in (None, name) and a[k] >= 0 and st[a[k]] != DONE][:1]
        return bool(busy_agent)

    stack.wait(busy, MISSION_TIMEOUT, f'{victim or "an agent"} allocated to an open task')
    i = busy_agent[0]
    victim = AGENTS[i]
    held = stack.alloc.last[i]
    t_kill, wall_kill = time.monotonic(), time.time()
    stack.kill(victim)
    stack.wait_done()
    end = time.monotonic()
    # Unavailable after odom_timeout: allocated to nothing from then on.
    settled = t_kill + ODOM_TIMEOUT + DECISION_PERIOD + SLACK
    late = [a for at, a in stack.alloc.since(settled) if a[i] != -1]
    assert not late, f'{victim} still allocated after its odometry stopped: {late[:3]}'
    released = next((at for at, a in stack.alloc.since(t_kill) if a[i] == -1), None)
    assert released is not None
    records = stack.records()
    with MissionStore(stack.database) as store:
        t0 = store.start_time()
    assert all(r.done for r in records)
    # Every task done after the kill was done by the others (the task it held included).
    for r in records:
        if t0 + r.completed_at > wall_kill + 0.1:
            assert r.completed_by != victim, f'task {r.index} credited to the dead {victim}'
    return FaultResult('agent kill', stack.done(), sum(not r.done for r in records),
                       end - t_kill, {'victim': victim,
                                      'released_after_s': round(released - t_kill, 2),
                                      'task_held': held})


def unallocated_gaps(stack: Stack, since: float, until: float) -> float:
    """Longest time in ``[since, until]`` an open task had no agent while one was free.

    Built from the probe's timelines: between two consecutive messages (allocations or status)
    the state is the last of each.
    """
    events = sorted([(at, 'alloc', v) for at, v in zip(stack.alloc.times, stack.alloc.values)]
                    + [(at, 'status', v) for at, v in zip(stack.status.times,
                                                         stack.status.values)])
    alloc = status = start = None
    longest = 0.0
    for at, kind, value in events:
        if kind == 'alloc':
            alloc = value
        else:
            status = value
        # The state after this event holds from `at` on.
        bad = (alloc is not None and status is not None and -1 in alloc
               and any(j not in alloc for j in _open_tasks(status)))
        at = min(max(at, since), until)
        if bad and start is None:
            start = at
        elif not bad and start is not None:
            longest = max(longest, at - start)
            start = None
    if start is not None:
        longest = max(longest, until - start)
    return longest


def planner_restart(stack: Stack) -> FaultResult:
    """Kill the planner mid-mission, start it again; it must pick the mission up at once.

    The kill comes while more tasks are open than there are agents: one of them has no agent
    whatever the planner allocated last, so the mission cannot end before the planner is back.
    """
    stack.start_all()
    t_first = stack.wait_started()
    stack.wait(lambda: time.monotonic() > t_first + 0.3 and len(_open_tasks(
        stack.status.last)) > len(AGENTS), MISSION_TIMEOUT, 'more open tasks than agents')
    t_kill = time.monotonic()
    stack.kill('planner')
    stack.start('planner')
    t_restart = time.monotonic()
    # Back: the restarted planner has the tasks (latched) and every agent's odometry (new
    # subscriptions of a new process: DDS discovery takes a second or two here). An allocation
    # of it that leaves no open task and no agent free says so too, and can come before its
    # first /diagnostics (once a second) or the end of a short mission.
    def back():
        said = next((at for at, v in stack.planner_diag.since(t_restart)
                     if int(v.get('tasks', -1)) == stack.n_tasks
                     and int(v.get('agents_available', 0)) == len(AGENTS)), None)
        decided = next((at for at, a in stack.alloc.since(t_restart) if sum(
            j >= 0 for j in a) >= min(len(a), len(_open_tasks(stack.status.at(at))))), None)
        return min((t for t in (said, decided) if t is not None), default=None)

    stack.wait(lambda: back() is not None or stack.done(), START_TIMEOUT,
               'the restarted planner with tasks and odometry')
    t_back = back()
    assert t_back is not None, 'the mission completed before the planner was back'
    t_alloc = stack.alloc.since(t_restart)[0][0]
    stack.wait_done()
    end = time.monotonic()
    gap = unallocated_gaps(stack, t_back, end)
    assert gap <= DECISION_PERIOD + DELIVERY_SLACK, (
        f'an open task had no agent while one was free for {gap:.2f} s after the restart')
    # Task poses are published on change only: the planner had them from the latched sample.
    assert not stack.poses.since(t_kill), 'tasks/poses was published again'
    records = stack.records()
    return FaultResult('planner kill/restart', stack.done(), sum(not r.done for r in records),
                       end - t_kill, {'first_allocation_after_s': round(t_alloc - t_kill, 2),
                                      'back_after_s': round(t_back - t_kill, 2),
                                      'longest_unallocated_s': round(gap, 2)})


def task_server_restart(stack: Stack) -> FaultResult:
    """SIGKILL the task server mid-mission, start it on the same database; nothing is lost."""
    stack.start_all()
    stack.wait_started()
    stack.wait(lambda: midway(stack.status.last), MISSION_TIMEOUT, 'a task done and one open')
    seen = list(stack.status.last)
    t_kill = time.monotonic()
    stack.kill('task_server')
    before = stack.records()
    assert len(before) == stack.n_tasks, before
    done_before = [r.done for r in before]
    assert all(done_before[j] for j, v in enumerate(seen) if v == DONE), (seen, done_before)
    assert not all(done_before), 'every task was done before the kill'
    wall_restart = time.time()
    stack.start('task_server')
    t_restart = time.monotonic()
    stack.wait(lambda: stack.status.since(t_restart) and stack.poses.since(t_restart),
               START_TIMEOUT, 'status of the restarted task server')
    # Done stay done, nothing duplicated. (The first status the probe gets may already show
    # tasks the restarted server completed: the agents waited at their goals meanwhile.)
    resumed = stack.status.since(t_restart)[0][1]
    assert all(resumed[j] == DONE for j, done in enumerate(done_before) if done), resumed
    assert [n for _, n in stack.poses.since(t_restart)] == [stack.n_tasks]
    stack.wait_done()
    end = time.monotonic()
    after = stack.records()
    with MissionStore(stack.database) as store:
        t0 = store.start_time()  # node clock (ROS time = system time) of the mission start
    assert len(after) == stack.n_tasks and all(r.done for r in after)
    for b, a in zip(before, after):
        if b.done:  # kept as it was
            assert (a.completed_at, a.completed_by) == (b.completed_at, b.completed_by)
        else:  # open at the kill: completed by the restarted server, on the same clock
            assert t0 + a.completed_at >= wall_restart, (a, wall_restart - t0)
    return FaultResult('task server kill/restart', stack.done(),
                       sum(not r.done for r in after), end - t_kill,
                       {'done_at_kill': sum(done_before)})


@pytest.mark.multiprocess
def test_killed_agent_tasks_are_finished_by_the_others(stack):
    result = agent_kill(stack(planner_args=PLANNER_ARGS))
    assert result.complete and result.lost == 0


@pytest.mark.multiprocess
def test_restarted_planner_recovers_from_latched_topics(stack):
    result = planner_restart(stack(planner_args=PLANNER_ARGS, n_tasks=RESTART_TASKS))
    assert result.complete and result.lost == 0


@pytest.mark.multiprocess
def test_sigkilled_task_server_resumes_the_mission(stack):
    result = task_server_restart(stack(planner_args=PLANNER_ARGS))
    assert result.complete and result.lost == 0


# -- parameter refusal -----------------------------------------------------------------------


def refused(node, name, value):
    """Return why ``node`` refuses ``name := value`` (fail if it is accepted)."""
    before = node.get_parameter(name).value
    result = node.set_parameters([Parameter(name, value=value)])[0]
    assert not result.successful, f'{name} := {value!r} was accepted'
    assert node.get_parameter(name).value == before
    return result.reason



BAD_RATES = [0.0, -1.0, math.nan, math.inf]


def test_task_server_refuses_bad_rates_and_agent_lists(spawn, ros_context):
    server = spawn(TaskServer)
    for name in ('cost_rate', 'max_message_rate', 'max_add_rate', 'odom_timeout'):
        for value in BAD_RATES:
            assert name in refused(server, name, value), (name, value)
    for value in ([], ['robot1'], ['robot1', 'robot1']):
        assert 'read-only' in refused(server, 'agents', value)
    # At startup (`-p agents:=[]`), the reason names the parameter and the problem.
    with pytest.raises(ValueError, match='agents must not be empty'):
        TaskServer(context=ros_context, cli_args=['--ros-args', '-p', 'agents:=[]'])
    assert server.set_parameters([Parameter('max_message_rate', value=50.0)])[0].successful


def test_agent_refuses_bad_speed_rates_and_agent_lists(spawn, ros_context):
    agent = spawn(Agent, namespace='robot1')
    for value in BAD_RATES:
        assert 'speed' in refused(agent, 'speed', value)
        for name in ('odom_rate', 'max_message_rate'):
            assert name in refused(agent, name, value), (name, value)
    for value in ([], ['robot1']):
        assert 'read-only' in refused(agent, 'agents', value)
    with pytest.raises(ValueError, match='agents must not be empty'):
        Agent(context=ros_context, namespace='robot1',
              cli_args=['--ros-args', '-p', 'agents:=[]'])
    assert agent.set_parameters([Parameter('speed', value=0.5)])[0].successful


def test_unallocated_gap_measure():
    """The restart check itself: gaps are measured from the timelines, and only real ones."""
    class Fake:
        n_tasks = 2
        alloc = Timeline([0.0, 1.0, 1.2, 3.0], [[0, 1], [-1, 1], [0, 1], [-1, -1]])
        status = Timeline([0.0, 2.9], [[1, 1], [2, 2]])

    # t 1.0-1.2: task 0 open, robot1 free; from 3.0 every task is done: no gap.
    assert unallocated_gaps(Fake, 0.0, 5.0) == pytest.approx(0.2)
    Fake.status = Timeline([0.0, 4.0], [[1, 1], [2, 2]])
    assert unallocated_gaps(Fake, 0.0, 5.0) == pytest.approx(1.0)  # 3.0 to 4.0
    assert unallocated_gaps(Fake, 1.1, 3.5) == pytest.approx(0.5)
