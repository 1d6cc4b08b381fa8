# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""MissionView: the page's JSON assembled from topic values (pure, no rclpy.init)."""

import json
import math

import numpy as np
import pytest

from mission_dashboard.mission_view import (
    GridImage,
    MissionView,
    parse_explanation,
    reduce_grid,
)

EXPLANATION = {
    'time': 12.5, 'trigger': 'timer', 'decided_by': 'auction_ls', 'policy': 'auction_ls',
    'agents': [{'agent': 'robot1', 'task': 0, 'cost': 0.18, 'runner_up': 2,
                'runner_up_cost': 0.5, 'why': 'auction_ls', 'forbidden': [1]},
               {'agent': 'robot2', 'task': 2, 'cost': None, 'runner_up': None,
                'runner_up_cost': None, 'why': 'pinned', 'forbidden': []}],
    'score_kind': 'makespan', 'top_actions': [],
    'plan': {'robot1': [0, 1], 'robot2': [2]},
    'late': [{'task': 1, 'predicted_s': 3.1, 'deadline_s': 0.2}]}


class Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def view_with_mission(clock=None):
    view = MissionView(('robot1', 'robot2'), 4.0, clock or Clock())
    view.set_task_poses([(1.0, 1.0), (3.0, 3.0), (2.0, 0.5)])
    view.set_task_names(['alpha', '<b>beta</b>', 'gamma'])
    view.set_status([1, 0, 3])
    view.set_allocation([0, -1])
    return view


def test_snapshot_combines_the_topics_per_robot_and_task():
    view = view_with_mission()
    view.set_agent_pose(0, 0.5, 0.5, math.pi / 2)
    view.set_explanation(parse_explanation(json.dumps(EXPLANATION)))
    view.set_operator({'agents': ['robot1', 'robot2'], 'cancelled': [2], 'pins': [[1, 0]],
                       'forbidden': [[0, 1]], 'priorities': [[1, 4.0]], 'last': None})
    view.set_deadlines([math.inf, 0.2, math.inf])
    state = view.snapshot()
    json.dumps(state, allow_nan=False)      # finite numbers and None only
    a0, a1 = state['agents']
    assert (a0['name'], a0['x'], a0['y'], a0['yaw'], a0['task']) == (
        'robot1', 0.5, 0.5, pytest.approx(math.pi / 2), 0)
    assert a0['route'] == [0, 1] and a0['why']['runner_up'] == 2
    assert a0['why']['cost'] == 0.18 and a0['why']['forbidden'] == [1]
    assert a1['x'] is None and a1['pinned'] == 0 and a1['why']['why'] == 'pinned'
    t0, t1, t2 = state['tasks']
    assert t1['name'] == '<b>beta</b>' and t1['priority'] == 4.0 and t1['forbidden_for'] == [0]
    assert t1['late'] == {'predicted_s': 3.1, 'deadline_s': 0.2} and t1['deadline_s'] == 0.2
    assert t0['agent'] == 0 and t0['pinned_by'] == 1 and t0['deadline_s'] is None
    assert t2['status'] == 3
    assert state['counts'] == {'tasks': 3, 'open': 1, 'in_progress': 1, 'done': 0,
                               'cancelled': 1}
    assert state['decision']['decided_by'] == 'auction_ls'
    assert state['bounds'] == [0.0, 0.0, 4.0, 4.0]


def test_a_task_without_a_name_yet_is_named_by_its_index():
    view = MissionView(('robot1',), 4.0, Clock())
    view.set_task_poses([(1.0, 1.0), (2.0, 2.0)])
    view.set_task_names(['alpha'])
    assert [t['name'] for t in view.snapshot()['tasks']] == ['alpha', 'task 1']


def test_planner_status_forecast_and_its_trend():
    clock = Clock()
    view = view_with_mission(clock)
    assert view.snapshot()['planner']['level'] is None
    view.set_planner_status(0, 'ok', {'predicted_completion_s': '20.0', 'policy': 'fleet'})
    clock.now = 4.0
    view.set_planner_status(1, 'predicted late: task 1', {
        'predicted_completion_s': '23.5', 'predicted_remaining_s': '9.5',
        'speed_factor/robot1': '0.5', 'policy': 'fleet'})
    state = view.snapshot()
    assert state['planner']['level'] == 'WARN'
    assert state['planner']['message'] == 'predicted late: task 1'
    assert state['planner']['trend_s'] == pytest.approx(3.5)
    assert state['planner']['predicted_remaining_s'] == 9.5
    assert state['agents'][0]['speed_factor'] == 0.5 and state['agents'][1]['speed_factor'] is None
    # Older samples than the trend window leave it.
    clock.now = 30.0
    view.set_planner_status(0, 'ok', {'predicted_completion_s': 'inf'})
    view.set_planner_status(0, 'ok', {'predicted_completion_s': '25.0'})
    assert view.snapshot()['planner']['trend_s'] is None
    assert view.snapshot()['planner']['predicted_completion_s'] == 25.0


@pytest.mark.parametrize('body', [
    'not json', '[]', '{"agents": [{"task": 1}]}', '{"agents": [{"agent": "a", "task": "1"}]}',
    '{"plan": {"a": [1.5]}}', '{"late": [{"predicted_s": 1}]}', '{"agents": "x"}'])
def test_a_malformed_explanation_is_refused(body):
    with pytest.raises(ValueError, match='malformed explanation'):
        parse_explanation(body)


def test_versions_grow_with_every_change():
    view = view_with_mission()
    before = view.version
    view.set_allocation([1, 0])
    assert view.snapshot()['version'] == before + 1
    view.set_dashboard_counters({})
    assert view.version == before + 1      # nothing new
    view.set_dashboard_counters({'unauthorized': 1})
    assert view.snapshot()['dashboard'] == {'unauthorized': 1}


def test_the_map_sets_the_bounds_and_is_pooled_to_the_largest_side():
    cells = np.full((10, 30), -1, dtype=np.int8)
    cells[0, 0] = 100
    cells[9, 29] = 0
    reduced, factor = reduce_grid(cells, 8)
    assert factor == 4 and reduced.shape == (3, 8)
    assert reduced[0, 0] == 100 and reduced[2, 7] == 0 and reduced[1, 3] == -1
    view = view_with_mission()
    view.set_map(GridImage(8, 3, 0.2, -1.0, -0.5, tuple(reduced.ravel().tolist())))
    state = view.snapshot()
    assert state['bounds'] == pytest.approx([-1.0, -0.5, 0.6, 0.1])
    assert state['map_version'] == 1
    assert view.map_dict()['cells'][0] == 100
    same, factor = reduce_grid(cells, 64)
    assert factor == 1 and (same == cells).all()
