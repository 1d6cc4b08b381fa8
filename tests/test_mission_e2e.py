"""The whole stack in one process (`mission`): a seeded mission completes end to end.

Time is scaled by 5 (decision_rate 10 Hz, speed 7.4 m/s, odometry 250 Hz, costs 50 Hz): the step
per decision stays 0.74 m in the 4 m world, so the mission is the default one, decided in about
a second.
"""

from pathlib import Path

import numpy as np
import pytest
from rclpy.node import Node
from std_msgs.msg import UInt8MultiArray

from mission_common import messages, qos
from mission_common.mission import random_mission
from mission_common.progress import DONE
from mission_planner.learning.policy_file import DEFAULT_ENCODING, shipped_filename
from mission_planner.node.mission_main import (
    BOARD_PERIOD,
    EXIT_OK,
    EXIT_STARTUP,
    EXIT_TIMEOUT,
    find_config,
    main,
    mission_result,
    MissionResult,
    run_mission,
    running_stack,
    summary_lines,
    task_server_config_from_file,
)
from ros_helpers import spin_for, spin_until

SCALE = 5.0
FAST = ['-p', f'decision_rate:={2.0 * SCALE}', '-p', f'speed:={1.48 * SCALE}',
        '-p', f'odom_rate:={50.0 * SCALE}', '-p', f'cost_rate:={10.0 * SCALE}',
        '-p', f'wander_period:={0.5 / SCALE}', '-p', 'odom_timeout:=0.3',
        '-p', 'goal_retry_s:=0.3']


def ros_args(*extra):
    return ['--ros-args', *FAST, *extra]


def check_complete(result, seed, n_tasks=3):
    assert result.exit_code == EXIT_OK, result
    assert result.complete and len(result.completed) == n_tasks
    assert sorted(j for j, _, _ in result.completed) == list(range(n_tasks))
    assert all(agent in ('robot1', 'robot2') for _, agent, _ in result.completed)
    assert result.steps > 0 and result.decisions >= result.steps
    assert result.allocations, 'no allocation seen'
    for alloc in result.allocations:
        taken = [j for j in alloc if j >= 0]
        assert len(taken) == len(set(taken)), alloc
    mission = random_mission(np.random.default_rng(seed), 2, n_tasks, world_size=4.0,
                             radius=0.05, agent_names=['robot1', 'robot2'])
    np.testing.assert_allclose(result.task_xy, mission.task_arrays().xy, atol=1e-5)
    for i, agent in enumerate(('robot1', 'robot2')):
        start = np.asarray(result.trajectories[agent][0])
        np.testing.assert_allclose(start, mission.agent_xy()[i], atol=0.2)


@pytest.mark.parametrize('seed', [1, 4])
def test_a_seeded_mission_completes_with_the_shipped_policy(seed):
    result = run_mission(ros_args('-p', f'seed:={seed}'), timeout=30.0, echo=None)
    check_complete(result, seed)
    assert result.policy == shipped_filename(2, 3, DEFAULT_ENCODING)


def test_a_seeded_mission_completes_with_greedy():
    result = run_mission(ros_args('-p', 'seed:=2', '-p', 'policy:=greedy'), timeout=30.0,
                         echo=None)
    check_complete(result, 2)
    assert result.policy == 'greedy'


def test_the_events_executor_runs_the_mission_too():
    result = run_mission(ros_args('-p', 'seed:=3', '-p', 'random_tasks:=2'), timeout=30.0,
                         echo=None, executor='events')
    check_complete(result, 3, n_tasks=2)


