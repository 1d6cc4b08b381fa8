# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The planner's state and decisions, without ROS (no rclpy).

:class:`PlannerCore` is what the planner node (``planner_node.py``) is a thin shell around, and
itself a short orchestrator over named parts, each in its own pure module with the why of it:

- :class:`~mission_planner.core.snapshot.SnapshotAssembler`: the consistent snapshot of the three
  task topics, and :func:`~mission_planner.core.snapshot.live_costs` (costs advanced by odometry);
- :class:`~mission_planner.core.odometry.FleetOdometry`: where the agents are, who is
  available (fresh odometry);
- :class:`~mission_planner.core.trigger.DecisionTrigger`: which inputs decide at once
  (``urgent``, ``all`` or ``none`` events) and the hold against chattering;
- :class:`~mission_planner.core.allocation.PolicyTable` and
  :func:`~mission_planner.core.allocation.checked_allocation`: who decides and the decision itself,
  never an invalid joint action (greedy fallbacks);
- :class:`~mission_planner.core.goals.GoalTracker`: which agents need a ``goal_pose`` (again);
- :class:`~mission_planner.core.watchdog.LivelockWatchdog`: greedy while there is no task progress;
- :class:`~mission_planner.observer.correction.ModelCorrection`: the observer of Fig. 2, fed by the
  odometry of agents driving to a goal; with ``model_correction`` every policy decides from its
  corrected costs, and it predicts the mission's completion;
- the operator's standing commands (:meth:`PlannerCore.set_operator`, mirrored from
  ``operator/state``): forbids applied to the live costs, pins held in every policy
  (:func:`~mission_planner.core.allocation.pinned_view`); cancelled tasks are finished;
- optionally the human-guided reward (:class:`~mission_planner.guided.learning.GuidedLearning`,
  composed in at construction): it learns from each new operator state, adds its preference
  term to every policy's costs and hands the core the Q table it adapted.

