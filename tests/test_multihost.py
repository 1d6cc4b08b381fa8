"""Multi-host missions: the task server and planner on one host, each agent on its own.

Hosts are network namespaces on one bridge (``tests/netns_hosts.py``): every node runs as
``python -m <module> --ros-args ...`` inside its host, DDS goes over UDP on that bridge only,
with a ROS_DOMAIN_ID this run owns. The test process stays in the root namespace and never joins
the DDS traffic: a probe process inside the server's host writes what it receives (task status,
allocations, the planner's diagnostics) to a JSON-lines file the test reads as it grows, and the
task server's SQLite database (``-p database:=...``) is read at the end.

Cases: (a) discovery by multicast (simple discovery over the bridge); (b) discovery through a
Fast DDS discovery server on the server's host, with multicast made impossible on every host;
(c) an agent host's link goes down mid-mission: the planner drops the agent after
``odom_timeout`` and its task goes to the other agent; the link comes back and the agent is
allocated again; the mission completes. In every case each task ends done and none that was done
is ever reported open again.
"""

from pathlib import Path
import subprocess
import time

import pytest

from mission_common.mission import AgentSpec, Coupling, Mission, save_mission, TaskSpec
from mission_planner.learning.policy_file import DEFAULT_ENCODING, shipped_policy_path
from netns_hosts import (
    DISCOVERY_PORT,
    discovery_server_command,
    host_environment,
    netns_unavailable,
    NetnsError,
    Network,
    owned_domain_id,
    ProbeLog,
    Processes,
    SPDP_GROUP,
)
from ros_helpers import NODE_MODULES
from task_server.store import MissionStore

NETNS_HOSTS = Path(__file__).resolve().with_name('netns_hosts.py')
AGENTS = ('robot1', 'robot2')
DONE = 2
#: Seconds for the processes to start and discover each other (imports on a busy 2-core host).
START_TIMEOUT = 30.0
MISSION_TIMEOUT = 30.0
DECISION_PERIOD = 0.5
ODOM_TIMEOUT = 1.0
#: Scheduling and delivery slack on a loaded 2-core machine (s).
SLACK = 1.0
#: Pause between two reads of the probe's file (s).
POLL_PERIOD = 0.05
#: The shipped 2 x 3 policy decides the spread mission (greedy where none is shipped).
POLICY = 'learned' if shipped_policy_path(len(AGENTS), 3, DEFAULT_ENCODING) else 'greedy'


def spread_mission() -> Mission:
    """Return 2 agents in opposite corners of the 4 m world and 3 tasks: each agent has one."""
    return Mission(
        agents=(AgentSpec('robot1', 0.5, 0.5, 1.48), AgentSpec('robot2', 3.5, 3.5, 1.48)),
        tasks=(TaskSpec('south_west', 1.0, 0.8, radius=0.05),
               TaskSpec('north_east', 3.0, 3.2, radius=0.05),
               TaskSpec('north_west', 0.8, 3.4, radius=0.05)),
        world_size=4.0)


def link_down_mission() -> Mission:
    """Return a mission whose first task, 3 s of dwell, only robot1 starts.

    ``shared`` (either agent) is next to robot1; ``north_west`` and ``north`` forbid robot2, which
    thus has nothing to do (it wanders) until robot1 drops out and ``shared`` goes to it.
    """
    only_robot1 = Coupling(forbidden=('robot2',))
    return Mission(
        agents=(AgentSpec('robot1', 0.5, 0.5, 1.48), AgentSpec('robot2', 3.5, 0.5, 1.48)),
        tasks=(TaskSpec('shared', 1.0, 1.0, radius=0.05, dwell=3.0),
               TaskSpec('north_west', 0.5, 3.5, radius=0.05, dwell=0.5, coupling=only_robot1),
               TaskSpec('north', 1.5, 3.5, radius=0.05, dwell=0.5, coupling=only_robot1)),
        world_size=4.0)


