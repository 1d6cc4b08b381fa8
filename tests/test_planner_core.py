"""The planner's pure core (mission_planner.planner_core): state, masks, goals, watchdog.

No ROS: time is passed in explicitly. The closed-loop tests drive the core with a small
continuous-time world built from the project's own motion, cost and progress functions (the
same code the nodes run), so a mission is decided end to end in milliseconds.
"""

import math

import numpy as np
import pytest

from mission_common.costs import cost_matrix, coupling_costs
from mission_common.mission import random_mission
from mission_common.motion import step_toward, wander
from mission_common.progress import task_status, update_progress
from mission_planner.planner_core import (
    AllocationError,
    check_allocation,
    COMPLETE,
    CoreSettings,
    GREEDY,
    GREEDY_INVALID,
    GREEDY_NO_POLICY,
    GREEDY_UNVISITED,
    GREEDY_WATCHDOG,
    LEARNED,
    PlannerCore,
)
from mission_planner.policies import Decision as PolicyDecision
from mission_planner.policies import GreedyPolicy
from mission_planner.policy_file import DEFAULT_ENCODING, load_policy, shipped_policy_path

AGENTS = ('robot1', 'robot2')
TASKS = np.array([[1.0, 1.0], [3.0, 3.0], [3.0, 1.0]])


def distance_costs(agent_xy, task_xy=TASKS):
    d = agent_xy[:, None, :] - task_xy[None, :, :]
    return np.sqrt((d * d).sum(-1))


def ready_core(agent_xy=((0.5, 0.5), (3.5, 3.5)), status=(0, 0, 0), now=0.0, **settings):
    """Build a core with tasks, costs and status for 2 agents x 3 tasks and fresh odometry."""
    core = PlannerCore(AGENTS, CoreSettings(**settings))
    agent_xy = np.asarray(agent_xy, dtype=float)
    for i, xy in enumerate(agent_xy):
        core.set_odom(i, xy, now)
    core.set_tasks(TASKS)
    core.set_costs(distance_costs(agent_xy))
    core.set_status(status)
    core.set_policy(3, None, GREEDY)
    return core


class Stub:
    """A policy returning a fixed allocation, optionally reporting a learned-policy Decision."""

    name = 'stub'

    def __init__(self, alloc, last=None):
        self.alloc = np.asarray(alloc, dtype=np.int64)
        self.last = last
        self.calls = 0

    def decide(self, alloc, costs, done, available=None):
        self.calls += 1
        return self.alloc.copy()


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
    assert d.decided_by == GREEDY_INVALID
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


# -- inputs ------------------------------------------------------------------------------------

def test_not_ready_until_poses_costs_and_status_agree():
    core = PlannerCore(AGENTS)
    core.set_policy(3, None, GREEDY)
    assert core.decide(0.0) is None and core.poll(0.0) is None
    core.set_tasks(TASKS)
    core.set_costs(np.ones((2, 3)))
    assert not core.ready and core.decide(0.0) is None
    core.set_status([0, 0, 0])
    assert core.ready and core.n_tasks == 3


def test_a_message_of_the_wrong_size_never_replaces_the_last_good_snapshot():
    core = ready_core()
    good = core.snapshot
    core.set_tasks(np.zeros((5, 2)))  # 5 poses: no costs or status agree
    core.set_status([0, 0])  # 2 statuses: neither
    assert core.snapshot is good and core.n_tasks == 3
    # The server republishes costs for 3 tasks: the snapshot follows with the 3-task poses.
    core.set_costs(np.full((2, 3), 2.0))
    assert core.n_tasks == 3 and core.snapshot.costs[0, 0] == 2.0
    np.testing.assert_array_equal(core.snapshot.xy, TASKS)
    with pytest.raises(ValueError):
        core.set_costs(np.ones((3, 3)))  # rows must be the agents (the node rejects it first)


def test_an_added_task_is_used_once_all_three_topics_have_it():
    core = ready_core()
    core.decide(0.1)
    xy4 = np.vstack([TASKS, [[0.2, 3.8]]])
    core.set_tasks(xy4)
    core.set_status([0, 0, 0, 0])
    assert core.n_tasks == 3
    core.set_costs(distance_costs(core.odom_xy, xy4))
    assert core.n_tasks == 4
    assert not core.has_policy_for(4)
    d = core.decide(0.2)
    assert d.decided_by == GREEDY_NO_POLICY  # the node resolves a policy per task count
    check_allocation(d.alloc, 2, core.live_costs(), core.snapshot.done)


def test_costs_received_before_odometry_use_the_first_odometry_as_reference():
    core = PlannerCore(AGENTS)
    core.set_tasks(TASKS)
    core.set_costs(distance_costs(np.array([[0.5, 0.5], [3.5, 3.5]])))
    core.set_status([0, 0, 0])
    core.set_odom(0, (0.5, 0.5), 0.0)
    core.set_odom(1, (3.5, 3.5), 0.0)
    core.set_odom(0, (1.0, 0.5), 0.1)
    assert core.live_costs()[0, 0] == pytest.approx(0.5)


