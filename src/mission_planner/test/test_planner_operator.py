# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The operator in the loop, planner side: pins, forbids and cancelled tasks in every policy."""

import json

import numpy as np
import pytest
from std_msgs.msg import String

from mission_common import qos
from mission_common.node_main import EXIT_STARTUP
from mission_common.operator_state import OperatorState, state_message
from mission_common.testing import spin_until
from mission_planner.peers.registry import make_peer, PEER_NAMES
from mission_planner.policy.protocol import DecidedBy
from planner_helpers import AGENTS, ready_core
from planner_stack import stack_factory

#: Seconds a wait over topics may take (a loaded machine).
WAIT_S = 10.0

stack = pytest.fixture(stack_factory, name='stack')


def operator(pins=(), forbidden=()):
    state = OperatorState(2)
    state.pins = dict(pins)
    state.forbidden = set(forbidden)
    return state


def core_with(name, **kwargs):
    core = ready_core(**kwargs)
    if name != 'greedy':
        core.set_policy(3, make_peer(name), DecidedBy(name))
    return core


@pytest.mark.parametrize('name', PEER_NAMES)
def test_a_pinned_agent_is_held_on_its_task_by_every_policy(name):
    core = core_with(name)
    assert core.decide(0.0).alloc.tolist() == [0, 1]
    core.set_operator(operator(pins={0: 2}))
    for t in (0.1, 0.2, 0.3):
        d = core.decide(t)
        assert d.alloc[0] == 2 and d.alloc[1] in (0, 1), d.alloc
        assert d.pinned.tolist() == [2, -1]
    # Done: the pin is over, the task is never allocated again.
    core.set_status((0, 0, 2))
    assert 2 not in core.decide(0.4).alloc.tolist()


def test_a_pin_released_before_its_task_shows_done_holds_until_the_status_comes():
    # robot1 pinned to task 2 (the far one); greedy alone would send it to task 0.
    core = ready_core(hold_s=0.5)
    core.set_operator(operator(pins={0: 2}))
    assert core.decide(0.0).alloc[0] == 2
    # The server ended the pin (task 2 done) but its status is not here yet: still on 2.
    core.set_operator(operator())
    assert core.decide(0.1).alloc[0] == 2
    core.set_status((0, 0, 2))
    assert 2 not in core.decide(0.2).alloc.tolist()


def test_a_released_pin_whose_task_stays_open_ends_after_hold_s():
    core = ready_core(hold_s=0.5)
    core.set_operator(operator(pins={0: 2}))
    assert core.decide(0.0).alloc[0] == 2
    core.set_operator(operator())  # the operator's own release: no status follows
    assert core.decide(0.1).alloc[0] == 2
    assert core.decide(0.7).alloc.tolist() == [0, 1]


@pytest.mark.parametrize('name', PEER_NAMES)
def test_a_forbidden_pair_is_never_allocated_even_with_costs_without_inf(name):
    core = core_with(name)
    assert core.decide(0.0).alloc.tolist() == [0, 1]
    # The task server's costs here know nothing of the forbid: the planner applies it.
    core.set_operator(operator(forbidden={(1, 1)}))
    for t in (0.1, 0.2):
        alloc = core.decide(t).alloc.tolist()
        assert alloc[1] != 1, alloc
    assert np.isinf(core.last.inputs.costs[1, 1])


def test_every_agent_pinned_leaves_nothing_to_decide():
    core = ready_core()
    core.set_operator(operator(pins={0: 1, 1: 0}))
    d = core.decide(0.0)
    assert d.alloc.tolist() == [1, 0] and d.decided_by == DecidedBy.PINNED


def test_an_unavailable_pinned_agent_leaves_its_task_to_the_others():
    core = ready_core()
    core.set_operator(operator(pins={1: 0}))
    core.set_odom(0, (0.5, 0.5), 5.0)  # robot2's odometry is 5 s old: unavailable
    assert core.decide(5.0).alloc.tolist() == [0, -1]


