# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The planner's side of the observer (Fig. 2): fed from odometry, correcting every policy.

:class:`ModelCorrection` owns a :class:`~.estimator.ProgressObserver` and is what
:class:`~mission_planner.core.planner_core.PlannerCore` calls:

- **feeding**: every accepted pose of an agent that has a goal (the goal tracker's task) is one
  observation toward that goal; a new goal, no goal, or a pose within ``arrive_tol`` of the goal
  (dwelling, or a Nav2 robot stopped short) resets the agent's pending sample, so a sample never
  counts a stop as slow driving. The observer learns whether or not correction is on.
- **correction** (:meth:`ModelCorrection.correct`): the policy's costs are scaled by the
  observer's time scale per pair (distance -> time-equivalent distance at the nominal speed);
  ``inf`` (forbidden) and 0 (finished) stay as they are. A route planner's scene gets one step
  per agent, ``step * f[i]``, and the region factors' share of every leg's time (the scene's
  ``start_factor`` and ``between_factor``: a route planner plans from the scene's geometry).
- **prediction** (:meth:`ModelCorrection.forecast`): the time to finish the mission, simple and
  documented: each available agent first finishes its current task (corrected travel time),
  then, for a route planner, the rest of its route in the plan's order; the open tasks left
  are dealt out greedily, each to the agent that reaches it first (list scheduling on
  corrected travel times, from where that agent's last task is). Every leg after the current
  one starts ``leg_overhead`` later (the planner: half a decision period, the mean wait for
  the decision that starts it; without it the forecast runs short), and a task is
  not finished before its window opens. Dwell times are not known to the planner and count
  0; a task no available agent may do (forbidden, every agent out) gets no time and is not in
  the mission's prediction.

Pure: numpy only, no rclpy.
"""

from dataclasses import dataclass, replace
import math

import numpy as np

from mission_planner.observer.estimator import ObserverParams, ProgressObserver
from mission_planner.policy.protocol import DecisionInputs


@dataclass(frozen=True)
class Forecast:
    """When the mission and its tasks should finish, from now (seconds).

    :ivar remaining: time until the last task reached is done (0 when nothing is left, nan when
        no available agent can do the open tasks).
    :ivar task_eta: ``(m,)`` predicted time until each task is reached (nan: finished, or
        nobody can).
    """

    remaining: float
    task_eta: np.ndarray


class ModelCorrection:
    """The observer fed by the planner's odometry and applied to its policy inputs.

    :param n_agents: agents; :param world_size: side of the world (m).
    :param speed: modelled agent speed (m/s); :param params: the observer's gains.
    :param speeds: optional ``(n,)`` each agent's modelled speed (the fleet's): the prior of
        its speed factor, ``speeds[i] / speed`` (None: ``speed`` for all).
    """

    def __init__(self, n_agents: int, world_size: float, speed: float,
                 params: ObserverParams = ObserverParams(), speeds=None):
        self.observer = ProgressObserver(n_agents, world_size, speed, params, speeds)
        self._goal = [None] * n_agents
        self._rows = {}   # agent -> (key, time-scale row): the cache of time_scale
        # (fit version, tasks, rounded region factors, (m, m) region scale of task-task legs)
        self._between_cache = None

    def configure(self, speed: float, params: ObserverParams, speeds=None) -> None:
        """Adopt a new nominal speed, per-agent speeds and gains (grid and region prior stay)."""
        self.observer.speed = float(speed)
        self.observer.params = replace(params, grid=self.observer.params.grid,
                                       region_prior=self.observer.params.region_prior)
        self.observer.set_prior(speeds)

    def observe(self, i: int, now: float, xy, goal, arrive_tol: float) -> None:
        """Agent ``i`` is at ``xy`` at ``now`` while driving to ``goal`` (None: no goal)."""
        if goal is None:
            self.reset(i)
            return
        if self._goal[i] != goal:
            self.observer.reset_agent(i)
            self._goal[i] = goal
        if math.hypot(goal[0] - xy[0], goal[1] - xy[1]) <= arrive_tol:
            self.observer.reset_agent(i)
            return
        self.observer.observe(i, now, xy, goal)

    def reset(self, i: int) -> None:
        """Forget agent ``i``'s pending sample (a new goal, or none)."""
        self.observer.reset_agent(i)
        self._goal[i] = None

    def correct(self, inputs: DecisionInputs, agent_xy, task_xy) -> DecisionInputs:
        """Return ``inputs`` with corrected costs (and a route planner's scene corrected).

        The scene gets the per-agent step ``step * f[i]`` and the region factors' share of
        every leg's time: ``start_factor`` (agent to task) and ``between_factor`` (task to
        task), ``1 / s(segment)``, once the observer has any sample.
        """
        costs = inputs.costs
        scale = self.time_scale(agent_xy, task_xy) if costs.size else None
        if costs.size:
            costs = costs * scale
        scene = inputs.scene
        if scene is None:
            return replace(inputs, costs=costs)
        factors = self.observer.speed_factor
        if (factors != 1.0).any():
            step = np.broadcast_to(np.asarray(scene.step, dtype=float), (len(inputs.alloc),))
            scene = replace(scene, step=step * factors)
        if self.observer.version and scale is not None:
            # time_scale is 1 / (f[i] * s): its rows times f[i] are the regions' share.
            scene = replace(scene, start_factor=scale * factors[:len(scale), None],
                            between_factor=self._between(task_xy))
        return replace(inputs, costs=costs, scene=scene)

    def _between(self, task_xy) -> np.ndarray:
        """Return the region scale of every task-to-task segment, cached.

        Every sample moves every region's factor a little: the cache keys on the tasks and the
        region log factors rounded to 0.01, so the ``(m, m)`` table is computed again only when
        a region's factor changed by about that much (it is the costliest part of a decision's
        inputs at many tasks).
        """
        obs, cached = self.observer, self._between_cache
        tasks = np.asarray(task_xy, dtype=float).tobytes()
        if cached is not None and cached[0] == obs.version and cached[1] == tasks:
            return cached[3]   # no new sample: the common case, every odometry message
        regions = np.round(obs.log_s, 2).tobytes()
        if cached is None or cached[1] != tasks or cached[2] != regions:
            table = obs.region_scale(task_xy, task_xy)
        else:
            table = cached[3]
        self._between_cache = (obs.version, tasks, regions, table)
        return table

    def time_scale(self, agent_xy, task_xy) -> np.ndarray:
        """Return the observer's ``(n, m)`` time scale, cached per agent row.

        This runs on every odometry message (each builds the policy inputs): a row is computed
        again only when the fit or the tasks changed or the agent moved into another cell of
        ``1 / (8 * grid)`` of the world side (the region factors along its segments are sampled
        from there; the cost itself stays the exact live distance).
        """
        obs = self.observer
        cell = max(obs.extent) / (8 * obs.params.grid)
        task_key = np.asarray(task_xy, dtype=float).tobytes()
        rows = []
        for i, (x, y) in enumerate(np.asarray(agent_xy, dtype=float).tolist()):
            seen = math.isfinite(x) and math.isfinite(y)
            q = (int(x // cell), int(y // cell)) if seen else None
            key = (obs.version, q, task_key)
            cached = self._rows.get(i)
            if cached is None or cached[0] != key:
                at = ((q[0] + 0.5) * cell, (q[1] + 0.5) * cell) if seen else (x, y)
                cached = (key, obs.time_scale([at], task_xy, agents=[i])[0])
                self._rows[i] = cached
            rows.append(cached[1])
        return np.array(rows)

    def forecast(self, agent_xy, task_xy, alloc, done, available, allowed, *, routes=None,
                 leg_overhead: float = 0.0, current_overhead: float = 0.0,
                 ready_in=None) -> Forecast:
        """Predict the mission's remaining time (module docstring).

        :param allowed: ``(n, m)`` bool, the pairs that may be allocated (finite cost).
        :param routes: a route planner's plan, the tasks per agent in the order it will do them
            (its first the current one); its open tasks are forecast in that order, before the
            list scheduling of the rest.
        :param leg_overhead: seconds each leg after an agent's current one waits before it
            starts (half a decision period: the next leg starts at the next decision).
        :param current_overhead: seconds added to each agent's current leg (the simulator's
            legs of whole steps: half a step on average; 0 in ROS, where a leg ends on arrival).
        :param ready_in: ``(m,)`` seconds from now until each task's window opens (a task
            cannot be finished before); None: every window is open.
        """
        agent_xy = np.asarray(agent_xy, dtype=float)
        task_xy = np.asarray(task_xy, dtype=float).reshape(-1, 2)
        m = len(task_xy)
        eta = np.full(m, math.nan)
        ready = np.zeros(m) if ready_in is None else np.maximum(np.asarray(ready_in, float), 0.0)
        ok = np.asarray(available, dtype=bool) & np.isfinite(agent_xy).all(-1)
        free_at = np.where(ok, 0.0, math.inf)
        pos = np.where(ok[:, None], agent_xy, 0.0)
        open_tasks = ~np.asarray(done, dtype=bool)
        allowed = np.asarray(allowed, dtype=bool) & ok[:, None]

        def finish(i, j, at):
            at = max(at, ready[j])
            free_at[i], pos[i], eta[j] = at, task_xy[j], at
            open_tasks[j] = False

        first = self._travel(pos, task_xy) if m else None
        for i, j in enumerate(np.asarray(alloc).tolist()):
            if ok[i] and 0 <= j < m and open_tasks[j]:
                finish(i, j, first[i, j] + current_overhead)
        for i, route in enumerate(routes if routes is not None else ()):
            for j in (int(j) for j in route):
                if i < len(ok) and 0 <= j < m and open_tasks[j] and allowed[i, j]:
                    finish(i, j, free_at[i] + leg_overhead
                           + self._travel(pos[i:i + 1], task_xy[j:j + 1], agents=[i])[0, 0])
        while open_tasks.any():
            reach = np.maximum(free_at[:, None] + leg_overhead + self._travel(pos, task_xy),
                               ready[None, :])
            reach[~(allowed & open_tasks[None, :])] = math.inf
            i, j = np.unravel_index(int(np.argmin(reach)), reach.shape)
            if not math.isfinite(reach[i, j]):
                break
            finish(i, j, reach[i, j])
        reached = eta[np.isfinite(eta)]
        if open_tasks.any() and not reached.size:
            return Forecast(math.nan, eta)
        return Forecast(float(reached.max()) if reached.size else 0.0, eta)

    def _travel(self, from_xy, task_xy, agents=None) -> np.ndarray:
        """Return the corrected seconds from each row of ``from_xy`` to each task.

        :param agents: the agent of each row (None: row ``i`` is agent ``i``).
        """
        d = np.hypot(*(from_xy[:, None, :] - task_xy[None, :, :]).transpose(2, 0, 1))
        scale = self.observer.time_scale(from_xy, task_xy, agents=agents)
        return d / self.observer.speed * scale

    def stats(self, agent_names) -> dict:
        """Per agent the estimated speed factor and the last prediction error (for diagnostics).

        The error is the last sample's clipped log error: ``log(observed rate / predicted)``.
        """
        obs = self.observer
        out = {}
        for i, name in enumerate(agent_names):
            out[f'speed_factor/{name}'] = f'{obs.speed_factor[i]:.3f}'
            error = obs.last_error[i]
            out[f'prediction_error/{name}'] = 'nan' if math.isnan(error) else f'{error:+.3f}'
            out[f'observer_samples/{name}'] = int(obs.samples[i])
        return out
