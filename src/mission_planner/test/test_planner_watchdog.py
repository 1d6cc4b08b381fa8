# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The live-lock watchdog: greedy while the policy makes no task progress (watchdog)."""

import math

import numpy as np

from mission_planner.core.watchdog import LivelockWatchdog
from mission_planner.policy.protocol import DecidedBy
from planner_helpers import ready_core, Stub

BOTH = np.array([True, True])
OPEN = np.array([False, False, False])


# -- through the core ------------------------------------------------------------------------

def test_watchdog_switches_to_greedy_without_progress_and_back_when_it_resumes():
    core = ready_core(livelock_steps=3)
    lazy = Stub([-1, -1])  # a policy that never allocates: a live-lock
    core.set_policy(3, lazy)
    labels = [core.decide(0.1 * k).decided_by for k in range(1, 5)]
    assert labels == [DecidedBy.LEARNED, DecidedBy.LEARNED, DecidedBy.GREEDY_WATCHDOG,
                      DecidedBy.GREEDY_WATCHDOG]
    assert core.watchdog_active and core.counters['watchdog_activations'] == 1
    assert core.alloc.tolist() == [0, 1]
    assert core.stats(0.4)['watchdog_active'] is True
    # The agents move toward their tasks: greedy goes on until a task is done.
    core.set_odom(0, (0.8, 0.8), 0.45)
    core.set_odom(1, (3.2, 3.2), 0.45)
    assert core.decide(0.5).decided_by == DecidedBy.GREEDY_WATCHDOG
    assert core.steps_without_progress == 0
    core.set_status([2, 0, 0])
    assert core.decide(0.6).decided_by == DecidedBy.LEARNED
    assert not core.watchdog_active and lazy.calls >= 3


def test_approaching_a_task_is_progress_but_the_first_sight_of_a_pair_is_not():
    core = ready_core(livelock_steps=3)
    core.decide(0.1)  # nobody allocated yet: 1; greedy allocates [0, 1]
    core.decide(0.2)  # first sight of both pairs: 2
    assert core.steps_without_progress == 2 and not core.watchdog_active
    core.set_odom(0, (0.6, 0.6), 0.25)
    core.decide(0.3)
    assert core.steps_without_progress == 0 and not core.watchdog_active
    for t in (0.4, 0.5, 0.6):
        core.decide(t)
    assert core.watchdog_active


def test_an_agent_dwelling_at_its_task_is_progress():
    """A long dwell (12 s and more) is work being done, not a live-lock."""
    core = ready_core(livelock_steps=3, odom_timeout=100.0)
    core.decide(0.1)  # greedy allocates [0, 1]
    # robot1 arrives at task 0 (1, 1) and dwells there; robot2 stays where it is.
    core.set_odom(0, (1.0, 1.0), 0.15)
    for k in range(2, 40):   # 0.5 s apart: 19 s at the task
        core.set_odom(0, (1.0, 1.0), 0.5 * k)
        core.decide(0.5 * k)
    assert not core.watchdog_active and core.counters['watchdog_activations'] == 0
    assert core.steps_without_progress == 0


def test_a_done_task_counts_as_progress_and_livelock_steps_0_disables_the_watchdog():
    core = ready_core(livelock_steps=2)
    core.set_policy(3, Stub([-1, -1]))
    core.decide(0.1)
    core.set_status([2, 0, 0])
    core.decide(0.2)
    core.decide(0.3)
    assert not core.watchdog_active
    off = ready_core(livelock_steps=0)
    off.set_policy(3, Stub([-1, -1]))
    for k in range(30):
        off.decide(0.1 * k)
    assert not off.watchdog_active


def test_event_decisions_do_not_count_for_the_watchdog():
    core = ready_core(livelock_steps=2)
    core.set_policy(3, Stub([-1, -1]))
    for k in range(5):
        core.decide(0.1 * k, 'probe')
    assert core.steps_without_progress == 0 and not core.watchdog_active


# -- LivelockWatchdog ------------------------------------------------------------------------

def update(watchdog, distance, done=OPEN, alloc=(0, 1), available=BOTH, limit=3):
    return watchdog.update(done, np.array(alloc), available, distance, limit=limit,
                           progress_eps=0.01)


def test_the_watchdog_reports_when_it_switches_on_and_off():
    watchdog = LivelockWatchdog(2)
    watchdog.resize(3)
    still = {0: 1.0, 1: 2.0}
    changes = [update(watchdog, lambda i, j: still[i]) for _ in range(4)]
    assert changes == [False, False, True, False] and watchdog.active
    assert watchdog.steps_without_progress == 4
    assert not update(watchdog, lambda i, j: 0.5)  # closer than ever: progress ...
    assert watchdog.steps_without_progress == 0
    assert watchdog.active  # ... but approaching alone does not end it
    assert update(watchdog, lambda i, j: 0.5, done=np.array([True, False, False]))
    assert not watchdog.active and watchdog.steps_without_progress == 0


def test_small_moves_unavailable_agents_and_done_tasks_are_no_progress():
    watchdog = LivelockWatchdog(2)
    watchdog.resize(2)
    done = np.array([False, True])
    update(watchdog, lambda i, j: 1.0, done=done, limit=10)  # task 1 completed: progress
    assert watchdog.steps_without_progress == 0
    for d in (0.995, 0.992):  # within progress_eps of the best
        update(watchdog, lambda i, j, d=d: d, done=done, limit=10)
    assert watchdog.steps_without_progress == 2
    update(watchdog, lambda i, j: 0.1, done=done, available=np.array([False, True]), limit=10)
    update(watchdog, lambda i, j: math.nan, done=done, limit=10)
    assert watchdog.steps_without_progress == 4  # robot2's task 1 is done: never progress


def test_resize_keeps_what_is_known_of_the_remaining_tasks():
    watchdog = LivelockWatchdog(1)
    watchdog.resize(2)
    update(watchdog, lambda i, j: 1.0, done=np.array([False, False]), alloc=(1,),
           available=np.array([True]))
    watchdog.resize(3)
    update(watchdog, lambda i, j: 0.5, done=OPEN, alloc=(1,), available=np.array([True]))
    assert watchdog.steps_without_progress == 0  # 1.0 -> 0.5 on task 1: progress
