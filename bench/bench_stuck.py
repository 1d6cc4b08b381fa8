r"""Stuck robots through ROS: one robot stops for good while its pose keeps arriving.

Seeded random 3-robot x 10-task missions; task server and planner nodes with outside robots
(``tests/outside_robots.py``: ``goal_pose`` in, map-frame ``odom`` out). robot2 is blocked from
the start: it takes goals, does not move, keeps publishing its pose. Measured per mission: when
the planner declares it stuck (from its first goal; ``stuck_timeout_s``), how long until its task
is allocated to another robot, whether ``/diagnostics`` named it (WARN), whether the mission
completes with every task done (lost = not done at the end), and, after it is pushed 0.3 m
free 1 s after its task went to another, how long until it gets new work. Run (1-2 minutes)::

    ROS_DOMAIN_ID=73 .venv/bin/python bench/bench_stuck.py --missions 5 --seed 7100
"""

import argparse
import json
import math
import os
import sys
import tempfile
import time

import bench_env  # noqa: F401 (first: source-tree packages, local DDS)
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import numpy as np
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.logging import LoggingSeverity
from ros_mission import tear_down
from std_msgs.msg import Int32MultiArray

from mission_common import qos
from mission_common.mission import random_mission, save_mission
from mission_common.testing import overrides, spin_for, spin_until
from mission_planner.node.planner_node import Planner
from outside_robots import OutsideRobot
from task_server.task_server_node import TaskServer

DONE = 2
STUCK = 1   # robot2


def one_mission(seed: int, folder, stuck_timeout: float, domain_id: int) -> dict:
    mission = random_mission(np.random.default_rng(seed), 3, 10, world_size=4.0, speed=1.0)
    path = f'{folder}/mission_{seed}.yaml'
    save_mission(mission, path)
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)   # no discovery of the last mission
    executor = SingleThreadedExecutor(context=context)
    warnings = []
    nodes = []
    try:
        server = TaskServer(context=context, parameter_overrides=overrides(
            agents=list(mission.agent_names), mission_file=path))
        robots = [OutsideRobot(a.name, (a.x, a.y), speed=1.0, context=context)
                  for a in mission.agents]
        robots[STUCK].stuck = True
        planner = Planner(context=context, parameter_overrides=overrides(
            agents=list(mission.agent_names), stuck_timeout_s=stuck_timeout))
        probe = rclpy.create_node('diagnostics_probe', context=context)
        probe.create_subscription(DiagnosticArray, '/diagnostics', lambda msg: warnings.extend(
            s.message for s in msg.status
            if 'planner' in s.name and s.level == DiagnosticStatus.WARN), qos.RELIABLE)
        nodes = [server, *robots, planner, probe]
        for node in nodes:
            node.get_logger().set_level(LoggingSeverity.ERROR)
            executor.add_node(node)
        out = {'seed': seed}
        if not spin_until(executor, lambda: robots[STUCK].goals, 10.0):
            return dict(out, error='robot2 never got a goal')
        first_goal = time.monotonic()
        spin_until(executor, lambda: planner.core.stuck[STUCK], 20.0)
        stuck_at = time.monotonic()
        out['stuck_after_s'] = stuck_at - first_goal
        goal = robots[STUCK].goals[-1][:2]   # the task it was stuck on
        task = int(np.argmin([math.hypot(k.x - goal[0], k.y - goal[1]) for k in mission.tasks]))
        others = [i for i in range(3) if i != STUCK]
        spin_until(executor, lambda: any(planner.core.alloc[i] == task for i in others)
                   or server.task_status[task] == DONE, 20.0)
        out['reallocated_after_s'] = time.monotonic() - stuck_at
        allocated = []
        sub = probe.create_subscription(Int32MultiArray, '/allocations',
                                        lambda msg: allocated.append(msg.data[STUCK]),
                                        qos.LATCHED)
        spin_for(executor, 1.0)   # it stays blocked a second more
        probe.destroy_subscription(sub)
        out['open_when_freed'] = int((server.task_status != DONE).sum())
        out['unallocated_when_freed'] = int((server.task_status == 0).sum())
        out['allocated_while_stuck'] = sum(j >= 0 for j in allocated)
        robots[STUCK].goal = robots[STUCK].xy + (0.3 if robots[STUCK].xy[0] < 2.0 else -0.3, 0.0)
        robots[STUCK].stuck = False
        freed = time.monotonic()
        got_work = spin_until(executor, lambda: planner.core.alloc[STUCK] >= 0
                              or bool((server.task_status == DONE).all()), 10.0)
        out['new_work_after_s'] = (time.monotonic() - freed
                                   if got_work and planner.core.alloc[STUCK] >= 0 else None)
        complete = spin_until(executor, lambda: bool((server.task_status == DONE).all()), 60.0)
        out.update(complete=complete, lost=int((server.task_status != DONE).sum()),
                   stuck_task_done_by=server.board.record(task).completed_by,
                   named=any('stuck: robot2' in w for w in warnings))
        return out
    finally:
        tear_down(executor, nodes, context)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--missions', type=int, default=5)
    parser.add_argument('--seed', type=int, default=7100)
    parser.add_argument('--stuck-timeout', type=float, default=2.0)
    parser.add_argument('--json', default='')
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as folder:
        base = int(os.environ.get('ROS_DOMAIN_ID', '73'))
        runs = [one_mission(args.seed + k, folder, args.stuck_timeout, (base + k) % 100 + 1)
                for k in range(args.missions)]
    for run in runs:
        print(json.dumps(run))
    ok = [r for r in runs if 'error' not in r]
    summary = {
        'missions': len(runs), 'complete': sum(r['complete'] for r in ok),
        'lost_tasks': sum(r['lost'] for r in ok), 'named': sum(r['named'] for r in ok),
        'stuck_task_done_by_another': sum(r['stuck_task_done_by'] not in ('', 'robot2')
                                          for r in ok),
        'got_new_work': sum(r['new_work_after_s'] is not None for r in ok),
        'work_left_when_freed': sum(r['open_when_freed'] > 0 for r in ok),
        'unallocated_work_when_freed': sum(r['unallocated_when_freed'] > 0 for r in ok),
        'allocated_while_stuck': sum(r['allocated_while_stuck'] for r in ok),
        'stuck_after_s_max': max(r['stuck_after_s'] for r in ok),
        'reallocated_after_s_max': max(r['reallocated_after_s'] for r in ok),
        'new_work_after_s_max': max((r['new_work_after_s'] for r in ok
                                     if r['new_work_after_s'] is not None), default=None),
    }
    print(json.dumps(summary))
    if args.json:
        with open(args.json, 'w') as f:
            json.dump({'runs': runs, 'summary': summary}, f, indent=1)
    return 0 if summary['complete'] == len(runs) and not summary['lost_tasks'] else 1


if __name__ == '__main__':
    sys.exit(main())
