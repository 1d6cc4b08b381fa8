# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The task server's guards against bad tasks, a rogue planner and a shared database.

Task poses and count, infeasible tasks, a second allocations publisher, one server per database,
empty and foreign database files.
"""

import subprocess
import sys
import warnings

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseArray
import numpy as np
import pytest
from std_msgs.msg import Int32MultiArray

from mission_common import messages, qos
from mission_common.mission import MissionError
from mission_common.testing import (
    child_env,
    NODE_MODULES,
    overrides,
    send_until_counted,
    spin_until,
)
from task_server.store import StoreError
from task_server.task_server_node import TaskServer
from task_server_support import FakeFleet, latest, write_mission, write_plain_mission

#: The issue's bound: a second allocations publisher is flagged within this many seconds.
DETECT_WITHIN_S = 10.0


@pytest.fixture
def plain_mission(tmp_path):
    return write_plain_mission(tmp_path)


def server_status(executor, node, predicate, timeout_sec=5.0) -> DiagnosticStatus:
    """Return the task server's next ``/diagnostics`` status that satisfies ``predicate``."""
    def mine(msg):
        return next((s for s in msg.status if s.name.startswith('task_server')), None)

    msg = latest(executor, node, DiagnosticArray, '/diagnostics',
                 lambda m: mine(m) is not None and predicate(mine(m)), timeout_sec,
                 qos.RELIABLE)
    return mine(msg)


def values(status: DiagnosticStatus) -> dict:
    return {kv.key: kv.value for kv in status.values}


def test_tasks_add_rejects_poses_outside_the_world_and_beyond_max_tasks(
        spawn, executor, make_node, plain_mission):
    fleet = spawn(FakeFleet, agents=['robot1', 'robot2'], xy=[(0.0, 0.0), (4.0, 4.0)])
    server = spawn(TaskServer, parameter_overrides=overrides(mission_file=plain_mission,
                                                             max_tasks=4))
    probe = make_node('probe')
    assert spin_until(executor, lambda: fleet.add_pub.get_subscription_count() > 0)

    def add(x, y):
        return lambda: fleet.add_pub.publish(messages.pose_stamped_msg(
            x, y, 'map', probe.get_clock().now().to_msg()))

    with warnings.catch_warnings():
        warnings.simplefilter('error')   # `overflow encountered in multiply` was the symptom
        for x, y in [(1e30, 1e30), (1e300, 1e300), (4.2, 1.0), (1.0, -0.1)]:
            send_until_counted(executor, server, 'tasks/add:outside_world', add(x, y))
        assert len(server.board) == 3
        # The world square grown by the task radius (0.05): the edge is in.
        add(4.04, 0.0)()
        poses = latest(executor, probe, PoseArray, 'tasks/poses', lambda m: len(m.poses) == 4)
        assert poses.poses[3].position.x == 4.04
        send_until_counted(executor, server, 'tasks/add:too_many_tasks', add(1.0, 1.0))
        assert np.isfinite(server.costs()).all()
    assert len(server.board) == 4 and len(server.task_status) == 4
    status = server_status(executor, probe, lambda s: 'rejected/tasks/add:too_many_tasks' in
                           values(s))
    assert int(values(status)['rejected/tasks/add:outside_world']) >= 4
    assert status.level == DiagnosticStatus.WARN


def test_a_mission_file_task_outside_the_world_is_refused(ros_context, tmp_path):
    path = write_mission(tmp_path / 'far.yaml', [{'name': 'robot1'}, {'name': 'robot2'}],
                         [{'x': 1.0, 'y': 1.0}, {'name': 'far', 'x': 4.5, 'y': 1.0}])
    with pytest.raises(MissionError, match=r'task 1 \(far\) at \(4.5, 1\) is outside the world'):
        TaskServer(context=ros_context, parameter_overrides=overrides(mission_file=path))