class MultiHostMission:
    """Task server, planner and probe on host ``server``; each agent on the host of its name.

    :param discovery_server: run a Fast DDS discovery server on ``server`` and point every
        process at it (``ROS_DISCOVERY_SERVER``); else simple discovery (multicast).
    :param planner_args: extra ``--ros-args`` of the planner.
    """

    def __init__(self, network: Network, procs: Processes, workdir: Path, mission: Mission, *,
                 discovery_server=False, planner_args=()):
        self.network, self.procs, self.mission = network, procs, mission
        self.workdir = Path(workdir)
        self.mission_file = self.workdir / 'mission.yaml'
        save_mission(mission, self.mission_file)
        self.database = self.workdir / 'mission.db'
        self.server = network.add_host('server')
        self.agent_hosts = {a.name: network.add_host(a.name) for a in mission.agents}
        self.discovery_server = discovery_server
        address = f'{self.server.address}:{DISCOVERY_PORT}' if discovery_server else ''
        self.env = host_environment(owned_domain_id(), address)
        self.planner_args = list(planner_args)
        self.probe = ProbeLog(self.workdir / 'probe.jsonl')
        self._probe_proc = None

    @property
    def names(self) -> list[str]:
        return [a.name for a in self.mission.agents]

    @property
    def n_tasks(self) -> int:
        return len(self.mission.tasks)

    def _node(self, name, host, module, args):
        agents = f'agents:=[{",".join(self.names)}]'
        self.procs.start_python(name, host, ['-m', module, '--ros-args', '-p', agents, *args],
                                self.env)

    def start(self, lead: str = '') -> None:
        """Start the server host's processes, wait until the probe sees them, start the agents.

        The mission starts with the agents' first odometry, so the probe sees it from its start.

        :param lead: an agent to start first, alone: the others start once the planner has its
            odometry (so it is allocated first, however long discovery takes).
        """
        if self.discovery_server:
            self.procs.start('discovery_server', self.server,
                             discovery_server_command(self.server.address), self.env)
        self._probe_proc = self.procs.start_python(
            'probe', self.server, [str(NETNS_HOSTS), 'probe', str(self.probe.path)], self.env)
        timeout = ('-p', f'odom_timeout:={ODOM_TIMEOUT}')
        self._node('task_server', self.server, NODE_MODULES['task_server'],
                   ['-p', f'mission_file:={self.mission_file}', '-p', f'database:={self.database}',
                    *timeout])
        self._node('planner', self.server, NODE_MODULES['planner'],
                   ['-p', f'decision_rate:={1 / DECISION_PERIOD}', *timeout,
                    *self.planner_args])
        self.wait(lambda: self.status() is not None and any(
            int(v.get('tasks', -1)) == self.n_tasks for _, v in self.probe.planner),
            START_TIMEOUT, 'task status and a planner that has the tasks, seen by the probe')
        order = sorted(range(len(self.names)), key=lambda i: self.names[i] != lead)
        for i in order:
            spec = self.mission.agents[i]
            t = time.monotonic()
            self._node(spec.name, self.agent_hosts[spec.name], NODE_MODULES['agent'],
                       ['-r', f'__ns:=/{spec.name}', '-r', 'allocations:=/allocations',
                        '-p', f'start_x:={spec.x!r}', '-p', f'start_y:={spec.y!r}',
                        '-p', f'seed:={i}'])
            if spec.name == lead:
                self.wait(lambda: self.planner_lists('available', lead, t), START_TIMEOUT,
                          f'the planner getting odometry from {lead}')

    # -- observation -----------------------------------------------------------------------

    def wait(self, condition, timeout_sec: float, what: str) -> None:
        """Read the probe's file until ``condition()``; fail naming ``what`` after the timeout.

        Between reads it waits on the probe process (``POLL_PERIOD``), whose exit fails the
        test at the next check like any other process's.
        """
        deadline = time.monotonic() + timeout_sec
        while True:
            self.probe.poll()
            self.procs.check_alive()
            if condition():
                return
            if time.monotonic() > deadline:
                pytest.fail(f'timed out ({timeout_sec} s) waiting for {what}; status '
                            f'{self.status()}, allocations {self.alloc()}\n{self.procs.tail()}')
            try:
                self._probe_proc.wait(timeout=POLL_PERIOD)
            except subprocess.TimeoutExpired:
                pass

    def status(self):
        return ProbeLog.last(self.probe.status)

    def alloc(self):
        return ProbeLog.last(self.probe.alloc)

    def done(self) -> bool:
        return self.status() == [DONE] * self.n_tasks

    def wait_done(self) -> None:
        self.wait(self.done, MISSION_TIMEOUT, 'every task done')

    def planner_lists(self, key: str, agent: str, since: float) -> list[float]:
        """Return the times from ``since`` when the planner's ``key`` listed ``agent``."""
        return [at for at, v in ProbeLog.since(self.probe.planner, since)
                if agent in v.get(key, '').split()]

    def records(self):
        with MissionStore(str(self.database)) as store:
            return store.tasks(), store.start_time()


@pytest.fixture
def hosts(tmp_path):
    """Yield a factory of one :class:`MultiHostMission`; stop it and delete its hosts after.

    Skips when network namespaces cannot be made here (not root, no ``ip``, no netns).
    """
    reason = netns_unavailable()
    if reason:
        pytest.skip(reason)
    try:
        network = Network()
    except NetnsError as exc:
        pytest.skip(f'cannot build a test network: {exc}')
    procs = Processes(tmp_path)
    try:
        yield lambda mission, **kwargs: MultiHostMission(network, procs, tmp_path, mission,
                                                         **kwargs)
    finally:
        try:
            procs.stop()
        finally:
            network.close()