@pytest.mark.parametrize('name', PEER_NAMES)
def test_cancelled_tasks_are_finished_for_every_policy(name):
    core = core_with(name, status=(3, 0, 0))
    alloc = core.decide(0.0).alloc.tolist()
    assert 0 not in alloc and not core.mission_complete
    core.set_status((3, 2, 3))
    assert core.mission_complete and core.decide(0.1).decided_by == DecidedBy.COMPLETE
    assert core.stats(0.1)['tasks_cancelled'] == 2


def test_route_peers_get_a_scene_from_the_snapshot():
    core = core_with('auction_ls', step=0.5, task_radius=0.1)
    core.decide(0.0)
    scene = core.last.inputs.scene
    assert scene.step == 0.5 and scene.radius.tolist() == [0.1] * 3
    assert scene.agent_xy.tolist() == [[0.5, 0.5], [3.5, 3.5]]
    assert ready_core().decide(0.0).inputs.scene is None  # greedy needs none


# -- over topics -------------------------------------------------------------------------------

def test_operator_assign_over_topics_holds_within_two_periods(stack, executor, ros_context):
    planner, fake = stack(policy='auction_ls')
    assert spin_until(executor, lambda: fake.last_alloc == [0, 1], 3.0)
    pub = fake.create_publisher(String, 'operator/state', qos.LATCHED)
    pub.publish(String(data='not json'))
    assert spin_until(executor, lambda: planner.rejected.get('operator/state:malformed_state'),
                      2.0), planner.rejected
    explanations = []
    fake.create_subscription(String, 'mission/explanation',
                             lambda m: explanations.append(json.loads(m.data)), qos.LATCHED)
    pub.publish(String(data=state_message(operator(pins={1: 2}, forbidden={(0, 1)}), AGENTS)))
    period = 1.0 / planner.config.decision_rate
    assert spin_until(executor, lambda: fake.last_alloc[1] == 2, 2 * period + 0.1), fake.allocs
    assert spin_until(executor, lambda: len(explanations) > 3, 2.0)
    assert all(a[1] == 2 and a[0] != 1 for a in fake.allocs[fake.allocs.index(fake.last_alloc):])
    last = explanations[-1]
    assert last['agents'][1]['why'] == 'pinned' and last['agents'][1]['task'] == 2
    assert last['agents'][0]['forbidden'] == [1] and last['decided_by'] == 'auction_ls'
    assert set(last['plan']) == set(AGENTS)


def test_a_task_server_with_the_agents_in_another_order_is_refused(stack, executor, capfd):
    """The first state with the same names in another order stops the planner (exit 2).

    Allocations are by agent index: each robot would be sent the other's task.
    """
    planner, fake = stack(policy='greedy')
    pub = fake.create_publisher(String, 'operator/state', qos.LATCHED)
    pub.publish(String(data=state_message(operator(), tuple(reversed(AGENTS)))))
    assert spin_until(executor, lambda: planner.finished.done(), WAIT_S)
    assert planner.finished.result() == EXIT_STARTUP and planner.failed
    log = capfd.readouterr().err
    assert "the task server's agents ['robot2', 'robot1'] are not this planner's " \
           "['robot1', 'robot2']" in log, log


def test_a_later_state_with_the_agents_in_another_order_is_rejected(stack, executor):
    planner, fake = stack(policy='greedy')
    pub = fake.create_publisher(String, 'operator/state', qos.LATCHED)
    pub.publish(String(data=state_message(operator(pins={1: 2}), AGENTS)))
    assert spin_until(executor, lambda: planner.core.operator.pins == {1: 2}, WAIT_S)
    pub.publish(String(data=state_message(operator(), tuple(reversed(AGENTS)))))
    assert spin_until(executor, lambda: planner.rejected.get('operator/state:wrong_agents'),
                      WAIT_S), planner.rejected
    assert planner.core.operator.pins == {1: 2} and not planner.failed
