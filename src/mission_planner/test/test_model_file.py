# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The observer's model on disk (``model_file``): round trip, refused files, the planner node."""

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from mission_common.progress import DONE
from mission_common.testing import spin_until
from mission_planner.observer.estimator import ObserverParams, ProgressObserver
from mission_planner.observer.store import FORMAT, MAX_MODEL_BYTES, ModelFile, ModelFileError
from planner_stack import stack_factory

WORLD, SPEED = 4.0, 1.48
NAMES = ('robot1', 'robot2')

stack = pytest.fixture(stack_factory, name='stack')


def learned_observer(speed=SPEED):
    """Return an observer that learned robot1 at half speed and a slow lower-left quarter."""
    observer = ProgressObserver(2, WORLD, speed, ObserverParams(grid=2))
    rng = np.random.default_rng(8)
    for k in range(300):
        i = k % 2
        xy = rng.uniform(0.2, 3.8, 2)
        goal = np.array([3.95, 3.95]) if (xy < 2.0).all() else np.array([0.05, 0.05])
        direction = (goal - xy) / np.linalg.norm(goal - xy)
        rate = (0.5 if i == 0 else 1.0) * (0.4 if (xy < 2.0).all() else 1.0) * SPEED
        observer.observe(i, 10.0 * k, xy, goal)
        observer.observe(i, 10.0 * k + 0.2, xy + direction * rate * 0.2, goal)
        observer.reset_agent(i)
    return observer


def test_a_saved_model_is_read_back_into_a_new_planners_observer(tmp_path):
    before = learned_observer()
    assert before.speed_factor[0] < 0.6 and before.region_factor[0, 0] < 0.6
    store = ModelFile(tmp_path / 'sub' / 'observer.json', NAMES)
    assert store.save(before) == tmp_path / 'sub' / 'observer.json'
    after = ProgressObserver(2, WORLD, SPEED, ObserverParams(grid=2))
    again = ModelFile(tmp_path / 'sub' / 'observer.json', NAMES)
    assert 'loaded 2 agents' in again.load(after)
    np.testing.assert_allclose(after.speed_factor, before.speed_factor)
    np.testing.assert_allclose(after.region_factor, before.region_factor)
    assert list(after.samples) == list(before.samples)


def test_agents_are_matched_by_name_and_others_are_kept(tmp_path):
    path = tmp_path / 'observer.json'
    ModelFile(path, NAMES).save(learned_observer())
    # A fleet of robot2 and a new robot3: robot2 goes on, robot3 starts nominal.
    fleet = ProgressObserver(2, WORLD, SPEED, ObserverParams(grid=2))
    store = ModelFile(path, ('robot2', 'robot3'))
    assert 'loaded 1 agents' in store.load(fleet)
    assert fleet.samples[0] > 0 and fleet.samples[1] == 0
    store.save(fleet)
    assert set(json.loads(path.read_text())['agents']) == {'robot1', 'robot2', 'robot3'}


def test_a_model_made_at_another_nominal_speed_is_rebased(tmp_path):
    path = tmp_path / 'observer.json'
    ModelFile(path, NAMES).save(learned_observer())
    # The same robots, modelled twice as fast: their factors against the new model halve.
    faster = ProgressObserver(2, WORLD, 2 * SPEED, ObserverParams(grid=2))
    ModelFile(path, NAMES).load(faster)
    np.testing.assert_allclose(faster.speed_factor, learned_observer().speed_factor / 2,
                               rtol=1e-6)


@pytest.mark.parametrize('change', ['grid', 'world', 'format', 'nan', 'shape', 'text'])
def test_a_file_that_does_not_fit_is_refused_whole_and_left_as_it_is(tmp_path, change):
    path = tmp_path / 'observer.json'
    ModelFile(path, NAMES).save(learned_observer())
    record = json.loads(path.read_text())
    if change == 'grid':
        record['grid'] = 4
    elif change == 'world':
        record['world_size'] = 10.0
    elif change == 'format':
        record['format'] = 'something/2'
    elif change == 'nan':
        record['agents']['robot2']['ysum'][0] = math.nan
    elif change == 'shape':
        record['agents']['robot2']['weight'] = [1.0]
    text = '{"format": ' if change == 'text' else json.dumps(record)
    path.write_text(text)
    observer = ProgressObserver(2, WORLD, SPEED, ObserverParams(grid=2))
    store = ModelFile(path, NAMES)
    with pytest.raises(ModelFileError, match=str(path)):
        store.load(observer)
    assert observer.samples.sum() == 0 and observer.version == 0   # nothing taken
    logged = []
    store = ModelFile(path, NAMES)
    store.load_or_warn(observer, Logger(logged))
    assert store.state.startswith('rejected') and 'refused' in logged[-1]
    assert store.save(learned_observer()) is None and path.read_text() == text


class Logger:
    """Collects log lines (the node's logger in the planner)."""

    def __init__(self, lines):
        self.info = self.warning = lines.append


@pytest.mark.parametrize('kind', ['fifo', 'device', 'directory', 'huge'])
def test_only_a_regular_file_of_bounded_size_is_read(tmp_path, kind):
    """A FIFO would block the start-up (signals included), /dev/zero fill the memory."""
    path = tmp_path / 'observer.json'
    if kind == 'fifo':
        os.mkfifo(path)
    elif kind == 'device':
        path = Path('/dev/zero')
    elif kind == 'directory':
        path.mkdir()
    else:
        path.write_text(' ' * (MAX_MODEL_BYTES + 1) + '{}')
    store = ModelFile(path, NAMES)
    logged = []
    store.load_or_warn(ProgressObserver(2, WORLD, SPEED, ObserverParams(grid=2)), Logger(logged))
    assert store.state.startswith('rejected') and str(path) in logged[-1], logged
    assert ('not a regular file' if kind != 'huge' else 'larger than') in logged[-1]
    # Refused: never written over (a device, another program's pipe).
    assert store.save(learned_observer()) is None


def test_no_file_is_a_no_op(tmp_path):
    store = ModelFile('', NAMES)
    assert store.state == 'none' and store.save(learned_observer()) is None
    assert ModelFile(tmp_path / 'absent.json', NAMES).load(learned_observer()).endswith('new')


def test_the_planner_reads_its_model_file_and_writes_it_when_the_mission_completes(
        stack, executor, tmp_path):
    path = tmp_path / 'observer.json'
    observer = learned_observer()
    # The planner's world is 4 m with the default grid of 4: save a model of that shape.
    planner_obs = ProgressObserver(2, WORLD, SPEED)
    for i in range(2):
        weight, ysum, samples = observer.agent_record(i)
        planner_obs.restore_agent(i, np.repeat(weight, 4), np.repeat(ysum, 4), samples)
    ModelFile(path, NAMES).save(planner_obs)
    planner, fake = stack(policy='greedy', model_file=str(path))
    np.testing.assert_allclose(planner.core.model.observer.speed_factor,
                               planner_obs.speed_factor)
    assert spin_until(executor, lambda: fake.last_diag.get('model_file') == 'loaded 2 agents',
                      3.0), fake.last_diag
    path.unlink()
    fake.publish_status([DONE] * 3)    # every task done: the mission is complete
    assert spin_until(executor, path.exists, 3.0)
    record = json.loads(path.read_text())
    assert record['format'] == FORMAT and set(record['agents']) == set(NAMES)