def test_a_spoofed_status_does_not_end_the_mission():
    """The verdict is the in-process task server's board, not what ``tasks/status`` carries."""
    args = ['mission', '--ros-args', '--log-level', 'error', '--params-file',
            str(find_config('mission.yaml')), '-p', 'speed:=0.05']
    with running_stack(args) as (stack, spinner):
        spoofer = Node('spoofer', context=stack.context)
        spinner.add_node(spoofer)
        try:
            pub = spoofer.create_publisher(UInt8MultiArray, '/tasks/status', qos.LATCHED)
            # Under way first: the task server's own status is in.
            assert spin_until(spinner, lambda: stack.monitor.allocations, 10.0)

            def spoofed():
                """Send 'every task done' until the planner (it reads the topic) believes it."""
                if stack.planner.core.mission_complete:
                    return True
                pub.publish(messages.status_msg([DONE] * 3))
                return False

            assert spin_until(spinner, spoofed, 10.0)
            spin_for(spinner, 10 * BOARD_PERIOD)
            assert not stack.monitor.finished.done()
            assert not stack.finished.done()
            result = mission_result(stack)
            assert result.exit_code == EXIT_TIMEOUT and not result.complete
            assert not result.completed
        finally:
            spinner.remove_node(spoofer)
            spoofer.destroy_node()


def test_main_prints_progress_and_summary_and_writes_the_png(tmp_path, capsys):
    png = tmp_path / 'traj.png'
    code = main(['mission', '--png', str(png), '--timeout', '30', *ros_args('-p', 'seed:=5')])
    out = capsys.readouterr().out
    assert code == EXIT_OK, out
    lines = out.splitlines()
    assert any('allocation:' in line for line in lines)
    assert sum(' done' in line and line.startswith('[') for line in lines) == 3
    assert any(line.startswith('mission complete: 3 tasks') for line in lines)
    assert any(line.strip().startswith('robot1:') for line in lines)
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_main_times_out_with_exit_code_1(tmp_path, capsys):
    code = main(['mission', '--png', '', '--timeout', '1.0', '--ros-args', '-p', 'speed:=0.05',
                 '-p', 'seed:=1'])
    out = capsys.readouterr().out
    assert code == EXIT_TIMEOUT
    assert 'NOT complete' in out


def test_main_startup_error_is_one_line_with_exit_code_2(tmp_path, capsys):
    missing = tmp_path / 'missing.npz'
    code = main(['mission', '--png', '', '--ros-args', '-p', f'policy_file:={missing}'])
    err = capsys.readouterr().err
    assert code == EXIT_STARTUP
    lines = [line for line in err.splitlines() if line.startswith('mission:')]
    assert len(lines) == 1 and str(missing) in lines[0]
    assert 'Traceback' not in err


def test_help_needs_no_ros(capsys):
    assert main(['mission', '--help']) == 0
    out = capsys.readouterr().out
    assert '--png' in out and 'mission.yaml' in out


def test_the_mission_params_file_describes_the_default_mission():
    path = find_config('mission.yaml')
    assert path == Path(__file__).resolve().parents[1] / 'src' / 'mission_planner' / 'config' \
        / 'mission.yaml' or path.name == 'mission.yaml'
    cfg = task_server_config_from_file(path)
    assert cfg.agents == ('robot1', 'robot2') and cfg.random_tasks == 3
    assert cfg.world_size == 4.0 and cfg.seed == 0 and cfg.mission_file == ''


def test_a_mission_of_cancelled_tasks_says_so():
    """Every task cancelled: complete, and the summary says 0 done, 4 cancelled."""
    result = MissionResult(0, complete=True, seconds=2.0, task_xy=np.zeros((4, 2)),
                           cancelled=4, agents=('robot1',))
    assert summary_lines(result)[0].startswith('mission complete: 0 done, 4 cancelled of 4 '
                                               'tasks in 2.00 s')
    stopped = MissionResult(0, stopped_by='SIGINT', seconds=1.0, task_xy=np.zeros((4, 2)),
                            completed=[(0, 'robot1', 0.5)], cancelled=2)
    assert summary_lines(stopped)[0].startswith(
        'mission stopped by SIGINT after 1.00 s: 1/4 tasks done, 2 cancelled')
