"""The planner's state and decisions, without ROS (no rclpy).

:class:`PlannerCore` is what the planner node (``planner_node.py``) is a thin shell around. It
keeps the last good inputs (task poses, cost matrix, task status, odometry per agent), decides
which agents are available (fresh odometry), builds the policy inputs of a decision
``(alloc, costs, done, available)``, calls the policy for the current task count, checks the
result (never a dual allocation), tracks which agents' allocations changed (they need a
``goal_pose``), decides when a goal must be sent again (no progress toward it within
``goal_retry_s``) and runs the live-lock watchdog (no task progress for ``livelock_steps``
decisions: greedy until progress resumes). Time is passed in explicitly (seconds, any monotonic
clock), so every behaviour is testable without ROS.

**Consistent snapshot.** The three task topics are separate messages; while a task is being
added they disagree on the task count for a moment, and a bad publisher may send a message of
the wrong size. Each topic's latest message is kept per task count; the snapshot a decision uses
is the most recently completed task count for which all three topics have a message. A message
of a size no other topic agrees with never replaces the last good snapshot.

**Live costs.** The task server recomputes costs at its ``cost_rate``; the planner also receives
every agent's odometry. Between two cost messages the spatial term is advanced by the planner's
own odometry: ``J'[i, j] = max(J[i, j] + d(x_i(now), task_j) - d(x_i(at J), task_j), 0)``,
where ``x_i(at J)`` is the position the planner had when ``J`` arrived. This is exact for the
default distance-only cost (priority 1, outside the completion radius), keeps ``inf``
(forbidden) and done tasks (0) as they are, and the next cost message replaces the estimate. So
an odometry message can change the reduced state, and :meth:`PlannerCore.poll` decides at once.

**Event-driven decisions.** :meth:`PlannerCore.decide` is the regular decision (the node's
``decision_rate`` timer). :meth:`PlannerCore.poll` is called after every accepted input and
decides at once when the input changed the reduced state, as selected by ``events``:

- ``urgent`` (default): an agent's availability changed (it dropped out, or its odometry
  resumed: the odometry message that brings it back decides) or the task count changed (a task
  was added). Everything else is decided on the regular decision grid, as the policy was
  trained: the simulator decides once per step, from the state at the end of the step. Deciding
  at every cost-level crossing of the continuous motion shows the policy states the simulator
  skips (missions 15-20% longer than simulated with the learned policy), and reallocating the
  moment a task is done skips the rest of the step the simulator spends on it (missions 12-25%
  shorter than simulated); see ``bench/bench_ros.py``.
- ``all``: also any other change of the reduced state of the current allocation (the policy's
  encoding of ``(alloc, costs, done)``; for policies without an encoding, the allocation greedy
  would pick), including task completions and cost levels moved by odometry.
- ``none``: regular decisions only.

A decision's own new allocation does not count as a change, so decisions never cascade.

**Hold** (``all`` only). After an allocation change, a non-urgent change of the state is not
decided by an event for ``hold_s`` (the node uses one decision period); the next input after
that decides it, or the regular decision does. Without it, a policy whose reduced state flips
with the motion it commands (an agent between two tasks of nearly equal cost) would chatter at
the odometry rate.
"""

from dataclasses import dataclass, replace
import math

import numpy as np

from mission_common.progress import DONE
from mission_planner.policies import GreedyPolicy

#: Labels of who decided (``Decision.decided_by``, ``/diagnostics``).
LEARNED = 'learned'
GREEDY = 'greedy'  # the configured policy is greedy (policy:=greedy or fallback:=greedy)
GREEDY_NO_POLICY = 'greedy:no_policy'  # no policy covers the agent/task count (fallback)
GREEDY_WATCHDOG = 'greedy:watchdog'  # the live-lock watchdog is active
GREEDY_UNVISITED = 'greedy:unvisited'  # the learned policy never visited this state
GREEDY_INVALID = 'greedy:invalid_action'  # the policy returned an action violating the masks
COMPLETE = 'complete'  # every task is done: nobody is allocated

#: Which input changes trigger an immediate decision (:attr:`CoreSettings.events`).
EVENT_MODES = ('urgent', 'all', 'none')
#: How many task counts per topic are remembered for the consistent snapshot.
_KEEP_SIZES = 8


class AllocationError(AssertionError):
    """An allocation that must never be published (dual allocation, done task, ...)."""


