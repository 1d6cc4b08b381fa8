# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Event-driven decisions and the hold (mission_planner.core.trigger)."""


import numpy as np

from mission_planner.core.trigger import DecisionTrigger, state_signature
from mission_planner.peers.registry import make_peer
from mission_planner.policy.greedy import GreedyPolicy
from mission_planner.policy.protocol import DecidedBy, DecisionInputs, Scene
from planner_helpers import distance_costs, ready_core, Stub, TASKS

BOTH = np.array([True, True])


# -- through the core ------------------------------------------------------------------------

def test_urgent_events_decide_at_once_and_the_rest_waits_for_the_regular_decision():
    core = ready_core(odom_timeout=0.3)
    assert core.poll(0.0).trigger == 'input'  # the first complete inputs decide at once
    assert core.counters['mission_steps'] == 1  # and start the step grid
    assert core.poll(0.01) is None  # nothing changed
    core.set_odom(0, (3.4, 3.4), 0.02)  # robot1 jumps next to task 1: costs change
    assert core.poll(0.02) is None  # default events=urgent: waits for the timer
    core.set_status([0, 2, 0])  # a task done: also decided on the grid
    assert core.poll(0.03) is None
    d = core.decide(0.5)
    assert d.trigger == 'timer' and (d.alloc != 1).all()
    assert core.counters['mission_steps'] == 2
    core.set_odom(0, (3.4, 3.4), 0.6)  # robot2 silent since 0.0: out, seen on robot1's input
    d = core.poll(0.6, 'odom')
    assert d is not None and d.alloc[1] == -1
    core.set_odom(1, (3.5, 3.5), 0.65)  # ... and back with its next odometry
    d = core.poll(0.65, 'odom')
    assert d is not None and d.alloc[1] >= 0
    core.set_tasks(np.vstack([TASKS, [[2.0, 2.0]]]))  # the task count changes: at once
    core.set_status([0, 2, 0, 0])
    core.set_costs(distance_costs(core.odom_xy, np.vstack([TASKS, [[2.0, 2.0]]])))
    assert core.poll(0.7) is not None and core.n_tasks == 4
    none = ready_core(events='none')
    assert none.poll(0.0) is None and none.decide(0.0) is not None


def test_a_task_done_decides_at_once_for_a_route_planner_only():
    # A route planner's plan holds the agent's next task: waiting for the grid idles it.
    for name, at_once in (('auction_ls', True), ('fleet', True), ('greedy', False)):
        core = ready_core()
        if name != 'greedy':
            core.set_policy(3, make_peer(name), DecidedBy(name))
        assert core.poll(0.0) is not None
        assert core.poll(0.01) is None  # nothing changed
        core.set_status([2, 0, 0])
        d = core.poll(0.02)
        assert (d is not None) == at_once, name
        if at_once:
            assert 0 not in d.alloc.tolist() and core.poll(0.03) is None, name


def test_events_all_decides_on_odometry_that_changes_the_state_without_cascading():
    core = ready_core(agent_xy=((0.5, 0.5), (3.5, 3.5)), events='all')
    core.decide(0.0)
    assert core.alloc.tolist() == [0, 1]
    core.set_odom(0, (0.55, 0.55), 0.05)  # same greedy choice: same state
    assert core.poll(0.05) is None
    core.set_odom(0, (3.4, 3.3), 0.1)  # robot1 is now nearest task 1
    d = core.poll(0.1, 'odom')
    assert d is not None and d.changed and d.trigger == 'odom'
    assert core.poll(0.11) is None  # its own new allocation is not a change


def test_with_events_all_a_new_allocation_is_held_against_event_decisions():
    core = ready_core(events='all', hold_s=0.5, odom_timeout=0.3)
    core.decide(0.0)
    core.set_odom(0, (3.4, 3.3), 0.1)
    core.set_odom(1, (1.1, 1.1), 0.1)  # the greedy choice flips both agents
    assert core.poll(0.1) is None  # held
    core.set_odom(0, (3.4, 3.3), 0.55)
    core.set_odom(1, (1.1, 1.1), 0.55)
    d = core.poll(0.6, 'odom')  # the hold is over: the pending change is decided
    assert d is not None and d.changed and d.alloc.tolist() == [1, 0]
    core.set_status([0, 2, 0])  # a task done: decided by an event in 'all' mode ...
    assert core.poll(0.61) is None  # ... but not within the hold
    d = core.decide(0.62)  # the regular decision is never held
    assert d.changed and (d.alloc != 1).all()
    core.set_odom(0, (3.4, 3.3), 0.9)  # robot2 times out: urgent, not held
    d = core.poll(0.9)
    assert d is not None and d.alloc[1] == -1