def test_live_costs_advance_with_odometry_keeping_inf_and_done():
    core = ready_core(status=(0, 0, 2))
    costs = distance_costs(core.odom_xy)
    costs[0, 1] = math.inf
    costs[:, 2] = 0.0
    core.set_costs(costs)
    core.set_odom(0, (1.0, 0.5), 0.1)  # robot1 moves 0.5 m toward task 0
    live = core.live_costs()
    assert live[0, 0] == pytest.approx(0.5)
    assert live[0, 1] == math.inf and (live[:, 2] == 0).all()
    np.testing.assert_allclose(live[1], costs[1])
    core.set_odom(0, (1.0, 1.0), 0.2)  # on the task: never negative
    assert core.live_costs()[0, 0] == pytest.approx(0.0)


# -- availability --------------------------------------------------------------------------------

def test_dropout_returns_the_task_and_odometry_resuming_rejoins_at_once():
    core = ready_core(agent_xy=((0.5, 0.5), (2.6, 0.6)), odom_timeout=1.0)
    d = core.decide(0.5)
    assert d.alloc.tolist() == [0, 2]
    core.set_odom(0, (0.5, 0.5), 1.2)  # robot2 is silent from t=0
    assert core.available(1.2).tolist() == [True, False]
    d = core.decide(1.2)
    assert d.alloc.tolist() == [0, -1]
    assert core.stats(1.2)['unavailable'] == 'robot2'
    # robot1 finishes task 0: the next regular decision gives the one available agent a task.
    core.set_status([2, 0, 0])
    assert core.poll(1.3) is None
    d = core.decide(1.3)
    assert d.alloc[1] == -1 and d.alloc[0] in (1, 2)
    # robot2's odometry resumes: the next input decides at once (no timer needed).
    core.set_odom(1, (2.9, 1.0), 1.4)
    d = core.poll(1.4, 'odom')
    assert d is not None and d.trigger == 'odom' and d.alloc[1] >= 0
    assert 1 in d.goals


# -- event-driven decisions, hold ------------------------------------------------------------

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


# -- goals ---------------------------------------------------------------------------------------

def test_goals_are_sent_on_change_and_resent_only_without_progress():
    core = ready_core(goal_retry_s=1.0)
    d = core.decide(0.0)
    assert set(d.goals) == {0, 1}
    assert core.goal_xy(0) == (1.0, 1.0)
    assert core.goals_due(0.5) == []
    core.set_odom(0, (0.8, 0.8), 0.9)  # robot1 progresses, robot2 does not move
    core.set_odom(1, (3.5, 3.5), 0.9)
    assert core.goals_due(0.9) == []
    assert core.goals_due(1.0) == [1]  # no progress for goal_retry_s: sent again
    assert core.goals_due(1.1) == []  # counts as sent at 1.0
    core.set_odom(0, (0.8, 0.8), 1.8)
    core.set_odom(1, (3.5, 3.5), 1.8)
    assert core.goals_due(1.95) == [0]  # last progress at 0.9
    assert core.counters['goals_resent'] == 2
    core.set_odom(0, (1.0, 1.0), 2.5)  # at its goal (dwelling): never resent
    core.set_odom(1, (3.5, 3.5), 2.5)
    assert 0 not in core.goals_due(5.0)
    d = core.decide(2.6)
    assert d.goals == ()  # unchanged allocations need no new goal


# -- watchdog, fallbacks ---------------------------------------------------------------------

def test_watchdog_switches_to_greedy_without_progress_and_back_when_it_resumes():
    core = ready_core(livelock_steps=3)
    lazy = Stub([-1, -1])  # a policy that never allocates: a live-lock
    core.set_policy(3, lazy)
    labels = [core.decide(0.1 * k).decided_by for k in range(1, 5)]
    assert labels == [LEARNED, LEARNED, GREEDY_WATCHDOG, GREEDY_WATCHDOG]
    assert core.watchdog_active and core.counters['watchdog_activations'] == 1
    assert core.alloc.tolist() == [0, 1]
    assert core.stats(0.4)['watchdog_active'] is True
    # The agents move toward their tasks: greedy goes on until a task is done.
    core.set_odom(0, (0.8, 0.8), 0.45)
    core.set_odom(1, (3.2, 3.2), 0.45)
    assert core.decide(0.5).decided_by == GREEDY_WATCHDOG
    assert core.steps_without_progress == 0
    core.set_status([2, 0, 0])
    assert core.decide(0.6).decided_by == LEARNED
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


