# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The planner's guided learning, core side (no ROS) and over topics."""

import numpy as np
import pytest
from std_msgs.msg import Empty, String

from mission_common import qos
from mission_common.operator_state import OperatorState, state_message
from mission_common.testing import spin_until
from mission_planner.guided.learning import (
    default_policy_dir,
    GuidedLearning,
    MAX_GUIDED_VERSIONS,
)
from mission_planner.learning.policy_file import load_policy, read_meta, shipped_policy_path
from mission_planner.node.params import PlannerParams
from mission_planner.policy.protocol import DecidedBy
from planner_helpers import AGENTS, ready_core
from planner_stack import stack_factory

stack = pytest.fixture(stack_factory, name='stack')


@pytest.fixture(scope='module')
def shipped():
    return load_policy(shipped_policy_path(2, 3, 'order'))


def pinned(pins=(), forbidden=()):
    state = OperatorState(2)
    state.pins, state.forbidden = dict(pins), set(forbidden)
    return state


def learned_core(shipped, tmp_path, **kwargs):
    guided = GuidedLearning(AGENTS, 4.0, str(tmp_path), **kwargs)
    core = ready_core(guided=guided)
    core.set_policy(3, shipped, DecidedBy.LEARNED)   # the core hands it to guided learning
    return core, guided


def test_default_directory_is_under_ros_home():
    assert str(default_policy_dir({'ROS_HOME': '/srv/ros'})) == \
        '/srv/ros/mission_planner/policies'
    assert default_policy_dir({}).parts[-3:] == ('.ros', 'mission_planner', 'policies')


def test_a_new_pin_against_the_planner_adapts_costs_and_q(shipped, tmp_path):
    core, guided = learned_core(shipped, tmp_path)
    first = core.decide(0.0)
    assert first.alloc.tolist() == [0, 1] and first.decided_by == DecidedBy.LEARNED
    base = core.last.inputs.costs.copy()
    lines = core.set_operator(pinned(pins={1: 2}))
    assert len(lines) == 1 and 'override robot2 -> task 2' in lines[0]
    assert guided.adapter.overrides == 1 and guided.adapter.q_updates == 1
    d = core.decide(0.5)
    assert d.alloc.tolist() == [0, 2]
    assert d.policy is not shipped and not np.array_equal(d.policy.q, shipped.q)
    # robot2 now pays for the north-east region (task 1), nobody else for anything.
    extra = d.inputs.costs - base
    assert extra[1, 1] == pytest.approx(0.25) and np.count_nonzero(extra.round(9)) == 1
    # A new pin of a pinned agent: its old task was the operator's choice, not the planner's.
    weights = {f: w.copy() for f, w in guided.adapter.preference.weights.items()}
    assert core.set_operator(pinned(pins={1: 1}))
    assert guided.adapter.overrides == 2
    assert {f: w.tolist() for f, w in guided.adapter.preference.weights.items()} == \
        {f: w.tolist() for f, w in weights.items()}
    # The same state again is no new override; a forbid is a lesson.
    assert core.set_operator(pinned(pins={1: 1})) == []
    assert core.set_operator(pinned(pins={1: 1}, forbidden={(0, 2)}))
    assert guided.adapter.forbids == 1 and guided.adapter.overrides == 2


def test_saves_write_new_versions_and_shutdown_only_after_learning(shipped, tmp_path):
    core, guided = learned_core(shipped, tmp_path)
    core.decide(0.0)
    assert guided.save('shutdown') == ([], '')          # nothing learned
    core.set_operator(pinned(pins={1: 2}))
    paths, line = guided.save('shutdown')
    assert [p.name for p in paths] == ['order_2x3.guided-1.npz'] and 'saved' in line
    assert guided.save('shutdown') == ([], '')          # nothing new since
    core.set_operator(pinned(pins={1: 2}, forbidden={(0, 2)}))
    paths, _ = guided.save('request')
    assert [p.name for p in paths] == ['order_2x3.guided-2.npz']
    meta = read_meta(paths[0])
    assert meta['guided']['overrides'] == 1 and meta['guided']['q_updates'] == 1
    assert meta['guided']['forbids'] == 1
    stats = guided.stats()
    assert stats['guided_saves'] == 2 and stats['guided_save_requests'] == 1
    assert stats['guided_preference'] == 'robot1@region:1,0=0.25 robot2@region:1,1=0.25'


def test_guided_learning_off_learns_nothing(shipped, tmp_path):
    core, guided = learned_core(shipped, tmp_path, enabled=False)
    core.decide(0.0)
    assert core.set_operator(pinned(pins={1: 2})) == []
    assert guided.adapter.overrides == 0


