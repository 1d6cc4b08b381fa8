# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The fleet description: parsing, its errors, and taking node parameters from it."""

from dataclasses import dataclass, field
from pathlib import Path

import pytest

from mission_common.fleet import apply_fleet, fleet_from_data, fleet_from_params, FleetError
from mission_common.mission import load_mission

FLEET = [{'name': 'robot1', 'pose_source': 'amcl_pose', 'speed': 0.5, 'capabilities': ['lift'],
          'x': 1.0, 'y': 2.0},
         {'name': '/robot2/'}]


@dataclass(frozen=True)
class Params:
    agents: tuple = field(default_factory=lambda: ('robot1', 'robot2'))
    pose_sources: tuple = ()
    speed: float = 1.48


def test_a_fleet_reads_every_field_and_leaves_what_it_does_not_say_open():
    fleet = fleet_from_data(FLEET, 'test')
    assert fleet.names == ('robot1', 'robot2')
    assert fleet.pose_sources == ('amcl_pose', 'odom')
    assert fleet.speeds(1.48) == (0.5, 1.48)
    one, two = fleet.agents
    assert (one.capabilities, one.x, one.y) == (('lift',), 1.0, 2.0)
    assert (two.speed, two.x, two.y, two.capabilities) == (None, None, None, ())
    assert fleet_from_data({'agents': FLEET, 'tasks': []}, 'test') == fleet


@pytest.mark.parametrize('data, words', [
    ([], 'no agents'),
    ([{'name': 'a'}, {'name': 'a'}], 'a repeated'),
    ([{'name': 'a', 'pose_source': 'gps'}], 'pose_source must be one of odom, amcl_pose'),
    ([{'name': 'a', 'speed': 0}], 'speed must be > 0'),
    ([{'name': 'a', 'speed': 'fast'}], 'speed must be a finite number'),
    ([{'name': 'a', 'x': 1.0}], 'give both x and y'),
    ([{'name': 'a', 'colour': 'red'}], "unknown keys ['colour']"),
    ([{'speed': 1.0}], 'agent 0 needs a name'),
    ([{'name': 'a', 'capabilities': 'lift'}], 'capabilities must be a list'),
])
def test_a_bad_fleet_is_one_line_naming_the_problem(data, words):
    with pytest.raises(FleetError) as info:
        fleet_from_data(data, 'fleet_file f.yaml')
    message = str(info.value)
    assert words in message and message.startswith('fleet_file f.yaml') and '\n' not in message


def test_params_give_the_fleet_once(tmp_path):
    path = tmp_path / 'fleet.yaml'
    path.write_text('agents:\n  - {name: a, speed: 2.0}\n')
    assert fleet_from_params('', '') is None
    assert fleet_from_params('', str(path)).names == ('a',)
    assert fleet_from_params('[{name: b}]', '').names == ('b',)
    with pytest.raises(FleetError, match='not both'):
        fleet_from_params('[{name: b}]', str(path))
    with pytest.raises(FleetError, match='cannot read'):
        fleet_from_params('', str(tmp_path / 'missing.yaml'))


def test_a_shipped_mission_file_is_a_fleet_file_and_a_mission_file():
    path = Path(__file__).resolve().parents[2] / 'task_server/config/missions/constrained.yaml'
    fleet = fleet_from_params('', str(path))
    mission = load_mission(path)
    assert fleet.names == mission.agent_names
    assert [a.capabilities for a in fleet.agents] == [a.capabilities for a in mission.agents]


def test_parameters_at_their_default_or_equal_take_the_fleet_others_are_an_error():
    fleet = fleet_from_data([{'name': 'alpha', 'speed': 0.7}, {'name': 'beta'}], 'fleet_file f')
    values = {'agents': fleet.names, 'pose_sources': fleet.pose_sources, 'speed': None}
    got = apply_fleet(Params(), values, fleet.source)
    assert got == Params(agents=('alpha', 'beta'), pose_sources=('odom', 'odom'))
    assert apply_fleet(Params(agents=('alpha', 'beta')), values, fleet.source) == got
    with pytest.raises(FleetError) as info:
        apply_fleet(Params(agents=('alpha', 'gamma')), values, fleet.source)
    assert str(info.value) == ("parameter agents is ['alpha', 'gamma'] but fleet_file f says "
                               "['alpha', 'beta']: remove the parameter or make them agree")
    # A run time update is not a disagreement of files: the parameter keeps its value.
    lenient = apply_fleet(Params(speed=2.0), {'speed': 0.7}, fleet.source, strict=False)
    assert lenient.speed == 2.0
    assert apply_fleet(Params(), {'speed': 0.7}, fleet.source).speed == 0.7