def test_unvisited_states_fall_back_to_greedy_and_are_counted():
    core = ready_core()
    core.set_policy(3, Stub([0, 1], last=PolicyDecision(17, math.nan, True)))
    d = core.decide(0.1)
    assert d.decided_by == GREEDY_UNVISITED and d.state_index == 17
    assert core.counters['greedy_fallbacks'] == 1
    core.set_policy(3, Stub([0, 1], last=PolicyDecision(5, 2.5, False)))
    d = core.decide(0.2)
    assert (d.decided_by, d.state_index, d.value) == (LEARNED, 5, 2.5)
    stats = core.stats(0.2)
    assert stats['state_index'] == 5 and stats['value'] == '2.5000'


def test_every_task_done_means_nobody_allocated():
    core = ready_core(status=(2, 2, 2))
    d = core.decide(0.1)
    assert d.decided_by == COMPLETE and (d.alloc == -1).all()
    assert core.mission_complete and core.complete_at == 0.1


# -- closed loop -----------------------------------------------------------------------------

class World:
    """Agents moving continuously and the task server's bookkeeping, feeding a core.

    Motion is step_toward / wander at the odometry rate; bookkeeping is cost_matrix,
    update_progress and task_status.
    """

    def __init__(self, seed, core, *, n_tasks=3, speed=1.48, odom_rate=50.0, cost_rate=10.0,
                 decision_rate=2.0):
        rng = np.random.default_rng(seed)
        self.mission = random_mission(rng, 2, n_tasks, world_size=4.0, radius=0.05, speed=speed,
                                      agent_names=list(AGENTS))
        self.rng = rng
        self.core = core
        self.tasks = self.mission.task_arrays()
        self.coupling = coupling_costs(self.mission)
        self.xy = self.mission.agent_xy()
        self.done = np.zeros(n_tasks, dtype=bool)
        self.dwell = np.zeros(n_tasks)
        self.dt = 1.0 / odom_rate
        self.step = speed * self.dt
        self.cost_every = max(1, round(odom_rate / cost_rate))
        self.decide_every = max(1, round(odom_rate / decision_rate))
        self.status = None
        self.decisions = []

    def costs(self):
        return cost_matrix(self.xy, self.tasks, self.done, coupling=self.coupling)

    def publish_status(self):
        status = task_status(self.done, self.core.alloc, self.dwell, len(self.done))
        if self.status is None or (status != self.status).any():
            self.status = status
            self.core.set_status(status)
            self.record(self.core.poll(self.t))

    def record(self, decision):
        if decision is not None:
            check_allocation(decision.alloc, 2, self.core.live_costs(), self.core.snapshot.done,
                             self.core.available(self.t))
            self.decisions.append(decision)

    def run(self, max_seconds=60.0):
        core = self.core
        self.t = 0.0
        for i in range(2):
            core.set_odom(i, self.xy[i], self.t)
        core.set_tasks(self.tasks.xy)
        core.set_costs(self.costs())
        self.publish_status()
        k = 0
        while not self.done.all() and self.t < max_seconds:
            k += 1
            self.t = k * self.dt
            for i in range(2):
                j = int(core.alloc[i])
                if j >= 0:
                    self.xy[i] = step_toward(self.xy[i], self.tasks.xy[j], self.step)
                else:
                    self.xy[i] = wander(self.xy[i], self.step, self.rng, 4.0)
                core.set_odom(i, self.xy[i], self.t)
                self.record(core.poll(self.t, 'odom'))
            self.done, self.dwell, _ = update_progress(
                self.xy, core.alloc, self.tasks.xy, self.tasks, self.done, self.dwell,
                self.t, self.dt)
            self.publish_status()
            if k % self.cost_every == 0:
                core.set_costs(self.costs())
                self.record(core.poll(self.t))
            if k % self.decide_every == 0:
                self.record(core.decide(self.t))
        return self.done.all()


@pytest.fixture(scope='module')
def learned():
    path = shipped_policy_path(2, 3, DEFAULT_ENCODING)
    if path is not None:
        return load_policy(path)
    from mission_planner.qlearning import QLearningConfig, train
    return train(QLearningConfig(n_agents=2, n_tasks=3, encoding=DEFAULT_ENCODING,
                                 total_steps=300_000, mask_idle=True)).policy()


@pytest.mark.parametrize('events', ['urgent', 'all'])
def test_closed_loop_missions_complete_with_greedy_and_learned(learned, events):
    for policy in (None, learned):
        for seed in range(4):
            core = PlannerCore(AGENTS, CoreSettings(hold_s=0.5, events=events))
            core.set_policy(3, policy, GREEDY)
            world = World(seed, core)
            assert world.run(), (policy, seed, core.stats(world.t))
            assert world.decisions, 'no decision recorded'
            assert core.mission_complete and core.counters['mission_steps'] > 0
            assert core.counters['invalid_actions'] == 0


def test_the_greedy_policy_object_is_shared_by_fallbacks():
    greedy = GreedyPolicy()
    core = PlannerCore(AGENTS, greedy=greedy)
    assert core.greedy is greedy
    with pytest.raises(ValueError):
        PlannerCore(())
    with pytest.raises(ValueError):
        CoreSettings(events='sometimes')