def check_allocation(alloc, n_agents: int, costs=None, done=None, available=None) -> None:
    """Raise :class:`AllocationError` unless ``alloc`` is a valid joint action.

    Valid: ``(n_agents,)`` integers in ``-1 .. m-1``, no two agents on one task, and, when given,
    no done task, no forbidden pair (``inf`` cost) and no unavailable agent allocated. Plain
    Python (it runs twice per decision, on a handful of agents).
    """
    a = np.asarray(alloc)
    if a.shape != (n_agents,) or a.dtype.kind not in 'iu':
        raise AllocationError(f'allocation {a.tolist()} is not {n_agents} integers')
    values = a.tolist()
    taken = [j for j in values if j >= 0]
    if len(set(taken)) != len(taken):
        raise AllocationError(f'dual allocation {values}')
    if any(j < -1 for j in values):
        raise AllocationError(f'allocation {values} names task < -1')
    if costs is not None:
        rows = costs.tolist() if isinstance(costs, np.ndarray) else costs
        m = len(rows[0]) if rows else 0
        for i, j in enumerate(values):
            if j >= m:
                raise AllocationError(f'allocation {values} names a task >= {m}')
            if j >= 0 and not math.isfinite(rows[i][j]):
                raise AllocationError(f'allocation {values} uses a forbidden pair')
    if done is not None and taken:
        flags = done.tolist() if isinstance(done, np.ndarray) else list(done)
        if any(flags[j] for j in taken):
            raise AllocationError(f'allocation {values} names a done task')
    if available is not None:
        ok = available.tolist() if isinstance(available, np.ndarray) else list(available)
        if any(j >= 0 and not ok[i] for i, j in enumerate(values)):
            raise AllocationError(f'allocation {values} allocates an unavailable agent')


@dataclass(frozen=True)
class CoreSettings:
    """The tunables of the planner core (a subset of the node's parameters).

    :ivar world_size: costs are divided by it before the policy sees them (unit-square units).
    :ivar odom_timeout: an agent whose odometry is older (s) is unavailable.
    :ivar goal_retry_s: a goal is sent again when its agent made no progress toward it for this
        long (s).
    :ivar livelock_steps: regular decisions without task progress before the watchdog switches
        to greedy (0 = no watchdog).
    :ivar progress_eps: a distance must shrink by more than this (m) to count as progress.
    :ivar arrive_tol: an agent this close (m) to its goal is there: no progress expected.
    :ivar hold_s: with ``events='all'``, no non-urgent event decision this long (s) after an
        allocation change (0 = no hold).
    :ivar events: which input changes decide at once: ``urgent``, ``all`` or ``none``.
    """

    world_size: float = 4.0
    odom_timeout: float = 1.0
    goal_retry_s: float = 1.0
    livelock_steps: int = 20
    progress_eps: float = 0.01
    arrive_tol: float = 0.05
    hold_s: float = 0.0
    events: str = 'urgent'

    def __post_init__(self):
        if self.events not in EVENT_MODES:
            raise ValueError(f'events must be one of {", ".join(EVENT_MODES)}, got '
                             f'{self.events!r}')


@dataclass(frozen=True)
class Decision:
    """One decision of the planner.

    :ivar alloc: ``(n,)`` the allocation to publish (-1 none).
    :ivar previous: ``(n,)`` the allocation published before.
    :ivar goals: agents whose allocation changed to a task: they need a ``goal_pose`` now.
    :ivar decided_by: one of the labels of this module (``learned``, ``greedy:watchdog``, ...).
    :ivar state_index: the learned policy's state code (-1 when it did not decide).
    :ivar value: V(s) = max Q of that state (nan when not known).
    :ivar trigger: ``timer`` (regular decision) or what changed the reduced state.
    :ivar time: when it was decided.
    """

    alloc: np.ndarray
    previous: np.ndarray
    goals: tuple
    decided_by: str
    state_index: int
    value: float
    trigger: str
    time: float

    @property
    def changed(self) -> bool:
        return bool((self.alloc != self.previous).any())


@dataclass(frozen=True)
class Snapshot:
    """A consistent set of task inputs: ``xy (m, 2)``, ``costs (n, m)``, ``status (m,)``."""

    xy: np.ndarray
    costs: np.ndarray
    status: np.ndarray
    #: agent positions when ``costs`` arrived (an agent's first odometry if it had none yet).
    ref_xy: np.ndarray
    #: ``(m,)`` bool, status == DONE.
    done: np.ndarray = None

    def __post_init__(self):
        object.__setattr__(self, 'done', self.status == DONE)

    @property
    def n_tasks(self) -> int:
        return len(self.status)