def check_mission_complete(stack: MultiHostMission):
    """Check every task is done, none reopened, none dual-allocated; return the stored records."""
    assert stack.done(), stack.status()
    done_since = {}
    for at, status in stack.probe.status:
        assert len(status) == stack.n_tasks, status
        for j, s in enumerate(status):
            if j in done_since:
                assert s == DONE, (f'task {j}, done since {done_since[j]:.2f}, reported {s} '
                                   f'at {at:.2f}')
            elif s == DONE:
                done_since[j] = at
    for _, alloc in stack.probe.alloc:
        taken = [j for j in alloc if j >= 0]
        assert len(alloc) == len(AGENTS) and len(taken) == len(set(taken)), alloc
    records, t0 = stack.records()
    assert len(records) == stack.n_tasks and all(r.done for r in records), records
    assert {r.completed_by for r in records} <= set(AGENTS), records
    return records, t0


def check_every_agent_took_part(stack: MultiHostMission, records) -> None:
    """Check each agent was allocated and completed a task (odometry and goals got across)."""
    for i, name in enumerate(AGENTS):
        assert any(a[i] >= 0 for _, a in stack.probe.alloc), f'{name} never allocated'
    assert {r.completed_by for r in records} == set(AGENTS), records


@pytest.mark.slow
@pytest.mark.multiprocess
def test_mission_across_hosts_with_multicast_discovery(hosts):
    stack = hosts(spread_mission(), planner_args=('-p', f'policy:={POLICY}'))
    stack.start()
    stack.wait_done()
    records, _ = check_mission_complete(stack)
    check_every_agent_took_part(stack, records)
    # Simple discovery: every host joined the SPDP multicast group on its bridge link.
    for host in stack.network.hosts.values():
        assert SPDP_GROUP in stack.network.multicast_groups(host), host


@pytest.mark.slow
@pytest.mark.multiprocess
def test_mission_across_hosts_through_a_discovery_server(hosts):
    stack = hosts(spread_mission(), discovery_server=True,
                  planner_args=('-p', f'policy:={POLICY}'))
    # No host can receive multicast: only the discovery server can introduce the nodes.
    for host in stack.network.hosts.values():
        stack.network.block_multicast(host)
    stack.start()
    stack.wait_done()
    records, _ = check_mission_complete(stack)
    check_every_agent_took_part(stack, records)
    for host in stack.network.hosts.values():
        assert SPDP_GROUP not in stack.network.multicast_groups(host), host


@pytest.mark.slow
@pytest.mark.multiprocess
def test_agent_host_link_down_then_back(hosts):
    stack = hosts(link_down_mission(), planner_args=('-p', 'policy:=greedy'))
    victim, shared = stack.agent_hosts['robot1'], 0
    stack.start(lead='robot1')
    # robot1 is allocated the shared task at once (robot2 may not be up yet): cut its link
    # before it has done much of the dwell (it earns dwell up to odom_timeout after that).
    stack.wait(lambda: stack.alloc() is not None and stack.alloc()[0] == shared
               and stack.status()[shared] != DONE, START_TIMEOUT, 'robot1 on the shared task')
    t_down = time.monotonic()
    stack.network.set_link(victim, up=False)

    def dropped_at():
        return next((at for at, a in ProbeLog.since(stack.probe.alloc, t_down) if a[0] == -1),
                    None)

    stack.wait(lambda: dropped_at() is not None and stack.planner_lists(
        'unavailable', 'robot1', t_down), ODOM_TIMEOUT + DECISION_PERIOD + 10.0,
        'robot1 unavailable and dropped from the allocations')
    released = dropped_at() - t_down
    assert ODOM_TIMEOUT - 0.1 <= released <= ODOM_TIMEOUT + DECISION_PERIOD + SLACK, released
    # Its task goes to robot2 (as soon as robot2 is up: started after robot1).
    stack.wait(lambda: any(a[1] == shared for _, a in ProbeLog.since(stack.probe.alloc, t_down)),
               START_TIMEOUT, 'the shared task allocated to robot2')
    assert stack.status()[shared] != DONE, 'the shared task was done before robot2 took it'

    t_up, wall_up = time.monotonic(), time.time()
    stack.network.set_link(victim, up=True)
    outage = ProbeLog.since(stack.probe.alloc, t_down + released)
    assert all(a[0] == -1 for at, a in outage if at < t_up), outage
    stack.wait(lambda: stack.planner_lists('available', 'robot1', t_up) and any(
        a[0] >= 0 for _, a in ProbeLog.since(stack.probe.alloc, t_up)), 10.0,
        'robot1 available and allocated again')
    stack.wait_done()
    records, t0 = check_mission_complete(stack)
    # robot1's own tasks were all done after it came back (robot2 may do none of them).
    for r in records[1:]:
        assert r.completed_by == 'robot1' and t0 + r.completed_at >= wall_up, r
