# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The task server's persistence: the mission log in SQLite and resuming it after a restart.

The fake fleet (``task_server_support``) stands in for the agents and the planner.
"""

from dataclasses import replace
import signal
import subprocess
import sys

from geometry_msgs.msg import PoseArray
import numpy as np
import pytest
from std_msgs.msg import Float32MultiArray, UInt8MultiArray

from mission_common import messages
from mission_common.mission import load_mission
from mission_common.operator_state import CANCELLED, Command
from mission_common.testing import child_env, NODE_MODULES, overrides, spin_until
from task_server.store import MissionStore
from task_server.task_server_node import LOG_SLACK, TaskServer
from task_server_support import (
    costs_of,
    expected_costs,
    FakeFleet,
    latest,
    Operator,
    operator_state,
    status_of,
    wait_status,
    write_mission,
    write_plain_mission,
)


@pytest.fixture
def plain_mission(tmp_path):
    return write_plain_mission(tmp_path)


def stored_tasks(db):
    with MissionStore(db) as store:
        return store.tasks()


def start_task_server(mission_file, db) -> subprocess.Popen:
    """Start a task server on ``db`` in a child process (one a test can SIGKILL)."""
    return subprocess.Popen(
        [sys.executable, '-m', NODE_MODULES['task_server'], '--ros-args', '-p',
         f'mission_file:={mission_file}', '-p', f'database:={db}', '--log-level', 'warn'],
        env=child_env())


def killed(proc) -> None:
    """SIGKILL the task server process ``proc``: no chance to close its database."""
    proc.send_signal(signal.SIGKILL)
    assert proc.wait(timeout=10) == -signal.SIGKILL


def stopped(proc) -> None:
    """Make sure ``proc`` is gone (a test that failed before its kill)."""
    if proc.poll() is None:
        proc.kill()
        proc.wait()


def restarted(spawn, fleet, mission_file, db):
    """Return a task server in this process on ``db``, the fleet's allocations cleared first."""
    fleet.allocate([-1, -1])
    return spawn(TaskServer, parameter_overrides=overrides(mission_file=mission_file,
                                                           database=db))


def test_tasks_add_appends_persists_and_republishes(spawn, executor, make_node, plain_mission,
                                                    tmp_path):
    db = tmp_path / 'mission.db'
    fleet = spawn(FakeFleet, agents=['robot1', 'robot2'], xy=[(0.0, 0.0), (4.0, 4.0)])
    spawn(TaskServer, parameter_overrides=overrides(mission_file=plain_mission,
                                                    database=str(db)))
    probe = make_node('probe')
    assert spin_until(executor, lambda: fleet.add_pub.get_subscription_count() > 0)
    fleet.add_pub.publish(messages.pose_stamped_msg(0.5, 3.5, 'map', probe.get_clock().now()
                                                    .to_msg()))
    poses = latest(executor, probe, PoseArray, 'tasks/poses', lambda m: len(m.poses) == 4)
    assert (poses.poses[3].position.x, poses.poses[3].position.y) == (0.5, 3.5)
    status = wait_status(executor, probe, lambda s: len(s) == 4)
    assert status == [0, 0, 0, 0]
    mission = load_mission(plain_mission)
    mission = mission.with_tasks(mission.tasks + (replace(mission.tasks[0], x=0.5, y=3.5),))
    want = expected_costs(mission, [(0.0, 0.0), (4.0, 4.0)])
    latest(executor, probe, Float32MultiArray, 'tasks/costs',
           lambda m: costs_of(m).shape == (2, 4) and np.allclose(costs_of(m), want))
    with MissionStore(str(db)) as store:
        records = store.tasks()
    assert [r.source for r in records] == ['mission'] * 3 + ['added']
    assert (records[3].spec.x, records[3].spec.y, records[3].spec.radius) == (0.5, 3.5, 0.05)


