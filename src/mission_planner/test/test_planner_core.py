# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The planner's pure core (mission_planner.core.planner_core): the orchestrator of its parts.

No ROS: time is passed in explicitly. Each part has its own tests (test/test_planner_*.py);
here are the core's own records (counters, stats, policy labels, settings) and closed-loop
tests that drive the core with a small continuous-time world built from the project's own
motion, cost and progress functions (the same code the nodes run), so a mission is decided end
to end in milliseconds.
"""

from dataclasses import FrozenInstanceError, replace

import numpy as np
import pytest

from mission_common.costs import cost_matrix, coupling_costs
from mission_common.mission import random_mission
from mission_common.motion import step_toward, wander
from mission_common.progress import task_status, update_progress
from mission_planner.core.planner_core import check_allocation, Options, PlannerCore
from mission_planner.learning.policy_file import DEFAULT_ENCODING, load_policy, shipped_policy_path
from mission_planner.learning.qlearning import QLearningConfig, train
from mission_planner.policy.greedy import GreedyPolicy
from mission_planner.policy.protocol import DecidedBy, DecisionTrace
from planner_helpers import AGENTS, ready_core, Stub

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


# -- records, labels, settings ---------------------------------------------------------------

def test_a_decision_records_what_changed_and_the_counters_follow():
    core = ready_core()
    core.set_policy(3, Stub([0, 1], last=DecisionTrace(3, 0.5, False)))
    d = core.poll(0.0)
    assert (d.previous.tolist(), d.alloc.tolist(), d.goals) == ([-1, -1], [0, 1], (0, 1))
    assert d.changed and (d.decided_by, d.state_index, d.value) == (DecidedBy.LEARNED, 3, 0.5)
    assert (d.trigger, d.time) == ('input', 0.0) and core.last is d
    d = core.decide(0.5)
    assert not d.changed and d.goals == () and d.previous.tolist() == [0, 1]
    c = core.counters
    assert (c['decisions'], c['timer_decisions'], c['event_decisions']) == (2, 1, 1)
    assert (c['allocation_changes'], c['goals_sent'], c['mission_steps']) == (1, 2, 2)
    assert core.first_decision_at == 0.0 and core.complete_at is None


def test_stats_are_plain_values_for_diagnostics():
    core = PlannerCore(AGENTS)
    stats = core.stats(0.0)
    assert (stats['tasks'], stats['tasks_done'], stats['decided_by']) == (-1, 0, '')
    assert (stats['value'], stats['available']) == ('nan', '')
    assert stats['unavailable'] == 'robot1 robot2'
    core = ready_core(status=(2, 0, 0))
    core.decide(0.1)
    stats = core.stats(0.1)
    assert type(stats['decided_by']) is str and stats['decided_by'] == 'greedy'
    assert (stats['tasks'], stats['tasks_done'], stats['allocation']) == (3, 1, '2 1')
    # Cancelled tasks are finished, not done.
    core.set_status((3, 3, 2))
    stats = core.stats(0.2)
    assert (stats['tasks_done'], stats['tasks_cancelled']) == (1, 2)
    assert (stats['agents_available'], stats['odom_received']) == (2, 2)


def test_policy_labels_say_who_decides_each_task_count():
    core = PlannerCore(AGENTS)
    assert core.policy_label() == '' and core.policy_label(3) == DecidedBy.GREEDY_NO_POLICY
    core.set_policy(3, Stub([0, 1]))
    core.set_policy(4, None, DecidedBy.GREEDY)
    assert core.has_policy_for(3) and not core.has_policy_for(5)
    assert (core.policy_label(3), core.policy_label(4)) == (DecidedBy.LEARNED, DecidedBy.GREEDY)


def test_options_are_replaced_whole_and_checked():
    core = ready_core(odom_timeout=1.0)
    before = core.options
    core.set_options(replace(before, odom_timeout=0.2, events='all'))
    assert core.options.odom_timeout == 0.2 and core.options.events == 'all'
    assert before.odom_timeout == 1.0 and before.events == 'urgent'  # immutable
    assert core.available(0.3).tolist() == [False, False]
    with pytest.raises(FrozenInstanceError):
        core.options.events = 'none'
    with pytest.raises(ValueError):
        replace(before, events='sometimes')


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
    return train(QLearningConfig(n_agents=2, n_tasks=3, encoding=DEFAULT_ENCODING,
                                 total_steps=300_000, mask_idle=True)).policy()


@pytest.mark.parametrize('events', ['urgent', 'all'])
def test_closed_loop_missions_complete_with_greedy_and_learned(learned, events):
    for policy in (None, learned):
        for seed in range(4):
            core = PlannerCore(AGENTS, options=Options(hold_s=0.5, events=events))
            core.set_policy(3, policy, DecidedBy.GREEDY)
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
        Options(events='sometimes')


def test_every_decision_s_compute_time_is_kept_for_the_diagnostics():
    core = ready_core()
    for k in range(5):
        core.decide(0.1 * k)
    assert len(core.decision_compute_s) == core.counters['decisions'] == 5
    assert all(0.0 <= s < 1.0 for s in core.decision_compute_s)