def test_a_pin_over_topics_adapts_and_a_save_request_writes_a_file(stack, executor, tmp_path):
    planner, fake = stack(policy='learned', guided_policy_dir=str(tmp_path))
    assert spin_until(executor, lambda: fake.last_alloc == [0, 1], 3.0)
    learning = planner.core.guided
    pub = fake.create_publisher(String, 'operator/state', qos.LATCHED)
    pub.publish(String(data=state_message(pinned(pins={1: 2}), AGENTS)))
    assert spin_until(executor, lambda: learning.adapter.overrides == 1, 2.0)
    assert learning.adapter.q_updates == 1
    assert learning.adapter.preference.effective()['region:1,1'].tolist() == [0.0, 0.25]
    assert spin_until(executor, lambda: fake.last_alloc == [0, 2], 2.0)
    save = fake.create_publisher(Empty, 'operator/save_policy', qos.RELIABLE)
    assert spin_until(executor, lambda: save.get_subscription_count() > 0, 2.0)
    save.publish(Empty())
    written = tmp_path / 'order_2x3.guided-1.npz'
    assert spin_until(executor, written.exists, 3.0), list(tmp_path.iterdir())
    assert read_meta(written)['guided']['overrides'] == 1
    adapted = load_policy(written)
    assert not np.array_equal(adapted.q, load_policy(shipped_policy_path(2, 3, 'order')).q)


def test_allow_undoes_what_the_forbids_of_the_pair_taught(shipped, tmp_path):
    """Four forbid / allow cycles of (robot2, task 0): nothing learned stays.

    No task of its region is forbidden by the preference any more (it was: the term reaches 1
    after four forbids, which forbade every task of the region).
    """
    core, guided = learned_core(shipped, tmp_path)
    core.decide(0.0)
    for _ in range(4):
        assert core.set_operator(pinned(forbidden={(1, 0)}))
        assert core.set_operator(pinned()) == [
            'guided: allow robot2 task 0; what its forbids taught is undone']
    assert guided.adapter.forbids == 4
    assert guided.adapter.preference.effective() == {}
    assert guided.stats()['guided_preference'] == ''
    costs = np.ones((2, 3))
    np.testing.assert_array_equal(guided.adapter.costs(costs, core.snapshot.xy, np.zeros(3)),
                                  costs)
    # Forbids of another pair in the same region stay what they taught.
    core.set_operator(pinned(forbidden={(1, 0)}))
    core.set_operator(pinned(forbidden={(1, 0), (1, 2)}))
    core.set_operator(pinned(forbidden={(1, 2)}))
    assert guided.adapter.preference.effective() == {
        'region:1,0': pytest.approx(np.array([0.0, 0.25]))}


def test_a_save_request_writes_only_what_was_learned_since_and_versions_are_bounded(
        shipped, tmp_path):
    core, guided = learned_core(shipped, tmp_path)
    core.decide(0.0)
    # Nothing learned: refused and counted, nothing written (a flood of requests fills no disk).
    for _ in range(3):
        assert guided.save('request') == (
            [], 'guided policy not saved (request): nothing to save: nothing learned since '
                'the last save')
    assert guided.stats()['guided_save_refusals'] == 3 and list(tmp_path.iterdir()) == []
    assert guided.stats()['guided_save_requests'] == 3
    for k in range(MAX_GUIDED_VERSIONS + 3):
        state = pinned(forbidden={(k % 2, k % 3)})
        assert core.set_operator(state), k
        assert guided.save('request')[0], k
        assert guided.save('request')[0] == []
    names = sorted(p.name for p in tmp_path.iterdir())
    kept = list(range(4, MAX_GUIDED_VERSIONS + 4))
    assert names == sorted(f'order_2x3.guided-{n}.npz' for n in kept), names
    assert guided.stats()['guided_save_refusals'] == 3 + MAX_GUIDED_VERSIONS + 3


def test_a_policy_directory_that_is_a_file_is_said_so(shipped, tmp_path):
    a_file = tmp_path / 'passwd'
    a_file.write_text('root:x:0:0\n')
    with pytest.raises(ValueError, match=f'guided_policy_dir {a_file} is not a directory'):
        PlannerParams(guided_policy_dir=str(a_file)).validate()
    core, guided = learned_core(shipped, a_file)
    core.decide(0.0)
    core.set_operator(pinned(pins={1: 2}))
    paths, line = guided.save('request')
    assert paths == [] and f'{a_file}: is not a directory' in line, line
    assert a_file.read_text() == 'root:x:0:0\n'