The core keeps the counters and the record of every decision. Time is passed in explicitly
(seconds, any monotonic clock), so every behaviour is testable without ROS; only what each
decision took to compute (``decision_compute_s``, for ``/diagnostics``) is measured on the
wall clock.
"""

from collections import deque
from dataclasses import replace
import math
import time

import numpy as np

from mission_common.operator_state import OperatorState
from mission_common.path_costs import PathCosts
from mission_common.progress import CANCELLED, DONE
from mission_common.world import WorldBounds
from mission_planner.core.allocation import (
    AllocationError,
    check_allocation,
    checked_allocation,
    PolicyTable,
)
from mission_planner.core.goals import GoalTracker
from mission_planner.core.odometry import FleetOdometry
from mission_planner.core.pins import PinHold
from mission_planner.core.settings import Configuration, Decision, Options
from mission_planner.core.snapshot import (
    decision_scene,
    live_costs,
    policy_inputs,
    SnapshotAssembler,
)
from mission_planner.core.stuck import penalise, StuckWatch
from mission_planner.core.trigger import DecisionTrigger, EVENT_MODES
from mission_planner.core.watchdog import LivelockWatchdog
from mission_planner.observer.correction import ModelCorrection
from mission_planner.policy.greedy import GreedyPolicy
from mission_planner.policy.protocol import DecidedBy, DecisionInputs

__all__ = ('AllocationError', 'check_allocation', 'Configuration', 'Decision', 'EVENT_MODES',
           'Options', 'PlannerCore')

#: Recent decisions whose compute time is kept (for /diagnostics).
DECISION_TIMES_KEPT = 1000
_COUNTERS = ('decisions', 'timer_decisions', 'event_decisions', 'allocation_changes',
             'greedy_fallbacks', 'invalid_actions', 'watchdog_activations', 'goals_sent',
             'goals_resent', 'goal_failures', 'mission_steps')


class PlannerCore:
    """The planner's state (see the module docstring).

    :param agent_names: the agents, in cost-matrix row order.
    :param config: the :class:`Configuration`; :param options: the first :class:`Options`.
    :param greedy: the greedy policy used by the fallbacks and the watchdog.
    :param guided: a :class:`~mission_planner.guided.learning.GuidedLearning` of these agents,
        or None (no human-guided reward).
    """

    def __init__(self, agent_names, config: Configuration = Configuration(),
                 options: Options = Options(), greedy=None, guided=None):
        self.agent_names = tuple(agent_names)
        if not self.agent_names:
            raise ValueError('the planner needs at least one agent')
        self.config = config
        self.options = options
        self.guided = guided
        self.greedy = greedy if greedy is not None else GreedyPolicy()
        n = self.n_agents
        self._policies = PolicyTable(self.greedy)
        self._tasks = SnapshotAssembler(n)
        self._odometry = FleetOdometry(n)
        self._trigger = DecisionTrigger()
        self._goals = GoalTracker(n)
        self._watchdog = LivelockWatchdog(n)
        self._stuck = StuckWatch(n)
        self._task_yaw = None   # the latest task poses' headings (nan: none)
        self._stuck_news = []
        self._goal_failures = {}   # (agent, task) -> (outcome, until)
        if config.speeds and len(config.speeds) != n:
            raise ValueError(f'speeds must have one entry per agent ({n}), got '
                             f'{list(config.speeds)}')
        self.model = ModelCorrection(n, config.world_size, config.speed, options.observer,
                                     config.nominal_speeds())
        #: The operator's pins, forbids and priorities (``operator/state``).
        self.operator = OperatorState(n)
        self._pin_hold = PinHold()
        #: The map's cost source (path lengths, or straight lines on the map); off the map the
        #: straight lines of the snapshot's costs.
        self.paths = PathCosts.open_world()
        #: What costs are divided by for the policies: the world size, or the map's cost scale.
        self._cost_scale = config.world_size
        self.alloc = np.full(n, -1, dtype=np.int64)
        self.last = None
        self.counters = dict.fromkeys(_COUNTERS, 0)
        #: seconds (wall clock) each recent decision's policy and checks took to compute.
        self.decision_compute_s = deque(maxlen=DECISION_TIMES_KEPT)
        self.complete_at = None
        self.first_decision_at = None

    # -- configuration ---------------------------------------------------------------------

    @property
    def n_agents(self) -> int:
        return len(self.agent_names)

    def set_options(self, options: Options) -> None:
        """Decide with ``options`` from now on (the node's parameters changed)."""
        self.options = options
        self.model.configure(self.config.speed, options.observer, self.config.nominal_speeds())

    def set_paths(self, paths: PathCosts, bounds: WorldBounds) -> None:
        """Decide on a map: ``paths`` gives lengths, costs are divided by the bounds' scale.

        The observer's regions tile the bounds.
        """
        self.paths = paths
        self.model.observer.set_world(bounds)
        self._cost_scale = float(bounds.cost_scale)
        self._trigger.forget()

    @property
    def cost_scale(self) -> float:
        """What costs are divided by for the policies: the world size, or the map's scale."""
        return self._cost_scale

    def unreachable_tasks(self) -> list:
        """Return the open tasks no seen agent has a path to on the map (``[]`` off the map)."""
        snap = self.snapshot
        if not self.paths.on_map or snap is None or not snap.n_tasks:
            return []
        xy = self.odom_xy
        seen = np.isfinite(xy).all(-1)
        if not seen.any():
            return []
        reach = self.paths.reachable(xy[seen], snap.xy).any(axis=0)
        return [int(j) for j in np.flatnonzero(~reach & ~snap.done)]

    def has_policy_for(self, n_tasks: int) -> bool:
        """Whether :meth:`set_policy` was called for ``n_tasks`` (resolved, maybe to greedy)."""
        return self._policies.covers(n_tasks)

    def set_policy(self, n_tasks: int, policy, label: DecidedBy = DecidedBy.LEARNED) -> None:
        """Use ``policy`` for ``n_tasks`` tasks; ``None`` = greedy, reported as ``label``."""
        self._policies.set(n_tasks, policy, label)
        self._trigger.forget()
        if self.guided is not None and policy is not None:
            self.guided.adopt(policy)

    def policy_label(self, n_tasks=None) -> str:
        """Who decides for ``n_tasks`` (default: the current count) right now."""
        m = self.n_tasks if n_tasks is None else n_tasks
        if m is None:
            return ''
        return self._policies.select(m, self.watchdog_active)[1]

    # -- inputs ----------------------------------------------------------------------------

    def set_tasks(self, xy, yaw=None) -> None:
        """Task poses ``(m, 2)`` (validated by the caller); ``yaw`` ``(m,)`` headings, nan none."""
        self._task_yaw = None if yaw is None else np.asarray(yaw, dtype=float)
        self._resized(self._tasks.add_poses(xy))

    def set_costs(self, costs) -> None:
        """Cost matrix ``(n, m)`` in world units (validated; rows in agent order)."""
        self._resized(self._tasks.add_costs(costs, self.odom_xy))

    def set_status(self, status) -> None:
        """Task status ``(m,)`` (0 open, 1 in progress, 2 done)."""
        self._pin_hold.status_arrived()
        self._resized(self._tasks.add_status(status))

    def set_operator(self, state: OperatorState) -> list[str]:
        """Adopt the operator's state (validated); the next input decides with it.

        Returns what the human-guided reward learned from it, as log lines.
        """
        lines = []
        if self.guided is not None:
            lines, adapted = self.guided.learn(self.operator, state, self.snapshot, self.last)
            if adapted is not None:
                self._policies.set(self.n_tasks, adapted, DecidedBy.LEARNED)
        finished = None if self.snapshot is None else self.snapshot.done
        self._pin_hold.released(self.operator, state, finished)
        self.operator = state
        self._trigger.forget()
        return lines

    def set_odom(self, i: int, xy, now: float) -> None:
        """Agent ``i`` is at ``xy`` (validated) at time ``now``."""
        if self._odometry.update(i, xy, now):
            # Only a first position is adopted: costs stored later have the agent's position.
            self._tasks.adopt_first_position(i, xy)
        self.model.observe(i, now, xy, self.goal_xy(i), self.options.arrive_tol)
        if self._stuck.stuck[i]:
            change = self._stuck.moved(i, xy, self.options.stuck_release_m)
            if change is not None:
                self._stuck_news.append(change)

    def _resized(self, changed: bool) -> None:
        if not changed:
            return
        m = self.n_tasks
        self._watchdog.resize(m)
        self._goals.drop_tasks_from(m)
        self._stuck.drop_tasks_from(m)
        self.alloc = np.where(self.alloc < m, self.alloc, -1)
        self._trigger.forget()
        self.complete_at = None

    # -- state -----------------------------------------------------------------------------

    @property
    def snapshot(self):
        """The consistent task inputs, or None until all three topics agree once."""
        return self._tasks.snapshot

    @property
    def n_tasks(self):
        snap = self._tasks.snapshot
        return None if snap is None else snap.n_tasks

    @property
    def ready(self) -> bool:
        return self.snapshot is not None

    @property
    def mission_complete(self) -> bool:
        return self.snapshot is not None and bool(self.snapshot.done.all())

    @property
    def odom_xy(self) -> np.ndarray:
        """``(n, 2)`` the agents' last positions (nan until seen)."""
        return self._odometry.xy

    @property
    def odom_count(self) -> np.ndarray:
        """``(n,)`` odometry messages accepted per agent."""
        return self._odometry.count

    @property
    def watchdog_active(self) -> bool:
        return self._watchdog.active

    @property
    def steps_without_progress(self) -> int:
        return self._watchdog.steps_without_progress

    def available(self, now: float) -> np.ndarray:
        """``(n,)`` bool: agents whose odometry is at most ``odom_timeout`` old, not stuck."""
        fresh = self._odometry.available(now, self.options.odom_timeout)
        return fresh & ~self._stuck.stuck

    def _available_key(self, now: float) -> bytes:
        key = self._odometry.available_key(now, self.options.odom_timeout)
        if not self._stuck.stuck.any():
            return key
        return bytes(a and not b for a, b in zip(key, self._stuck.stuck.tolist()))

    @property
    def stuck(self) -> np.ndarray:
        """``(n,)`` bool: agents stuck (masked out until they move again)."""
        return self._stuck.stuck.copy()

    def stuck_news(self) -> list[tuple[bool, str]]:
        """Agents that got stuck or moved again since the last call, as log lines.

        ``(stuck, line)`` per agent: getting stuck is a warning, moving again information.
        """
        news, self._stuck_news = self._stuck_news, []
        s = self.options
        return [(c.stuck, f'{self.agent_names[c.agent]} stuck: no progress toward task '
                          f'{c.task} for {c.stalled_s:.1f} s (stuck_timeout_s '
                          f'{s.stuck_timeout_s:g}); masked out, its task goes to the others, '
                          f'the pair penalised for {s.stuck_penalty_s:g} s'
                 if c.stuck else f'{self.agent_names[c.agent]} moves again: no longer stuck')
                for c in news]

    def availability_news(self, now: float) -> list[tuple[bool, str]]:
        """Agents that dropped out or (re)joined since the last call, as log lines.

        ``(dropped, line)`` per agent: a drop-out is a warning, a (re)join information.
        """
        timeouts = self.options.odom_timeout
        news = []
        for change in self._odometry.changes(now, timeouts):
            name = self.agent_names[change.agent]
            if change.first:
                news.append((False, f'{name} available: first pose received'))
            elif change.available:
                news.append((False, f'{name} rejoined: its pose resumed after '
                                    f'{change.silent_s:.1f} s'))
            else:
                timeout = (timeouts if isinstance(timeouts, (int, float))
                           else timeouts[change.agent])
                news.append((True, f'{name} dropped out: no pose for {change.silent_s:.2f} s '
                                   f'(timeout {timeout:g} s); masked out, its task goes back to '
                                   'the others'))
        return news

    def task_topic_counts(self) -> tuple:
        """Return the task count of the latest tasks/poses, costs and status (None: none yet)."""
        return self._tasks.latest_counts()

    def resync_tasks(self) -> None:
        """Forget what the task topics delivered (re-sync); the snapshot stays until replaced."""
        self._tasks.forget_messages()

    def live_costs(self, scale: float = 1.0) -> np.ndarray:
        """Return the snapshot's costs advanced by the odometry since they arrived.

        In world units, times ``scale``.
        """
        return live_costs(self.snapshot, self.odom_xy, scale, paths=self.paths)

    def agent_task_distance(self, i: int, j: int) -> float:
        """Distance from agent ``i`` to task ``j`` (nan until the agent is seen)."""
        return self._odometry.distance(i, self.snapshot.xy[j])

    # -- decisions -------------------------------------------------------------------------

    def _inputs(self, now: float, policy=None) -> DecisionInputs:
        snap, o, op = self.snapshot, self.options, self.operator
        scene = None
        if policy is not None and policy.plans_routes:
            scene = decision_scene(snap, self.odom_xy, o.step, self.config.task_radius,
                                   self.paths)
        priority = op.priority(np.ones(snap.n_tasks)) if op.priorities else None
        inputs = policy_inputs(snap, self.alloc, self.odom_xy, self.available(now),
                               self._cost_scale, forbidden=op.forbidden, priority=priority,
                               scene=scene, paths=self.paths)
        if o.model_correction:
            inputs = self.model.correct(inputs, self.odom_xy, snap.xy)
        elif scene is not None and self.config.speeds:
            # Uncorrected, a route planner still plans with each agent's own modelled speed.
            inputs = replace(inputs, scene=replace(
                scene, step=o.step * self.config.nominal_speeds() / self.config.speed))
        if self.guided is not None:
            inputs = replace(inputs, costs=self.guided.adjust_costs(inputs.costs, snap))
        penalised = self._stuck.penalised(now)
        if penalised:
            inputs = replace(inputs, costs=penalise(inputs.costs, penalised, inputs.available,
                                                    snap.done))
        return inputs

    def poll(self, now: float, trigger: str = 'input'):
        """Decide now if the reduced state changed since the last decision, else None."""
        if self.snapshot is None:
            return None
        o = self.options
        if not o.decides_on_events:  # before the work of every message
            return None
        # This runs on every odometry message: the availability as bytes, without numpy.
        policy, label = self._policies.select(self.n_tasks, self.watchdog_active)
        done = self.snapshot.done.tobytes() if policy.plans_routes else None
        urgent = self._trigger.is_urgent(self.n_tasks, self._available_key(now), done)
        if not self._trigger.may_decide(now, urgent, events=o.events, hold_s=o.hold_s):
            return None
        inputs = self._inputs(now, policy)
        if not urgent and not self._trigger.state_changed(policy, inputs):
            return None
        return self._decide(now, trigger, policy, label, inputs)

    def decide(self, now: float, trigger: str = 'timer'):
        """Decide regularly (also updates the watchdog); None until the inputs are ready."""
        if self.snapshot is None:
            return None
        if trigger == 'timer':
            self._watch(now)
        policy, label = self._policies.select(self.n_tasks, self.watchdog_active)
        return self._decide(now, trigger, policy, label, self._inputs(now, policy))

    def _decide(self, now, trigger, policy, label, inputs: DecisionInputs) -> Decision:
        pins = self.operator.pinned(self.n_tasks) if self.operator.pins else None
        if self._pin_hold:
            pins = self._pin_hold.pins(pins, self.operator, self.snapshot.done, now,
                                       self.options.hold_s)
        started = time.perf_counter()
        checked = checked_allocation(policy, label, self.greedy, inputs, pins)
        self.decision_compute_s.append(time.perf_counter() - started)
        new, previous = checked.alloc, self.alloc
        goals = self._goals.assign(new, previous, self.agent_task_distance, now,
                                   arrive_tol=self.options.arrive_tol)
        for i in goals:
            self.model.reset(i)
        self.alloc = new
        changed = new.tolist() != previous.tolist()
        self._count(now, trigger, checked, len(goals), changed)
        self._trigger.decided(now, policy, replace(inputs, alloc=new), changed)
        trace = checked.trace
        self.last = Decision(new, previous, goals, checked.decided_by, int(trace.state_index),
                             float(trace.value), trigger, now, trace, checked.pinned, inputs,
                             policy)
        return self.last

    def _count(self, now, trigger, checked, n_goals: int, changed: bool) -> None:
        c = self.counters
        c['greedy_fallbacks'] += int(checked.trace.fallback)
        c['invalid_actions'] += int(checked.invalid)
        c['decisions'] += 1
        c['timer_decisions' if trigger == 'timer' else 'event_decisions'] += 1
        c['goals_sent'] += n_goals
        c['allocation_changes'] += int(changed)
        first = self.first_decision_at is None
        if first:
            self.first_decision_at = now
        if checked.decided_by == DecidedBy.COMPLETE:
            if self.complete_at is None:
                self.complete_at = now
        elif trigger == 'timer' or first:
            # The regular grid starts at the first decision (the node re-phases its timer).
            c['mission_steps'] += 1

    def _watch(self, now: float) -> None:
        s = self.options
        if self._watchdog.update(self.snapshot.done, self.alloc, self.available(now),
                                 self.agent_task_distance, limit=s.livelock_steps,
                                 progress_eps=s.progress_eps,
                                 at_task=self.config.task_radius + s.progress_eps):
            self._trigger.forget()
            if self.watchdog_active:
                self.counters['watchdog_activations'] += 1

    # -- goals -----------------------------------------------------------------------------

    def goals_due(self, now: float) -> list:
        """Agents whose goal must be sent again: no progress toward it within goal_retry_s.

        See :class:`~mission_planner.core.goals.GoalTracker`; the returned agents count as
        sent now.
        """
        if self.snapshot is None:
            return []
        s = self.options
        due = self._goals.due(now, self.available(now), self.agent_task_distance,
                              retry_s=s.goal_retry_s, progress_eps=s.progress_eps,
                              arrive_tol=s.arrive_tol)
        self.counters['goals_resent'] += len(due)
        fresh = self._odometry.available(now, s.odom_timeout)
        stalled = self._goals.stalled(now, self.agent_task_distance, s.arrive_tol)
        self._stuck_news += self._stuck.check(
            now, self._goals.tasks(), stalled, fresh, self.odom_xy,
            timeout_s=s.stuck_timeout_s, penalty_s=s.stuck_penalty_s)
        return [i for i in due if not self._stuck.stuck[i]]

    def goal_task(self, i: int) -> int:
        """Return agent ``i``'s current goal task (-1 none)."""
        return self._goals.task(i)

    def goal_failed(self, i: int, j: int, now: float, outcome: str) -> str:
        """Agent ``i``'s navigation gave up its goal for task ``j`` (``outcome``); return a line.

        The task goes back to the fleet: the pair is penalised for ``stuck_penalty_s`` (as a
        stuck robot's) and the next decision may decide at once.
        """
        until = now + self.options.stuck_penalty_s
        self._stuck.add_penalty(i, j, until)
        self._goal_failures[(i, j)] = (outcome, until)
        self._trigger.forget()
        self.counters['goal_failures'] += 1
        return (f'{self.agent_names[i]}: its goal for task {j} was {outcome} by its '
                f'navigation; the task goes back to the fleet, the pair penalised for '
                f'{self.options.stuck_penalty_s:g} s')

    def goal_failures(self, now: float) -> list[dict]:
        """Return the goal failures whose penalty is in force (for the explanation)."""
        self._goal_failures = {k: v for k, v in self._goal_failures.items() if v[1] > now}
        return [{'agent': self.agent_names[i], 'task': j, 'outcome': outcome}
                for (i, j), (outcome, _) in sorted(self._goal_failures.items())]

    def goal_xy(self, i: int):
        """Return the pose ``(x, y)`` of agent ``i``'s current goal task, or None."""
        j = self._goals.task(i)
        if j < 0 or self.snapshot is None:
            return None
        return tuple(float(v) for v in self.snapshot.xy[j])

    def goal_pose(self, i: int):
        """Return ``(x, y, yaw)`` of agent ``i``'s goal, or None.

        ``yaw`` is the task pose's heading; a task without one is faced along the way there
        (from the agent's last pose; 0 when it is there or not seen).
        """
        xy = self.goal_xy(i)
        if xy is None:
            return None
        j, yaws = self._goals.task(i), self._task_yaw
        if yaws is not None and j < len(yaws) and math.isfinite(yaws[j]):
            return (*xy, float(yaws[j]))
        dx, dy = xy[0] - self.odom_xy[i, 0], xy[1] - self.odom_xy[i, 1]
        seen = math.isfinite(dx) and math.isfinite(dy) and math.hypot(dx, dy) > 0.0
        return (*xy, math.atan2(dy, dx) if seen else 0.0)

    # -- reporting -------------------------------------------------------------------------

    def forecast(self, now: float, ready_in=None):
        """Return the observer's :class:`~mission_planner.observer.correction.Forecast` (or None).

        A route planner's plan orders its agents' tasks, and its next leg starts on arrival (a
        task done decides at once); any other policy's later leg waits half a decision period
        on average; ``ready_in``: seconds until each task's window opens (None: all open).
        """
        snap, o = self.snapshot, self.options
        if snap is None:
            return None
        allowed = np.isfinite(self._inputs(now).costs)
        policy = self.last.policy if self.last is not None else None
        routes = None if policy is None else policy.plan
        on_arrival = policy is not None and policy.plans_routes and o.decides_on_events
        overhead = 0.0 if on_arrival else 0.5 * o.step / self.config.speed
        return self.model.forecast(self.odom_xy, snap.xy, self.alloc, snap.done,
                                   self.available(now), allowed, routes=routes,
                                   leg_overhead=overhead, ready_in=ready_in)

    def stats(self, now: float) -> dict:
        """Plain values for ``/diagnostics`` and the mission summary."""
        available = self.available(now)
        last = self.last
        out = dict(self.counters)
        out.update({
            'tasks': -1 if self.n_tasks is None else self.n_tasks,
            # Done only: a cancelled task is finished (snapshot.done) but not done.
            'tasks_done': 0 if self.snapshot is None else int(
                (self.snapshot.status == DONE).sum()),
            'tasks_cancelled': 0 if self.snapshot is None else int(
                (self.snapshot.status == CANCELLED).sum()),
            'pins': ' '.join(f'{i}:{j}' for i, j in sorted(self.operator.pins.items())),
            'allocation': ' '.join(str(int(a)) for a in self.alloc),
            'decided_by': '' if last is None else str(last.decided_by),
            'state_index': -1 if last is None else last.state_index,
            'value': 'nan' if last is None or math.isnan(last.value) else f'{last.value:.4f}',
            'watchdog_active': self.watchdog_active,
            'steps_without_progress': self.steps_without_progress,
            'agents_available': int(available.sum()),
            'available': ' '.join(a for a, ok in zip(self.agent_names, available) if ok),
            'unavailable': ' '.join(a for a, ok in zip(self.agent_names, available) if not ok),
            'stuck': ' '.join(a for a, st in zip(self.agent_names, self._stuck.stuck) if st),
            'stuck_episodes': int(self._stuck.episodes.sum()),
            'odom_received': int(self.odom_count.sum()),
            'model_correction': self.options.model_correction,
        })
        out.update(self.model.stats(self.agent_names))
        forecast = self.forecast(now)
        if forecast is not None:
            since = now - (now if self.first_decision_at is None else self.first_decision_at)
            out['predicted_remaining_s'] = f'{forecast.remaining:.2f}'
            out['predicted_completion_s'] = f'{since + forecast.remaining:.2f}'
        return out