def test_store_resume_on_a_second_server(spawn, executor, make_node, plain_mission, tmp_path):
    db = str(tmp_path / 'mission.db')
    fleet = spawn(FakeFleet, agents=['robot1', 'robot2'], xy=[(0.0, 0.0), (4.0, 4.0)])
    params = overrides(mission_file=plain_mission, database=db)
    first = spawn(TaskServer, parameter_overrides=params)
    probe = make_node('probe')
    t0 = first.mission_time
    assert spin_until(executor, lambda: fleet.add_pub.get_subscription_count() > 0)
    fleet.add_pub.publish(messages.pose_stamped_msg(0.5, 3.5, 'map',
                                                    probe.get_clock().now().to_msg()))
    wait_status(executor, probe, lambda s: len(s) == 4)
    fleet.allocate([0, -1])
    fleet.xy['robot1'] = (1.0, 1.0)
    assert wait_status(executor, probe, lambda s: s[0] == 2) == [2, 0, 0, 0]
    spawn.stop(first)
    fleet.allocate([-1, -1])

    second = spawn(TaskServer, parameter_overrides=params)
    late = make_node('late_joiner')
    assert second.mission_time >= t0  # the mission clock continues
    assert status_of(latest(executor, late, UInt8MultiArray, 'tasks/status')) == [2, 0, 0, 0]
    assert len(latest(executor, late, PoseArray, 'tasks/poses').poses) == 4
    costs = costs_of(latest(executor, late, Float32MultiArray, 'tasks/costs'))
    assert costs.shape == (2, 4) and not costs[:, 0].any() and costs[:, 1:].all()
    with MissionStore(db) as store:
        assert len(store.tasks()) == 4


@pytest.mark.multiprocess
def test_sigkilled_server_resumes_from_its_database(spawn, executor, make_node, plain_mission,
                                                    tmp_path):
    db = str(tmp_path / 'mission.db')
    proc = start_task_server(plain_mission, db)
    try:
        fleet = spawn(FakeFleet, agents=['robot1', 'robot2'], xy=[(1.0, 1.0), (4.0, 4.0)])
        probe = make_node('probe')
        wait_status(executor, probe, lambda s: s == [0, 0, 0], timeout_sec=15.0)
        fleet.allocate([0, -1])
        assert wait_status(executor, probe, lambda s: s[0] == 2) == [2, 0, 0]
        killed(proc)
    finally:
        stopped(proc)
    server = restarted(spawn, fleet, plain_mission, db)
    assert list(server.task_status) == [2, 0, 0]
    with MissionStore(db) as store:
        records = store.tasks()
    assert len(records) == 3 and records[0].completed_by == 'robot1'


def test_restart_keeps_dwell_and_reopens_tasks_that_were_only_allocated(spawn, executor,
                                                                        make_node, tmp_path):
    db = str(tmp_path / 'mission.db')
    path = write_mission(tmp_path / 'dwell.yaml',
                         [{'name': 'robot1', 'x': 1.0, 'y': 1.0},
                          {'name': 'robot2', 'x': 4.0, 'y': 4.0}],
                         [{'x': 1.0, 'y': 1.0, 'dwell': 30.0}, {'x': 3.0, 'y': 3.0}])
    fleet = spawn(FakeFleet, agents=['robot1', 'robot2'], xy=[(1.0, 1.0), (4.0, 4.0)])
    params = overrides(mission_file=path, database=db)
    first = spawn(TaskServer, parameter_overrides=params)
    probe = make_node('probe')
    fleet.allocate([0, 1])
    assert wait_status(executor, probe, lambda s: s == [1, 1]) == [1, 1]
    assert spin_until(executor, lambda: stored_tasks(db)[0].dwell_done > 0.1)
    spawn.stop(first)
    assert [r.status for r in stored_tasks(db)] == [1, 1]
    fleet.allocate([-1, -1])

    # Before any message reaches it, the new server has reopened task 1 (only allocated) and
    # kept task 0 in progress (dwell partly done), in memory and in the database.
    second = spawn(TaskServer, parameter_overrides=params)
    assert list(second.task_status) == [1, 0]
    records = stored_tasks(db)
    assert [r.status for r in records] == [1, 0]
    assert records[0].dwell_done > 0.1 and not records[0].done