def test_a_new_policy_makes_the_next_input_decide():
    core = ready_core(events='all')
    core.decide(0.0)
    assert core.poll(0.05) is None
    core.set_policy(3, Stub([1, 0]))
    d = core.poll(0.06)
    assert d is not None and d.alloc.tolist() == [1, 0]


# -- DecisionTrigger -------------------------------------------------------------------------

def inputs(alloc=(0, 1), costs=((0.1, 0.5), (0.5, 0.1)), done=(False, False), available=BOTH):
    return DecisionInputs(np.array(alloc, dtype=np.int64), np.array(costs), np.array(done),
                        np.asarray(available))


def test_only_availability_and_the_task_count_are_urgent():
    trigger = DecisionTrigger()
    assert trigger.is_urgent(2, BOTH)  # nothing decided yet
    trigger.decided(0.0, GreedyPolicy(), inputs(), changed=True)
    assert not trigger.is_urgent(2, BOTH)
    assert trigger.is_urgent(3, BOTH)
    assert trigger.is_urgent(2, np.array([True, False]))


def test_which_inputs_may_decide_per_event_mode_and_hold():
    trigger = DecisionTrigger()
    trigger.decided(1.0, GreedyPolicy(), inputs(), changed=True)
    # (``none`` decides nothing on inputs: the core does not ask, test_planner_core.py.)
    for urgent, events, now, may in [
            (True, 'urgent', 1.0, True), (True, 'all', 1.0, True),
            (False, 'urgent', 5.0, False), (False, 'all', 1.2, False),
            (False, 'all', 1.5, True)]:
        assert trigger.may_decide(now, urgent, events=events, hold_s=0.5) == may
    assert trigger.holding(1.49, 0.5) and not trigger.holding(1.5, 0.5)
    trigger.decided(2.0, GreedyPolicy(), inputs(), changed=False)  # unchanged: no new hold
    assert not trigger.holding(2.0, 0.5)


def test_a_decision_is_not_a_change_of_the_state_it_leaves():
    trigger, greedy = DecisionTrigger(), GreedyPolicy()
    trigger.decided(0.0, greedy, inputs(), changed=True)
    assert not trigger.state_changed(greedy, inputs())
    swapped = inputs(costs=((0.5, 0.1), (0.1, 0.5)))  # greedy would now pick [1, 0]
    assert trigger.state_changed(greedy, swapped)
    trigger.forget()
    assert trigger.state_changed(greedy, inputs())


def test_the_state_is_signed_once_after_the_decision():
    stub = Stub([0, 1])
    trigger = DecisionTrigger()
    trigger.decided(0.0, stub, inputs(), changed=True)
    assert stub.calls == 0  # signed lazily, when the next input asks
    trigger.state_changed(stub, inputs())
    trigger.state_changed(stub, inputs())
    assert stub.calls == 3  # the left state once, each asked state once


class Encoded:
    """An encoding whose state is the rounded costs: what the signature must follow."""

    def encode(self, alloc, costs, done):
        return (tuple(alloc), tuple(round(c, 1) for row in costs for c in row)), None


def test_the_signature_is_the_encoding_for_policies_with_one():
    stub = Stub([0, 1])
    stub.enc = Encoded()
    a = state_signature(stub, inputs())
    assert a == state_signature(stub, inputs(costs=((0.11, 0.5), (0.5, 0.1))))
    assert a != state_signature(stub, inputs(costs=((0.3, 0.5), (0.5, 0.1))))
    assert a != state_signature(stub, inputs(done=(True, False)))
    assert a != state_signature(stub, inputs(available=np.array([True, False])))
    assert stub.calls == 0  # the encoding is the state: the policy is not asked


def test_signing_the_state_leaves_a_route_peers_plan_alone():
    peer = make_peer('auction_ls')
    xy = np.array([[0.2, 0.2], [0.8, 0.8]])
    tasks = np.array([[0.3, 0.2], [0.9, 0.8], [0.5, 0.5]])
    scene = Scene(xy, tasks, 0.185)
    view = DecisionInputs(np.array([-1, -1]), distance_costs(xy, tasks), np.zeros(3, bool), BOTH,
                        scene)
    first = peer.decide(view)
    plan, decisions = peer.plan, peer.decisions
    assert state_signature(peer, view) == state_signature(peer, view)
    assert peer.plan == plan and peer.decisions == decisions
    assert np.array_equal(peer.decide(view), first)