class PlannerCore:
    """The planner's state (see the module docstring).

    :param agent_names: the agents, in cost-matrix row order.
    :param settings: :class:`CoreSettings`.
    :param greedy: the greedy policy used by the fallbacks and the watchdog.
    """

    def __init__(self, agent_names, settings: CoreSettings = CoreSettings(), greedy=None):
        self.agent_names = tuple(agent_names)
        if not self.agent_names:
            raise ValueError('the planner needs at least one agent')
        self.settings = settings
        self.greedy = greedy if greedy is not None else GreedyPolicy()
        n = self.n_agents
        self._policies = {}  # task count -> (policy or None, label when None)
        self._latest = {'poses': {}, 'costs': {}, 'status': {}}  # topic -> m -> (seq, value)
        self._seq = 0
        self._snapshot = None
        self._snapshot_key = None
        self.odom_xy = np.full((n, 2), np.nan)
        self.odom_time = np.full(n, -math.inf)
        self.odom_count = np.zeros(n, dtype=np.int64)
        self.alloc = np.full(n, -1, dtype=np.int64)
        self._signature = None
        self._signature_of = None
        self._urgent_key = None
        self._changed_at = -math.inf
        self.last = None
        # Goal tracking per agent: task, best distance so far, when it improved, when sent.
        self._goal_task = np.full(n, -1, dtype=np.int64)
        self._goal_best = np.full(n, math.inf)
        self._goal_progress_at = np.full(n, -math.inf)
        self._goal_sent_at = np.full(n, -math.inf)
        # Watchdog: best distance per (agent, task) pair while allocated, done count.
        self._pair_best = np.full((n, 0), math.inf)
        self._done_count = 0
        self.steps_without_progress = 0
        self.watchdog_active = False
        self.counters = dict.fromkeys(
            ('decisions', 'timer_decisions', 'event_decisions', 'allocation_changes',
             'greedy_fallbacks', 'invalid_actions', 'watchdog_activations', 'goals_sent',
             'goals_resent', 'mission_steps'), 0)
        self.complete_at = None
        self.first_decision_at = None

    # -- configuration ---------------------------------------------------------------------

    @property
    def n_agents(self) -> int:
        return len(self.agent_names)

    def update_settings(self, **changes) -> None:
        self.settings = replace(self.settings, **changes)

    def has_policy_for(self, n_tasks: int) -> bool:
        """Whether :meth:`set_policy` was called for ``n_tasks`` (resolved, maybe to greedy)."""
        return n_tasks in self._policies

    def set_policy(self, n_tasks: int, policy, label: str = LEARNED) -> None:
        """Use ``policy`` for ``n_tasks`` tasks; ``None`` = greedy, reported as ``label``."""
        self._policies[n_tasks] = (policy, label)
        self._forget_signature()

    def policy_label(self, n_tasks=None) -> str:
        """Who decides for ``n_tasks`` (default: the current count) right now."""
        m = self.n_tasks if n_tasks is None else n_tasks
        if m is None:
            return ''
        if self.watchdog_active:
            return GREEDY_WATCHDOG
        policy, label = self._policies.get(m, (None, GREEDY_NO_POLICY))
        return label if policy is None else LEARNED

    def _policy(self):
        """``(policy, label)`` for the current decision."""
        policy, label = self._policies.get(self.n_tasks, (None, GREEDY_NO_POLICY))
        if self.watchdog_active:
            return self.greedy, GREEDY_WATCHDOG
        if policy is None:
            return self.greedy, label
        return policy, LEARNED

    # -- inputs ----------------------------------------------------------------------------

    def _store(self, topic: str, m: int, value) -> None:
        self._seq += 1
        sizes = self._latest[topic]
        sizes.pop(m, None)
        sizes[m] = (self._seq, value)
        while len(sizes) > _KEEP_SIZES:
            sizes.pop(next(iter(sizes)))
        self._refresh_snapshot()

    def set_tasks(self, xy) -> None:
        """Task poses ``(m, 2)`` (validated by the caller)."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        self._store('poses', len(xy), xy)

    def set_costs(self, costs) -> None:
        """Cost matrix ``(n, m)`` in world units (validated; rows in agent order)."""
        costs = np.asarray(costs, dtype=float)
        if costs.ndim != 2 or costs.shape[0] != self.n_agents:
            raise ValueError(f'cost matrix {costs.shape} for {self.n_agents} agents')
        self._store('costs', costs.shape[1], (costs, self.odom_xy.copy()))

    def set_status(self, status) -> None:
        """Task status ``(m,)`` (0 open, 1 in progress, 2 done)."""
        status = np.asarray(status, dtype=np.int64).reshape(-1)
        self._store('status', len(status), status)

    def set_odom(self, i: int, xy, now: float) -> None:
        """Agent ``i`` is at ``xy`` (validated) at time ``now``."""
        self.odom_xy[i] = xy
        self.odom_time[i] = now
        self.odom_count[i] += 1
        # Costs that arrived before this agent's first odometry were computed where it then
        # was: take its first position as their reference.
        for _, (_, ref_xy) in self._latest['costs'].values():
            if math.isnan(ref_xy[i, 0]):
                ref_xy[i] = xy

    def _refresh_snapshot(self) -> None:
        latest = self._latest
        best = None
        for m in latest['status']:
            if m in latest['costs'] and m in latest['poses']:
                seq = max(latest[t][m][0] for t in latest)
                if best is None or seq > best[0]:
                    best = (seq, m)
        if best is None:
            return
        m = best[1]
        key = tuple(latest[t][m][0] for t in ('poses', 'costs', 'status'))
        if key == self._snapshot_key:
            return
        costs, ref_xy = latest['costs'][m][1]
        previous_m = self.n_tasks
        self._snapshot = Snapshot(latest['poses'][m][1], costs, latest['status'][m][1], ref_xy)
        self._snapshot_key = key
        if previous_m != m:
            self._tasks_resized(previous_m, m)

    def _tasks_resized(self, old, m) -> None:
        n = self.n_agents
        pair_best = np.full((n, m), math.inf)
        keep = min(self._pair_best.shape[1], m)
        pair_best[:, :keep] = self._pair_best[:, :keep]
        self._pair_best = pair_best
        self.alloc = np.where(self.alloc < m, self.alloc, -1)
        self._goal_task = np.where(self._goal_task < m, self._goal_task, -1)
        self._forget_signature()
        if old is None or m != old:
            self.complete_at = None

    @property
    def snapshot(self):
        """The consistent task inputs, or None until all three topics agree once."""
        return self._snapshot

    @property
    def n_tasks(self):
        return None if self._snapshot is None else self._snapshot.n_tasks

    @property
    def ready(self) -> bool:
        return self._snapshot is not None

    @property
    def mission_complete(self) -> bool:
        return self._snapshot is not None and bool(self._snapshot.done.all())

    def available(self, now: float) -> np.ndarray:
        """``(n,)`` bool: agents whose odometry is at most ``odom_timeout`` old."""
        return (now - self.odom_time) <= self.settings.odom_timeout

    def live_costs(self, scale: float = 1.0) -> np.ndarray:
        """Return the snapshot's costs advanced by the odometry since they arrived.

        In world units, times ``scale``.
        """
        snap = self._snapshot
        costs = snap.costs
        if not costs.size:
            return costs * scale
        # Plain Python: a few agents x tasks, on every odometry message.
        hypot, isfinite = math.hypot, math.isfinite
        task_xy = snap.xy.tolist()
        done = snap.done.tolist()
        out = costs.tolist()
        for i, ((x, y), (rx, ry)) in enumerate(zip(self.odom_xy.tolist(), snap.ref_xy.tolist())):
            if not (isfinite(x) and isfinite(rx)):
                continue
            row = out[i]
            for j, (tx, ty) in enumerate(task_xy):
                c = row[j]
                if done[j] or not isfinite(c):
                    continue
                c += hypot(x - tx, y - ty) - hypot(rx - tx, ry - ty)
                row[j] = c if c > 0.0 else 0.0
        if scale != 1.0:
            out = [[c * scale for c in row] for row in out]
        return np.array(out)

    def agent_task_distance(self, i: int, j: int) -> float:
        xy = self._snapshot.xy[j]
        d = self.odom_xy[i] - xy
        return float(math.hypot(d[0], d[1]))

    # -- decisions -------------------------------------------------------------------------

    def _inputs(self, now: float):
        # Plain Python on a few agents: this runs in the callback of the input that decides.
        snap = self._snapshot
        done = snap.done
        available = self.available(now)
        done_l, ok = done.tolist(), available.tolist()
        alloc = np.array([j if j >= 0 and ok[i] and not done_l[j] else -1
                          for i, j in enumerate(self.alloc.tolist())], dtype=np.int64)
        costs = self.live_costs(scale=1.0 / self.settings.world_size)
        return alloc, costs, done, available

    def _state_signature(self, policy, alloc, costs, done, available):
        enc = getattr(policy, 'enc', None)
        if enc is not None:
            code, _ = enc.encode(alloc.tolist(), costs.tolist(), done.tolist())
        else:
            # Memoryless policies (greedy): the allocation they would pick is the state.
            code = tuple(np.asarray(policy.decide(alloc, costs, done, available)).tolist())
        return (self.n_tasks, done.tobytes(), available.tobytes(), code)

    def _urgent(self, available) -> bool:
        """Whether availability or the task count changed since the last decision."""
        return (self.n_tasks, available.tobytes()) != self._urgent_key

    def _forget_signature(self) -> None:
        """Make the next input decide (the policy or the task count changed)."""
        self._signature = None
        self._signature_of = None

    def _last_signature(self):
        if self._signature is None and self._signature_of is not None:
            self._signature = self._state_signature(*self._signature_of)
            self._signature_of = None
        return self._signature

    def _holding(self, now: float) -> bool:
        return now - self._changed_at < self.settings.hold_s

    def poll(self, now: float, trigger: str = 'input'):
        """Decide now if the reduced state changed since the last decision, else None."""
        events = self.settings.events
        if self._snapshot is None or events == 'none':
            return None
        urgent = self._urgent(self.available(now))
        if not urgent and (events == 'urgent' or self._holding(now)):
            return None
        policy, _ = self._policy()
        alloc, costs, done, available = self._inputs(now)
        if not urgent and self._state_signature(policy, alloc, costs, done,
                                                available) == self._last_signature():
            return None
        return self._decide(now, trigger, policy, alloc, costs, done, available)

    def decide(self, now: float, trigger: str = 'timer'):
        """Decide regularly (also updates the watchdog); None until the inputs are ready."""
        if self._snapshot is None:
            return None
        if trigger == 'timer':
            self._watchdog(now)
        policy, _ = self._policy()
        alloc, costs, done, available = self._inputs(now)
        return self._decide(now, trigger, policy, alloc, costs, done, available)

    def _decide(self, now, trigger, policy, alloc, costs, done, available) -> Decision:
        n = self.n_agents
        _, label = self._policy()
        state_index, value = -1, math.nan
        complete = all(done.tolist())
        if complete:
            new = np.full(n, -1, dtype=np.int64)
            label = COMPLETE
        else:
            new = np.asarray(policy.decide(alloc, costs, done, available), dtype=np.int64)
            last = getattr(policy, 'last', None) if policy is not self.greedy else None
            if last is not None:
                state_index, value = int(last.state_index), float(last.value)
                if last.fallback:
                    label = GREEDY_UNVISITED
                    self.counters['greedy_fallbacks'] += 1
            try:
                check_allocation(new, n, costs, done, available)
            except AllocationError:
                self.counters['invalid_actions'] += 1
                label = GREEDY_INVALID
                new = np.asarray(self.greedy.decide(alloc, costs, done, available),
                                 dtype=np.int64)
                # Never published otherwise: this raises on a bug in greedy itself.
                check_allocation(new, n, costs, done, available)
        previous = self.alloc
        new_l, prev_l = new.tolist(), previous.tolist()
        goals = tuple(i for i in range(n) if new_l[i] != prev_l[i] and new_l[i] >= 0)
        for i in goals:
            self._goal_task[i] = new_l[i]
            self._goal_best[i] = self._distance_or_inf(i, new_l[i])
            self._goal_progress_at[i] = now
            self._goal_sent_at[i] = now
        for i in range(n):
            if new_l[i] < 0:
                self._goal_task[i] = -1
        self.alloc = new
        c = self.counters
        c['decisions'] += 1
        c['timer_decisions' if trigger == 'timer' else 'event_decisions'] += 1
        c['goals_sent'] += len(goals)
        if new_l != prev_l:
            c['allocation_changes'] += 1
            self._changed_at = now
        first = self.first_decision_at is None
        if first:
            self.first_decision_at = now
        if complete:
            if self.complete_at is None:
                self.complete_at = now
        elif trigger == 'timer' or first:
            # The regular grid starts at the first decision (the node re-phases its timer).
            c['mission_steps'] += 1
        self._urgent_key = (self.n_tasks, available.tobytes())
        # The signature of the state this decision leaves is computed when the next input
        # asks for it (after the allocation is out), not here.
        self._signature = None
        self._signature_of = (policy, new, costs, done, available)
        self.last = Decision(new, previous, goals, label, state_index, value, trigger, now)
        return self.last

    def _distance_or_inf(self, i: int, j: int) -> float:
        d = self.agent_task_distance(i, j)
        return d if math.isfinite(d) else math.inf

    # -- goals -----------------------------------------------------------------------------

    def goals_due(self, now: float) -> list:
        """Agents whose goal must be sent again: no progress toward it within goal_retry_s.

        Progress is a distance to the goal smaller than the best so far by ``progress_eps``;
        an agent within ``arrive_tol`` of its goal is there and never needs it again. The
        returned agents count as sent now.
        """
        if self._snapshot is None:
            return []
        s = self.settings
        available = self.available(now)
        due = []
        for i in np.flatnonzero((self._goal_task >= 0) & available).tolist():
            j = int(self._goal_task[i])
            d = self.agent_task_distance(i, j)
            if not math.isfinite(d):
                continue
            if d < self._goal_best[i] - s.progress_eps:
                self._goal_best[i] = d
                self._goal_progress_at[i] = now
            if d <= s.arrive_tol:
                continue
            if now - max(self._goal_progress_at[i], self._goal_sent_at[i]) >= s.goal_retry_s:
                self._goal_sent_at[i] = now
                due.append(i)
        self.counters['goals_resent'] += len(due)
        return due

    def goal_xy(self, i: int):
        """Return the pose ``(x, y)`` of agent ``i``'s current goal task, or None."""
        j = int(self._goal_task[i])
        if j < 0 or self._snapshot is None:
            return None
        return tuple(float(v) for v in self._snapshot.xy[j])

    # -- watchdog --------------------------------------------------------------------------

    def _watchdog(self, now: float) -> None:
        """Count regular decisions without task progress; switch greedy on and off.

        Progress is a task completed, or an allocated agent closer to its task than ever
        before (by ``progress_eps``; the first sight of a pair is not progress). After
        ``livelock_steps`` decisions without either, greedy decides until a task is completed
        (approaching alone does not end it: the policy that stalled would stall again).
        """
        snap = self._snapshot
        done_count = int(snap.done.sum())
        completed = done_count > self._done_count
        self._done_count = done_count
        approached = False
        available = self.available(now)
        for i in np.flatnonzero((self.alloc >= 0) & available).tolist():
            j = int(self.alloc[i])
            if j >= snap.n_tasks or snap.done[j]:
                continue
            d = self.agent_task_distance(i, j)
            if not math.isfinite(d):
                continue
            best = self._pair_best[i, j]
            if d < best - self.settings.progress_eps:
                approached = approached or math.isfinite(best)
                self._pair_best[i, j] = d
        limit = self.settings.livelock_steps
        if completed or snap.done.all() or limit <= 0:
            self.steps_without_progress = 0
            if self.watchdog_active:
                self.watchdog_active = False
                self._forget_signature()
            return
        if approached:
            self.steps_without_progress = 0
            return
        self.steps_without_progress += 1
        if self.steps_without_progress >= limit and not self.watchdog_active:
            self.watchdog_active = True
            self.counters['watchdog_activations'] += 1
            self._forget_signature()

    # -- reporting -------------------------------------------------------------------------

    def stats(self, now: float) -> dict:
        """Plain values for ``/diagnostics`` and the mission summary."""
        available = self.available(now)
        last = self.last
        out = dict(self.counters)
        out.update({
            'tasks': -1 if self.n_tasks is None else self.n_tasks,
            'tasks_done': 0 if self._snapshot is None else int(self._snapshot.done.sum()),
            'allocation': ' '.join(str(int(a)) for a in self.alloc),
            'decided_by': '' if last is None else last.decided_by,
            'state_index': -1 if last is None else last.state_index,
            'value': 'nan' if last is None or math.isnan(last.value) else f'{last.value:.4f}',
            'watchdog_active': self.watchdog_active,
            'steps_without_progress': self.steps_without_progress,
            'agents_available': int(available.sum()),
            'available': ' '.join(a for a, ok in zip(self.agent_names, available) if ok),
            'unavailable': ' '.join(a for a, ok in zip(self.agent_names, available) if not ok),
            'odom_received': int(self.odom_count.sum()),
        })
        return out
