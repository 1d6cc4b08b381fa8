# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The decision itself (core.allocation): who decides, and never an invalid action."""

import math

import numpy as np
import pytest

from mission_planner.core.allocation import (
    AllocationError,
    check_allocation,
    checked_allocation,
    PolicyTable,
)
from mission_planner.policy.greedy import GreedyPolicy
from mission_planner.policy.protocol import DecidedBy, DecisionInputs, DecisionTrace, NO_TRACE
from planner_helpers import distance_costs, ready_core, Stub


def inputs(costs, done=(False, False, False), available=(True, True), alloc=(-1, -1)):
    return DecisionInputs(np.array(alloc, dtype=np.int64), np.asarray(costs, dtype=float),
                        np.array(done), np.array(available))


# -- the allocation invariant -----------------------------------------------------------------

def test_check_allocation_refuses_every_invalid_joint_action():
    costs = np.array([[1.0, math.inf, 1.0], [1.0, 1.0, 1.0]])
    done = np.array([False, False, True])
    check_allocation(np.array([0, 1]), 2, costs, done, np.array([True, True]))
    check_allocation(np.array([-1, -1]), 2, costs, done)
    bad = [
        (np.array([0, 0]), {}),  # dual allocation
        (np.array([0]), {}),  # wrong size
        (np.array([0.0, 1.0]), {}),  # not integers
        (np.array([-2, 0]), {}),  # below -1
        (np.array([3, 0]), {'costs': costs}),  # unknown task
        (np.array([1, 0]), {'costs': costs}),  # forbidden pair (inf)
        (np.array([2, 0]), {'done': done}),  # done task
        (np.array([0, 1]), {'available': np.array([True, False])}),  # unavailable agent
    ]
    for alloc, kwargs in bad:
        with pytest.raises(AllocationError):
            check_allocation(alloc, 2, **kwargs)


def test_a_dual_allocation_from_the_policy_is_replaced_by_greedy():
    core = ready_core()
    core.set_policy(3, Stub([1, 1]))
    d = core.decide(0.1)
    assert d.decided_by == DecidedBy.GREEDY_INVALID
    assert core.counters['invalid_actions'] == 1
    check_allocation(d.alloc, 2)
    assert d.alloc.tolist() == [0, 1]  # greedy: robot1 nearest task 0, robot2 task 1


def test_forbidden_pairs_done_tasks_and_unavailable_agents_are_masked():
    core = ready_core(status=(2, 0, 0))
    costs = distance_costs(core.odom_xy)
    costs[1, 1] = math.inf  # robot2 may not do task 1
    core.set_costs(costs)
    d = core.decide(0.1)
    assert 0 not in d.alloc.tolist() and d.alloc[1] != 1
    check_allocation(d.alloc, 2, core.live_costs(), core.snapshot.done)
    # robot1 drops out: its allocation is forced to -1 through the mask.
    core.set_odom(1, core.odom_xy[1], 5.0)
    d = core.decide(5.0)
    assert d.alloc[0] == -1 and d.alloc[1] == 2


def test_unvisited_states_fall_back_to_greedy_and_are_counted():
    core = ready_core()
    core.set_policy(3, Stub([0, 1], last=DecisionTrace(17, math.nan, True)))
    d = core.decide(0.1)
    assert d.decided_by == DecidedBy.GREEDY_UNVISITED and d.state_index == 17
    assert core.counters['greedy_fallbacks'] == 1
    core.set_policy(3, Stub([0, 1], last=DecisionTrace(5, 2.5, False)))
    d = core.decide(0.2)
    assert (d.decided_by, d.state_index, d.value) == (DecidedBy.LEARNED, 5, 2.5)
    stats = core.stats(0.2)
    assert stats['state_index'] == 5 and stats['value'] == '2.5000'


def test_every_task_done_means_nobody_allocated():
    core = ready_core(status=(2, 2, 2))
    d = core.decide(0.1)
    assert d.decided_by == DecidedBy.COMPLETE and (d.alloc == -1).all()
    assert core.mission_complete and core.complete_at == 0.1


# -- PolicyTable -----------------------------------------------------------------------------

def test_the_policy_table_reports_who_decides_each_count():
    greedy, learned = GreedyPolicy(), Stub([0, 1])
    table = PolicyTable(greedy)
    assert not table.covers(3)
    assert table.select(3, False) == (greedy, DecidedBy.GREEDY_NO_POLICY)
    table.set(3, learned)
    table.set(2, None, 'greedy')  # a plain label string is taken as its DecidedBy
    assert table.covers(3) and table.covers(2)
    assert table.select(3, False) == (learned, DecidedBy.LEARNED)
    policy, label = table.select(2, False)
    assert policy is greedy and label is DecidedBy.GREEDY
    assert table.select(3, True) == (greedy, DecidedBy.GREEDY_WATCHDOG)
    with pytest.raises(ValueError):
        table.set(4, None, 'nobody')


# -- checked_allocation ----------------------------------------------------------------------

def test_a_valid_action_is_kept_with_the_policy_trace():
    trace = DecisionTrace(9, 1.5, False)
    out = checked_allocation(Stub([1, 0], last=trace), DecidedBy.LEARNED, GreedyPolicy(),
                             inputs(np.ones((2, 3))))
    assert out.alloc.tolist() == [1, 0] and out.alloc.dtype == np.int64
    assert (out.decided_by, out.trace, out.invalid) == (DecidedBy.LEARNED, trace, False)


def test_an_action_violating_a_mask_is_replaced_by_greedy_and_flagged():
    costs = np.array([[1.0, math.inf, 3.0], [2.0, 1.0, 3.0]])
    cases = [(Stub([1, 0]), {}),  # forbidden pair
             (Stub([0, 2]), {'done': (False, False, True)}),  # done task
             (Stub([0, 1]), {'available': (True, False)})]  # unavailable agent
    for stub, kwargs in cases:
        ins = inputs(costs, **kwargs)
        out = checked_allocation(stub, DecidedBy.LEARNED, GreedyPolicy(), ins)
        assert out.invalid and out.decided_by == DecidedBy.GREEDY_INVALID
        check_allocation(out.alloc, 2, ins.costs, ins.done, ins.available)


def test_an_unvisited_state_keeps_its_trace_even_when_the_action_is_invalid():
    trace = DecisionTrace(4, math.nan, True)
    out = checked_allocation(Stub([0, 0], last=trace), DecidedBy.LEARNED, GreedyPolicy(),
                             inputs(np.ones((2, 3))))
    assert out.invalid and out.trace.fallback and out.decided_by == DecidedBy.GREEDY_INVALID
    out = checked_allocation(Stub([0, 1], last=trace), DecidedBy.LEARNED, GreedyPolicy(),
                             inputs(np.ones((2, 3))))
    assert not out.invalid and out.decided_by == DecidedBy.GREEDY_UNVISITED


def test_nobody_is_allocated_once_every_task_is_done_and_the_policy_is_not_asked():
    stub = Stub([0, 1])
    out = checked_allocation(stub, DecidedBy.LEARNED, GreedyPolicy(),
                             inputs(np.zeros((2, 2)), done=(True, True)))
    assert out.alloc.tolist() == [-1, -1] and out.decided_by == DecidedBy.COMPLETE
    assert out.trace is NO_TRACE and stub.calls == 0


def test_a_bug_in_greedy_itself_raises():
    out_of_range = Stub([5, 5])
    with pytest.raises(AllocationError):
        checked_allocation(Stub([0, 0]), DecidedBy.LEARNED, out_of_range,
                           inputs(np.ones((2, 3))))
