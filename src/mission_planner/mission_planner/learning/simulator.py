# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The paper's system model (Fig. 2): one decision step of agents, tasks and progress.

Two front ends share one code path, :func:`decision_step`, which calls the core functions of
``mission_common.costs``, ``mission_common.progress`` and ``mission_common.motion`` on arrays with
a leading batch axis:

* :class:`MissionSim` runs one :class:`~mission_common.mission.Mission` (batch of one): evaluation,
  plots, ROS parity benchmarks, the gymnasium env.
* :class:`BatchSim` runs thousands of random paper-setting episodes at once for the trainer.

A decision step (docs/design.md): apply the joint action; each allocated agent moves
``min(step, dist)`` straight toward its task, each unallocated agent wanders one step along a
random heading (clipped to the world); then an allocated agent at its open task, with
``t >= window_open`` at the end of the step, accumulates ``dt`` of dwell; a task whose dwell is
complete is done and its agent deallocated. The episode ends when every task is done. Every step
draws one heading per agent from the random stream, allocated or not, so policies run from one
seed see the same random motion (paired comparisons).
"""

from dataclasses import dataclass, field

import numpy as np

from mission_common.costs import cost_matrix, CostWeights, coupling_costs, DISTANCE_ONLY
from mission_common.mission import Mission, TaskArrays
from mission_common.motion import move_agents
from mission_common.progress import update_progress
from mission_planner.policy.protocol import DecisionInputs


def squared_bound(limit):
    """Return the largest double ``v`` with ``sqrt(v) <= limit``.

    sqrt rounds correctly, so it is monotone: ``sqrt(v) <= limit`` exactly when ``v <=``
    this bound, and the comparison needs no sqrt.
    """
    v = np.float64(limit) * limit
    while np.sqrt(np.nextafter(v, np.inf)) <= limit:
        v = np.nextafter(v, np.inf)
    while np.sqrt(v) > limit:
        v = np.nextafter(v, -np.inf)
    return v


#: progress.update_progress's reach ``dist <= 0.0 + 1e-9`` as a bound on the squared distance.
SQUARED_REACH = squared_bound(0.0 + 1e-9)


#: The paper setting: unit square, one decision per second, step 0.185 of the world side.
PAPER_SPEED = 0.185
PAPER_WORLD_SIZE = 1.0
#: Step cap of an evaluation episode: an episode that reaches it is a live-lock.
DEFAULT_MAX_STEPS = 100


def decision_step(xy, task_xy, tasks: TaskArrays, done, dwell_done, t, action, step, dt,
                  world_size, rng, heading=None):
    """Advance a batch of worlds by one decision step (the one dynamics of the project).

    :param xy: agent positions ``(B, n, 2)``; :param task_xy: ``(B, m, 2)``.
    :param done: ``(B, m)`` bool; :param dwell_done: ``(B, m)`` seconds of dwell accumulated.
    :param t: ``(B,)`` time at the start of the step; :param action: ``(B, n)`` next allocation
        (-1 none). An agent allocated to a done task wanders and is deallocated.
    :param step: agent step length, scalar or ``(B, n)``; :param heading: optional ``(B, n)``
        wander headings used instead of drawing them from ``rng``.
    :returns: ``(xy, done, dwell_done, alloc, t, completed_by)`` after the step; ``alloc`` has
        the agents of just-completed tasks set to -1; ``completed_by`` ``(B, m)`` is the agent that
        completed each task in this step (-1 if none).
    """
    action = np.asarray(action, dtype=np.int64)
    m = task_xy.shape[-2]
    if m:
        # Flat gathers of each agent's task (cheaper than 2-D fancy indexing on a big batch).
        flat_task = np.minimum(np.maximum(action, 0), m - 1)
        flat_task += (np.arange(action.shape[0]) * m)[:, None]
        target_done = np.ascontiguousarray(done).reshape(-1)[flat_task]
        goals = np.ascontiguousarray(task_xy).reshape(-1, 2)[flat_task]
    else:
        target_done = np.ones(action.shape, dtype=bool)
        goals = xy
    allocated = (action >= 0) & ~target_done
    alloc = np.where(allocated, action, -1)
    xy = move_agents(xy, goals, allocated, step, rng, world_size, heading=heading)
    t = t + dt
    if m:
        done, dwell_done, completed_by = update_progress(
            xy, alloc, task_xy, tasks, done, dwell_done, t, dt)
        now_done = done.reshape(-1)[flat_task]
        alloc = np.where(allocated & now_done, -1, alloc)
    else:
        completed_by = np.zeros(done.shape, dtype=np.int64)
    return xy, done, dwell_done, alloc, t, completed_by


def count_dual(action) -> np.ndarray:
    """Count agents beyond the first on each allocated task, summed: ``(...)`` int."""
    action = np.asarray(action)
    n = action.shape[-1]
    dual = np.zeros(action.shape[:-1], dtype=np.int64)
    for i in range(n):
        for k in range(i + 1, n):
            dual += (action[..., i] >= 0) & (action[..., i] == action[..., k])
    return dual


@dataclass
class EpisodeResult:
    """One simulated episode.

    :ivar steps: decision steps taken (the step cap if it live-locked).
    :ivar livelock: True when the step cap was hit before every task was done.
    :ivar trajectory: ``(steps + 1, n, 2)`` agent positions, start included (world units).
    :ivar allocations: ``(steps, n)`` the joint action of each step.
    :ivar completed_at: ``(m,)`` step (1-based) at which each task was done, -1 if never.
    :ivar completed_by: ``(m,)`` agent that did each task, -1 if never.
    :ivar dual_allocations: steps x agents on an already-taken task (0 for a masked policy).
    :ivar fallbacks: decisions of a learned policy that fell back to greedy in this episode.
    :ivar task_xy: ``(m, 2)`` task positions.
    """

    steps: int
    livelock: bool
    trajectory: np.ndarray
    allocations: np.ndarray
    completed_at: np.ndarray
    completed_by: np.ndarray
    dual_allocations: int = 0
    fallbacks: int = 0
    task_xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))


class MissionSim:
    """One mission, one decision step at a time (a batch of one through :func:`decision_step`).

    Costs handed to policies are normalised by the world size (unit-square units), as the ROS
    planner does. Typical use::

        sim = MissionSim()
        result = sim.run_episode(policy, mission, rng, max_steps=100)

    :param dt: seconds per decision step; an agent's step is ``speed * dt``.
    :param weights: cost weights (default distance only, the paper's experiments).
    """

    def __init__(self, *, dt: float = 1.0, weights: CostWeights = DISTANCE_ONLY):
        self.dt = float(dt)
        self.weights = weights
        self.mission = None
        self.rng = None

    def reset(self, mission: Mission, rng: np.random.Generator) -> None:
        """Start ``mission`` from its initial poses; ``rng`` drives the wandering."""
        self.mission = mission
        self.rng = rng
        self.tasks = mission.task_arrays()
        self.coupling = coupling_costs(mission)
        n, m = len(mission.agents), len(mission.tasks)
        self.xy = mission.agent_xy()[None]
        self.task_xy = self.tasks.xy[None]
        self.step_len = (mission.agent_speeds() * self.dt)[None]
        self.done = np.zeros((1, m), dtype=bool)
        self.dwell_done = np.zeros((1, m))
        self.alloc = np.full((1, n), -1, dtype=np.int64)
        self.t = np.zeros(1)
        self.steps = 0

    @property
    def finished(self) -> bool:
        return bool(self.done.all())

    def costs(self) -> np.ndarray:
        """``(n, m)`` cost matrix at the current time, in units of the world side."""
        cost = cost_matrix(self.xy, self.tasks, self.done, t=self.t, dwell_done=self.dwell_done,
                           coupling=self.coupling, weights=self.weights, task_xy=self.task_xy)
        return cost[0] / self.mission.world_size

    def observe(self):
        """``(alloc, costs, done)``: what a policy's ``decide`` receives."""
        return self.alloc[0].copy(), self.costs(), self.done[0].copy()

    def step(self, action, heading=None) -> np.ndarray:
        """Apply one joint action; return ``completed_by`` ``(m,)`` of this step."""
        action = np.asarray(action, dtype=np.int64).reshape(1, -1)
        heading = None if heading is None else np.asarray(heading, dtype=float).reshape(1, -1)
        self.xy, self.done, self.dwell_done, self.alloc, self.t, completed_by = decision_step(
            self.xy, self.task_xy, self.tasks, self.done, self.dwell_done, self.t, action,
            self.step_len, self.dt, self.mission.world_size, self.rng, heading=heading)
        self.steps += 1
        return completed_by[0]

    def run_episode(self, policy, mission: Mission, rng: np.random.Generator,
                    max_steps: int = DEFAULT_MAX_STEPS) -> EpisodeResult:
        """Run ``policy`` on ``mission`` until every task is done or ``max_steps`` steps.

        ``policy.decide(inputs)`` (a :class:`~.protocol.Policy`) is called once per step with
        the current allocation, the normalised costs and the done flags (no scene); its
        ``last.fallback`` counts the decisions that fell back to greedy.
        """
        self.reset(mission, rng)
        n, m = len(mission.agents), len(mission.tasks)
        trajectory = [self.xy[0].copy()]
        allocations = []
        completed_at = np.full(m, -1, dtype=np.int64)
        completed_by = np.full(m, -1, dtype=np.int64)
        dual = fallbacks = 0
        while not self.finished and self.steps < max_steps:
            inputs = DecisionInputs(*self.observe())
            action = np.asarray(policy.decide(inputs), dtype=np.int64).reshape(n)
            fallbacks += policy.last.fallback
            dual += int(count_dual(action))
            allocations.append(action.copy())
            by = self.step(action)
            newly = by >= 0
            completed_at[newly] = self.steps
            completed_by[newly] = by[newly]
            trajectory.append(self.xy[0].copy())
        return EpisodeResult(
            steps=self.steps, livelock=not self.finished, trajectory=np.array(trajectory),
            allocations=np.array(allocations, dtype=np.int64).reshape(-1, n),
            completed_at=completed_at, completed_by=completed_by, dual_allocations=dual,
            fallbacks=fallbacks, task_xy=self.task_xy[0].copy())


@dataclass
class BatchStep:
    """What one :meth:`BatchSim.step` did, per env.

    ``terminal`` (all tasks done), ``completed`` (tasks done in this step) and ``dual`` (dual
    allocations in the action).
    """

    terminal: np.ndarray
    completed: np.ndarray
    dual: np.ndarray


def _batch_view(get, doc):
    """Make a ``(B, ...)`` attribute of :class:`BatchSim`: reads a view, assignment copies in."""
    def assign(self, value):
        get(self)[...] = value
    return property(get, assign, doc=doc)


class BatchSim:
    """Many random paper-setting episodes stepped together (the trainer's simulator).

    Every env has ``n`` agents and ``m`` tasks placed uniformly in the world, drawn exactly as
    :func:`mission_common.mission.random_mission` draws them (agents first, then tasks), so a batch
    of one seeded like a :class:`MissionSim` reproduces it step for step.

    :param speed: agent speed; the step is ``speed * dt``.
    :param radius: completion radius of every task; :param dwell: dwell of every task.
    """

    def __init__(self, n_agents: int, n_tasks: int, num_envs: int, rng: np.random.Generator, *,
                 speed: float = PAPER_SPEED, world_size: float = PAPER_WORLD_SIZE,
                 radius: float = 0.0, dwell: float = 0.0, dt: float = 1.0,
                 weights: CostWeights = DISTANCE_ONLY):
        self.n, self.m, self.num_envs = int(n_agents), int(n_tasks), int(num_envs)
        self.rng = rng
        self.world_size = float(world_size)
        self.dt = float(dt)
        self.step_len = float(speed) * self.dt
        self.weights = weights
        m = self.m
        self.tasks = TaskArrays(
            xy=np.zeros((m, 2)), radius=np.full(m, float(radius)), dwell=np.full(m, float(dwell)),
            window_open=np.zeros(m), window_close=np.full(m, np.inf), priority=np.ones(m))
        b = self.num_envs
        # The state is stored env-minor (one contiguous row over the batch per agent or task
        # and axis): the paper path and the batch encoders work on whole rows. The (B, ...)
        # attributes below are views of it.
        self._coords = np.zeros((2, self.n + m, b))     # x and y planes, agents then tasks
        self._done = np.zeros((m, b), dtype=bool)
        self._dwell = np.zeros((m, b))
        self._alloc = np.full((self.n, b), -1, dtype=np.int64)
        self._env = np.arange(b, dtype=np.int64)
        self.t = np.zeros(b)
        self.steps = np.zeros(b, dtype=np.int64)
        # The paper setting takes the row-wise path below (same arithmetic, same stream).
        self._paper = (weights == DISTANCE_ONLY and radius == 0.0 and dwell == 0.0
                       and self.dt > 0 and m > 0)
        self.reset(np.ones(b, dtype=bool))

    # (B, ...) views of the env-minor state; assigning to one copies into it.
    xy = _batch_view(lambda self: self._coords[:, :self.n].transpose(2, 1, 0),
                     '``(B, n, 2)`` agent positions')
    task_xy = _batch_view(lambda self: self._coords[:, self.n:].transpose(2, 1, 0),
                          '``(B, m, 2)`` task positions')
    done = _batch_view(lambda self: self._done.T, '``(B, m)`` done flags')
    # In the paper setting a task's dwell is dt once it is done (done at once, never again).
    dwell_done = _batch_view(lambda self: (self._done * self.dt).T if self._paper
                             else self._dwell.T, '``(B, m)`` dwell accumulated')
    alloc = _batch_view(lambda self: self._alloc.T, '``(B, n)`` current allocation')

    def reset(self, which: np.ndarray) -> None:
        """Start fresh random episodes in the envs where ``which`` ``(B,)`` bool is True."""
        which = np.asarray(which, dtype=bool)
        idx = np.flatnonzero(which)
        if not idx.size:
            return
        # As rng.uniform(0, world) draws them (0 + world * u), faster.
        pts = self.rng.random((idx.size, self.n + self.m, 2))
        pts *= self.world_size
        rows = self._coords.reshape(-1, self.num_envs)
        rows[:, idx] = pts.transpose(2, 1, 0).reshape(len(rows), -1)
        # The rest is cleared by scatters on the reset envs (a few % of the batch per step:
        # cheaper than products over the whole batch).
        self._done[:, idx] = False
        if not self._paper:
            self._dwell[:, idx] = 0.0
        self._alloc[:, idx] = -1
        self.t[idx] = 0.0
        self.steps[idx] = 0

    @property
    def finite_costs(self) -> bool:
        """Whether every cost is finite (the paper setting's distances are)."""
        return self._paper

    def costs(self, which=None) -> np.ndarray:
        """``(B, n, m)`` normalised cost matrices (of the envs ``which`` if given)."""
        if self._paper:
            return self.paper_costs(which)
        if which is None:
            cost = cost_matrix(self.xy, self.tasks, self.done, t=self.t,
                               dwell_done=self.dwell_done, weights=self.weights,
                               task_xy=self.task_xy)
        else:
            cost = cost_matrix(self.xy[which], self.tasks, self.done[which], t=self.t[which],
                               dwell_done=self.dwell_done[which], weights=self.weights,
                               task_xy=self.task_xy[which])
        return cost if self.world_size == 1.0 else cost / self.world_size

    def step(self, action) -> BatchStep:
        """Apply the joint actions ``(B, n)`` (a transposed ``(n, B)`` array is cheapest)."""
        action = np.asarray(action, dtype=np.int64)
        if self._paper:
            terminal, completed = self._paper_step(action)
        else:
            before = self._done.copy()
            self.xy, self.done, self.dwell_done, self.alloc, self.t, _ = decision_step(
                self.xy, self.task_xy, self.tasks, self.done, self.dwell_done, self.t, action,
                self.step_len, self.dt, self.world_size, self.rng)
            terminal = self._done.all(0)
            completed = (self._done & ~before).sum(0)
        self.steps += 1
        return BatchStep(terminal=terminal, completed=completed, dual=count_dual(action))

    # --- the paper setting, row-wise over the batch ------------------------------------------
    # decision_step and cost_matrix broadcast over tiny trailing axes (agents, tasks, x/y),
    # where numpy's per-inner-loop overhead dominates; at radius 0, no dwell, no time windows
    # and distance-only costs the same element-wise arithmetic runs on whole rows over the
    # batch (env-minor state) instead; tests check both paths equal bit for bit.

    def paper_costs(self, which=None):
        """Return cost_matrix's distances (0 for done tasks), computed pair-major.

        Returned as the ``(B, n, m)`` view of an ``(n, m, B)`` array: the batch encoders work
        pair-major too, so they need no transposed copy.
        """
        n, coords, done = self.n, self._coords, self._done
        if which is not None:
            which = np.asarray(which)
            which = np.flatnonzero(which) if which.dtype == bool else which
            coords, done = coords.take(which, 2), done.take(which, 1)
        # One agent at a time against the task rows (broadcasting over the short agent and
        # task axes together is several times slower), into one (n, m, B) array.
        dist = np.empty((n, self.m, coords.shape[-1]))
        dy = np.empty(dist.shape[1:])
        for i in range(n):
            dx = dist[i]
            np.subtract(coords[0, i], coords[0, n:], out=dx)
            dx *= dx
            np.subtract(coords[1, i], coords[1, n:], out=dy)
            dy *= dy
            dx += dy
        np.sqrt(dist, out=dist)
        # A product, not np.where: selects over an irregular mask are slow.
        dist *= (~done).astype(float)
        cost = dist.transpose(2, 0, 1)
        return cost if self.world_size == 1.0 else cost / self.world_size


    def paper_pair_costs(self):
        """Return paper_costs' distances pair-major ``(n m, B)``, +inf for done tasks, and done.

        The order encoder's trainer path: the same values for the open tasks; a done task's x is
        taken as +inf, so ``(x - inf)^2`` and the distance are +inf. ``done`` is the ``(m, B)``
        flags.
        """
        n, coords, done = self.n, self._coords, self._done
        # 0.0 or +inf by the bits (an integer product: np.where is several times slower).
        task_x = done.astype(np.int64)
        task_x *= np.int64(0x7FF0000000000000)
        task_x = task_x.view(float)
        task_x += coords[0, n:]
        dist = np.empty((n, self.m, coords.shape[-1]))
        dy = np.empty(dist.shape[1:])
        for i in range(n):
            dx = dist[i]
            np.subtract(coords[0, i], task_x, out=dx)
            dx *= dx
            np.subtract(coords[1, i], coords[1, n:], out=dy)
            dy *= dy
            dx += dy
        np.sqrt(dist, out=dist)
        if self.world_size != 1.0:
            dist /= self.world_size
        return dist.reshape(n * self.m, -1), done


    def _paper_step(self, action):
        """Apply :func:`~.simulator.decision_step` at radius 0, no dwell, no windows.

        The same arithmetic, row-wise. Returns ``(terminal, completed)`` per env.
        """
        b, n, m = self.num_envs, self.n, self.m
        step = self.step_len
        act = np.ascontiguousarray(action.T)                  # (n, B)
        # Each agent's task as a flat index into the (m, B) rows.
        flat_task = np.maximum(act, 0)
        np.minimum(flat_task, m - 1, out=flat_task)
        flat_task *= b
        flat_task += self._env
        flat_task = flat_task.reshape(-1)
        done_flat = self._done.reshape(-1)
        allocated = act.reshape(-1) >= 0
        # Gathers with mode='clip' (the indices are valid; numpy's default mode is slower).
        allocated &= ~done_flat.take(flat_task, mode='clip')
        gx = self._coords[0, n:].reshape(-1).take(flat_task, mode='clip')
        gy = self._coords[1, n:].reshape(-1).take(flat_task, mode='clip')
        x, y = self._coords[0, :n].reshape(-1), self._coords[1, :n].reshape(-1)   # views
        # motion.move_agents: a heading drawn for every agent, step_toward or wander.
        # uniform(0, 2 pi) is 0 + 2 pi u per draw: the same values as random() * 2 pi, faster.
        # (Only the wanderers' draws are scaled: the same product per value.)
        heading = self.rng.random((b, n))
        # cos and sin (the costly part) only for the wandering agents (numpy's cos and sin
        # give each value the same bits wherever it sits in an array: tested).
        wandering = np.flatnonzero(~allocated)
        if wandering.size:
            # Wanderer (agent i, env e), at i b + e, has the heading drawn at e n + i: n times
            # its index less i (b n - 1) (wanderers come agent by agent: no integer division).
            head_at = wandering * n
            for start in np.searchsorted(wandering, b * np.arange(1, n)).tolist():
                head_at[start:] -= b * n - 1
            head = heading.reshape(-1).take(head_at, mode='clip')
            head *= 2.0 * np.pi
            world = self.world_size
            # np.clip's bounds as minimum(maximum()): the same values, less overhead.
            wander_x = np.cos(head)
            wander_x *= step
            wander_x += x.take(wandering, mode='clip')
            np.maximum(wander_x, 0.0, out=wander_x)
            np.minimum(wander_x, world, out=wander_x)
            wander_y = np.sin(head, out=head)
            wander_y *= step
            wander_y += y.take(wandering, mode='clip')
            np.maximum(wander_y, 0.0, out=wander_y)
            np.minimum(wander_y, world, out=wander_y)
        dx, dy = gx - x, gy - y
        dist = dx * dx
        dist += dy * dy
        np.sqrt(dist, out=dist)
        # step_toward's where(dist > step, step / dist, 1): step / dist rounds to <= 1 exactly
        # when dist > step, and fmin maps the rest (>= 1, inf or nan at dist 0) to 1.
        with np.errstate(divide='ignore', invalid='ignore'):
            scale = np.divide(step, dist, out=dist)
            np.fmin(scale, 1.0, out=scale)
        dx *= scale
        dy *= scale
        x += dx             # in place: x + dx * scale, the same sum as (dx * scale) + x
        y += dy
        if wandering.size:
            x[wandering] = wander_x
            y[wandering] = wander_y
        # progress.update_progress: an allocated agent on its open task does it at once.
        ex = np.subtract(x, gx, out=dx)
        ey = np.subtract(y, gy, out=dy)
        ex *= ex
        ey *= ey
        ex += ey
        at_task = ex <= SQUARED_REACH
        at_task &= allocated
        # Tasks reached this step (they were open), per task and agent: row ops on each agent's
        # task where it arrived (-1 elsewhere), no scatter of repeated indices.
        task8 = act.astype(np.int8)
        arrived = task8 + np.int8(1)
        arrived *= at_task.reshape(n, b).view(np.int8)
        arrived -= np.int8(1)
        terminal = np.ones(b, dtype=bool)
        completed = np.zeros(b, dtype=np.int8)
        for j in range(m):
            reached = arrived[0] == j
            for i in range(1, n):
                reached |= arrived[i] == j
            self._done[j] |= reached
            completed += reached.view(np.int8)
            terminal &= self._done[j]
        # An allocated agent keeps its task unless an agent arrived at it (it was open).
        keep = allocated.reshape(n, b)
        for i in range(n):
            for k in range(n):
                keep[i] &= arrived[k] != task8[i]
        # The allocation kept, -1 otherwise: a product (np.where over integers is slower).
        alloc = act + 1
        alloc *= keep
        alloc -= 1
        self._alloc = alloc
        self.t += self.dt
        return terminal, completed.astype(np.int64)