def test_infeasible_tasks_are_logged_at_load_and_in_diagnostics(spawn, executor, make_node,
                                                               tmp_path, capfd):
    path = write_mission(
        tmp_path / 'infeasible.yaml',
        [{'name': 'robot1', 'capabilities': ['camera']}, {'name': 'robot2'}],
        [{'name': 'fine', 'x': 1.0, 'y': 1.0},
         {'name': 'nobody', 'x': 1.0, 'y': 2.0, 'coupling': {'forbidden': ['robot1', 'robot2']}},
         {'name': 'lidar', 'x': 2.0, 'y': 2.0, 'coupling': {'required_capability': 'lidar'}},
         {'name': 'typo', 'x': 3.0, 'y': 2.0, 'coupling': {'preferred': ['robot3']}}])
    spawn(TaskServer, parameter_overrides=overrides(mission_file=path))
    probe = make_node('probe')
    status = server_status(executor, probe, lambda s: True)
    assert values(status)['infeasible_tasks'] == '1:forbidden_for_all 2:no_capable_agent ' \
                                                 '3:unknown_agent'
    assert status.level == DiagnosticStatus.WARN and '3 task problems' in status.message
    log = capfd.readouterr().err
    warned = [line for line in log.splitlines() if '[WARN]' in line and 'task ' in line]
    assert len(warned) == 3, log
    assert 'task 1 (nobody): forbidden_for_all (forbidden for robot1, robot2)' in warned[0]
    assert "task 2 (lidar): no_capable_agent (no agent has the capability 'lidar')" in warned[1]
    assert 'task 3 (typo): unknown_agent (preferred names robot3' in warned[2]


def test_a_second_allocations_publisher_is_an_error_until_it_goes(spawn, executor, make_node,
                                                                  plain_mission, capfd):
    spawn(FakeFleet, agents=['robot1', 'robot2'], xy=[(0.0, 0.0), (4.0, 4.0)])  # the planner
    spawn(TaskServer, parameter_overrides=overrides(mission_file=plain_mission))
    probe = make_node('probe')
    status = server_status(executor, probe, lambda s: True)
    assert status.level == DiagnosticStatus.OK, status.message
    assert values(status)['allocations_publishers'] == '/fake_fleet'

    rogue = make_node('planner')
    rogue_pub = rogue.create_publisher(Int32MultiArray, 'allocations', qos.LATCHED)
    rogue_pub.publish(messages.allocation_msg([-1, -1]))
    status = server_status(executor, probe, lambda s: s.level == DiagnosticStatus.ERROR,
                           DETECT_WITHIN_S)
    assert status.message.startswith('2 publishers on /allocations (at most 1 expected): '
                                     '/fake_fleet, /planner')
    assert values(status)['allocations_publishers'] == '/fake_fleet, /planner'
    errors = [line for line in capfd.readouterr().err.splitlines() if '[ERROR]' in line]
    assert len(errors) == 1 and '/fake_fleet, /planner' in errors[0], errors

    rogue.destroy_publisher(rogue_pub)
    status = server_status(executor, probe, lambda s: s.level == DiagnosticStatus.OK,
                           DETECT_WITHIN_S)
    assert values(status)['allocations_publishers'] == '/fake_fleet'
    assert 'back to 1 publishers' in capfd.readouterr().err


def test_a_second_server_on_the_database_is_refused(spawn, ros_context, plain_mission,
                                                    tmp_path):
    db = str(tmp_path / 'mission.db')
    params = overrides(mission_file=plain_mission, database=db)
    first = spawn(TaskServer, parameter_overrides=params)
    with pytest.raises(StoreError, match=f'{db}: in use by /task_server \\(pid '):
        TaskServer(context=ros_context, parameter_overrides=params)
    assert len(first.board) == 3
    spawn.stop(first)
    assert len(spawn(TaskServer, parameter_overrides=params).board) == 3


@pytest.mark.multiprocess
def test_a_second_server_process_exits_2_naming_the_holder(spawn, plain_mission, tmp_path):
    db = str(tmp_path / 'mission.db')
    spawn(TaskServer, parameter_overrides=overrides(mission_file=plain_mission, database=db))
    proc = subprocess.run(
        [sys.executable, '-m', NODE_MODULES['task_server'], '--ros-args', '-p',
         f'mission_file:={plain_mission}', '-p', f'database:={db}'],
        env=child_env(), capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f'task_server: {db}: in use by /task_server '
                                                   '(pid '), proc.stderr


def test_an_empty_database_file_is_a_fresh_mission_with_a_warning(spawn, plain_mission,
                                                                  tmp_path, capfd):
    db = tmp_path / 'mission.db'
    db.touch()
    server = spawn(TaskServer, parameter_overrides=overrides(mission_file=plain_mission,
                                                             database=str(db)))
    assert len(server.board) == 3
    assert f'database {db} was an empty file: starting a fresh mission' in capfd.readouterr().err


def test_a_foreign_database_file_is_refused_and_kept(ros_context, plain_mission, tmp_path):
    db = tmp_path / 'mission.db'
    db.write_bytes(b'\x89PNG\r\n\x1a\n' + bytes(200))
    with pytest.raises(StoreError, match='not an SQLite database'):
        TaskServer(context=ros_context, parameter_overrides=overrides(
            mission_file=plain_mission, database=str(db)))
    assert db.read_bytes() == b'\x89PNG\r\n\x1a\n' + bytes(200)
