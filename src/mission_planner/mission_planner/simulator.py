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

        ``policy.decide(alloc, costs, done)`` (a :class:`~.policy_protocol.Policy`) is called once
        per step with the current allocation, the normalised costs and the done flags; its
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
            action = np.asarray(policy.decide(*self.observe()), dtype=np.int64).reshape(n)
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
        shape = (self.num_envs,)
        self.xy = np.zeros(shape + (self.n, 2))
        self.task_xy = np.zeros(shape + (m, 2))
        self.done = np.zeros(shape + (m,), dtype=bool)
        self.dwell_done = np.zeros(shape + (m,))
        self.alloc = np.full(shape + (self.n,), -1, dtype=np.int64)
        self.t = np.zeros(shape)
        self.steps = np.zeros(shape, dtype=np.int64)
        # The paper setting takes the column-wise path below (same arithmetic, same stream).
        self._paper = (weights == DISTANCE_ONLY and radius == 0.0 and dwell == 0.0
                       and self.dt > 0 and m > 0)
        self.reset(np.ones(shape, dtype=bool))

    def reset(self, which: np.ndarray) -> None:
        """Start fresh random episodes in the envs where ``which`` is True."""
        idx = np.flatnonzero(which)
        if not idx.size:
            return
        pts = self.rng.uniform(0.0, self.world_size, size=(idx.size, self.n + self.m, 2))
        self.xy[idx] = pts[:, :self.n]
        self.task_xy[idx] = pts[:, self.n:]
        self.done[idx] = False
        self.dwell_done[idx] = 0.0
        self.alloc[idx] = -1
        self.t[idx] = 0.0
        self.steps[idx] = 0

    def costs(self, which=None) -> np.ndarray:
        """``(B, n, m)`` normalised cost matrices (of the envs ``which`` if given)."""
        if self._paper:
            return self._paper_costs(which)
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
        action = np.asarray(action, dtype=np.int64)
        before = self.done
        if self._paper:
            self._paper_step(action)
        else:
            self.xy, self.done, self.dwell_done, self.alloc, self.t, _ = decision_step(
                self.xy, self.task_xy, self.tasks, self.done, self.dwell_done, self.t, action,
                self.step_len, self.dt, self.world_size, self.rng)
        self.steps += 1
        # Per-task loops instead of reductions over the short task axis (faster on a batch).
        terminal = np.ones(self.num_envs, dtype=bool)
        completed = np.zeros(self.num_envs, dtype=np.int64)
        for j in range(self.m):
            terminal &= self.done[:, j]
            completed += self.done[:, j] & ~before[:, j]
        return BatchStep(terminal=terminal, completed=completed, dual=count_dual(action))

    # --- the paper setting, laid out for a big batch ------------------------------------------
    # decision_step and cost_matrix broadcast over tiny trailing axes (agents, tasks, x/y),
    # where numpy's per-inner-loop overhead dominates; at radius 0, no dwell, no time windows
    # and distance-only costs the same element-wise arithmetic runs on whole columns instead
    # (tests check both paths equal bit for bit, random stream included).

    def _paper_costs(self, which=None):
        """cost_matrix's distances (0 for done tasks), computed pair-major.

        Returned as the ``(B, n, m)`` view of an ``(n, m, B)`` array: the batch encoders work
        pair-major too, so they need no transposed copy.
        """
        xy, task_xy, done = ((self.xy, self.task_xy, self.done) if which is None else
                             (self.xy[which], self.task_xy[which], self.done[which]))
        agent_cols = np.ascontiguousarray(xy.transpose(1, 2, 0))      # (n, 2, B)
        task_cols = np.ascontiguousarray(task_xy.transpose(1, 2, 0))  # (m, 2, B)
        dx = agent_cols[:, None, 0] - task_cols[None, :, 0]
        dy = agent_cols[:, None, 1] - task_cols[None, :, 1]
        dx *= dx
        dy *= dy
        dx += dy
        np.sqrt(dx, out=dx)
        # A product, not np.where: selects over an irregular mask are slow.
        dx *= ~np.ascontiguousarray(done.T)
        cost = dx.transpose(2, 0, 1)
        return cost if self.world_size == 1.0 else cost / self.world_size

    def _paper_step(self, action):
        """:func:`decision_step` at radius 0, no dwell, no windows (same arithmetic)."""
        b, n, m = self.num_envs, self.n, self.m
        step = self.step_len
        flat_task = np.minimum(np.maximum(action, 0), m - 1)
        flat_task += (np.arange(b) * m)[:, None]
        done_flat = self.done.reshape(-1)
        allocated = (action >= 0) & ~done_flat[flat_task]
        task_coords = self.task_xy.reshape(-1)
        flat_task = flat_task.reshape(-1)
        gx, gy = task_coords[2 * flat_task], task_coords[2 * flat_task + 1]
        # One row per agent of the batch; x and y are strided views into it.
        agent_xy = self.xy.reshape(-1, 2)
        x, y = agent_xy[:, 0], agent_xy[:, 1]
        # motion.move_agents: a heading drawn for every agent, step_toward or wander.
        heading = self.rng.uniform(0.0, 2.0 * np.pi, size=(b, n)).reshape(-1)
        dx, dy = gx - x, gy - y
        dist = np.sqrt(dx * dx + dy * dy)
        # step_toward's where(dist > step, step / dist, 1): step / dist rounds to <= 1 exactly
        # when dist > step, and fmin maps the rest (>= 1, inf or nan at dist 0) to 1.
        with np.errstate(divide='ignore', invalid='ignore'):
            scale = np.fmin(step / dist, 1.0)
        new = np.empty_like(agent_xy)
        new_x, new_y = new[:, 0], new[:, 1]
        np.multiply(dx, scale, out=new_x)
        new_x += x
        np.multiply(dy, scale, out=new_y)
        new_y += y
        # cos and sin (the costly part) only for the wandering agents.
        allocated = allocated.reshape(-1)
        wandering = np.flatnonzero(~allocated)
        if wandering.size:
            head = heading[wandering]
            world = self.world_size
            new_x[wandering] = np.clip(x[wandering] + np.cos(head) * step, 0.0, world)
            new_y[wandering] = np.clip(y[wandering] + np.sin(head) * step, 0.0, world)
        # progress.update_progress: an allocated agent on its open task does it at once.
        ex, ey = new_x - gx, new_y - gy
        at_task = allocated & (np.sqrt(ex * ex + ey * ey) <= 0.0 + 1e-9)
        worked = flat_task[at_task]      # repeated indices set / add once
        done = self.done.copy()
        done.reshape(-1)[worked] = True
        dwell_done = self.dwell_done.copy()
        dwell_done.reshape(-1)[worked] += self.dt
        self.xy, self.done, self.dwell_done = new.reshape(b, n, 2), done, dwell_done
        keep = allocated & ~done.reshape(-1)[flat_task]
        self.alloc = np.where(keep.reshape(b, n), action, -1)
        self.t = self.t + self.dt