@pytest.mark.multiprocess
def test_operator_commands_survive_a_sigkill(spawn, executor, make_node, plain_mission,
                                            tmp_path):
    db = str(tmp_path / 'mission.db')
    proc = start_task_server(plain_mission, db)
    try:
        fleet = spawn(FakeFleet, agents=['robot1', 'robot2'], xy=[(1.0, 1.0), (4.0, 4.0)])
        operator = spawn(Operator)
        wait_status(executor, operator, lambda s: s == [0, 0, 0], timeout_sec=15.0)
        assert operator.send(executor, 'assign', 0, 0)['pins'] == [[0, 0]]
        fleet.allocate([0, -1])
        assert wait_status(executor, operator, lambda s: s[0] == 2) == [2, 0, 0]
        # Task 0 is done, so its pin is released and the pair may be forbidden: on replay
        # the forbid is valid only because the pin is released first.
        operator_state(executor, operator, lambda s: s['pins'] == [])
        for kind, values in [('forbid', (0, 0)), ('cancel', (1,)), ('assign', (1, 2)),
                             ('forbid', (0, 2)), ('priority', (2, 3.0))]:
            assert operator.send(executor, kind, *values)['last']['accepted'], kind
        before = operator_state(executor, operator)
        killed(proc)
    finally:
        stopped(proc)
    server = restarted(spawn, fleet, plain_mission, db)
    assert list(server.task_status) == [2, CANCELLED, 0]
    late = make_node('late_joiner')
    state = operator_state(executor, late)
    assert state == {**before, 'last': None}
    assert (state['cancelled'], state['pins'], state['forbidden'], state['priorities']) == (
        [1], [[1, 2]], [[0, 0], [0, 2]], [[2, 3.0]])
    assert status_of(latest(executor, late, UInt8MultiArray, 'tasks/status')) == [
        2, CANCELLED, 0]
    plain = expected_costs(load_mission(plain_mission), [(1.0, 1.0), (4.0, 4.0)])
    costs = costs_of(latest(executor, late, Float32MultiArray, 'tasks/costs'))
    assert not costs[:, :2].any() and np.isinf(costs[0, 2])
    assert costs[1, 2] == pytest.approx(plain[1, 2] / 3.0, rel=1e-6)
    with MissionStore(db) as store:
        assert [r.status for r in store.tasks()] == [2, CANCELLED, 0]
        # Compacted at the restart: the pin of the task done since is no longer in the log.
        assert [cmd for _, cmd in store.commands()] == [
            Command('forbid', 0, 0), Command('cancel', task=1), Command('assign', 1, 2),
            Command('forbid', 0, 2), Command('priority', task=2, value=3.0)]


def test_the_operator_log_is_compacted_at_start_and_stays_bounded(spawn, executor,
                                                                  plain_mission, tmp_path):
    """A flood of forbid / allow cycles leaves a log as small as the state, across restarts."""
    db = str(tmp_path / 'mission.db')
    cycles = 2000
    with MissionStore(db) as store:
        store.add_tasks(enumerate(load_mission(plain_mission).tasks))
        store.replace_commands(
            [(0.1, Command('cancel', task=2))]
            + [(0.2 + k * 1e-3, Command('forbid' if k % 2 == 0 else 'allow', 1, 0))
               for k in range(2 * cycles + 1)])
    server = spawn(TaskServer, parameter_overrides=overrides(
        mission_file=plain_mission, database=db, max_command_rate=1e6))
    operator = spawn(Operator)
    state = operator_state(executor, operator)
    assert (state['cancelled'], state['forbidden']) == ([2], [[1, 0]])
    with MissionStore(db) as store:
        assert store.commands() == [(0.1, Command('cancel', task=2)),
                                    (0.2 + 2 * cycles * 1e-3, Command('forbid', 1, 0))]
    # Running: more cycles over the topics than the slack; the log never holds more than twice
    # what stands plus the slack, and a restart resumes the same state from it.
    for _ in range(LOG_SLACK // 2 + 8):
        operator.send(executor, 'allow', 1, 0)
        state = operator.send(executor, 'forbid', 1, 0)
    with MissionStore(db) as store:
        assert store.command_count() <= 2 * 2 + LOG_SLACK
    spawn.stop(server)
    spawn(TaskServer, parameter_overrides=overrides(mission_file=plain_mission, database=db))
    late = operator_state(executor, operator, lambda s: s['last'] is None)
    assert {k: late[k] for k in ('cancelled', 'forbidden', 'pins', 'priorities')} == {
        k: state[k] for k in ('cancelled', 'forbidden', 'pins', 'priorities')}


def test_a_command_refused_as_a_flood_is_reported_with_the_state(spawn, executor,
                                                                  plain_mission, tmp_path):
    spawn(TaskServer, parameter_overrides=overrides(
        mission_file=plain_mission, database=str(tmp_path / 'm.db'), max_command_rate=2.0))
    operator = spawn(Operator)
    pub = operator.pubs['priority']
    assert spin_until(executor, lambda: pub.get_subscription_count() > 0)
    # Fewer than the publisher's history (reliable, depth 10): none is lost on the way.
    for k in range(8):
        pub.publish(operator.message('priority', 0, 1.0 + k))
    # The burst of 2 is accepted; the rest are floods, reported (the latest last) without a
    # state message each.
    state = operator_state(executor, operator, lambda s: s['floods'] >= 6)
    assert state['flooded'][-1] == {'kind': 'priority', 'agent': -1, 'task': 0, 'value': 8.0}
    assert state['last']['seq'] <= 3
