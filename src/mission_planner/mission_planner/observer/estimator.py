# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The observer of the paper's Fig. 2: predicted against actual progress, online model correction.

System model: an agent ``i`` driving to its goal closes the straight-line distance at the rate
``speed * f[i] * s[r]``, where ``speed`` is the nominal speed, ``f[i]`` the agent's speed factor
(payload, a slower robot) and ``s[r]`` the progress factor of the world region ``r`` it is in (a
Nav2 path around an obstacle closes the distance more slowly than the robot drives). Both are 1
until observed.

Observation: two pose samples of an agent with a goal, at least ``min_dt`` apart, give one
progress rate (distance closed / time). In log space the model is linear,
``y = log(rate / speed) = log f[i] + log s[r]``, and the correction is least squares with
forgetting: each sample enters with weight 1 while the agent's older ones decay by ``1 - gain``
(the gain K of Fig. 2: about ``1 / gain`` samples per agent are remembered, so the model follows
a robot that changes; one robot's samples never age another's, so a region one robot drove
through stays known while the others drive elsewhere). Robust to outliers: a sample's error
against the current model is clipped to ``+-clip`` before it enters, so one stopped robot or
pose jump moves the fit by a bounded amount. A ridge term ``region_prior`` pulls every region's
factor to 1. The samples fix only the sums ``log f[i] + log s[r]``; the split is set where most
of the world is as modelled: the visited regions' median factor is 1, so a factor every region
shares is the agent's, and a region's own factor is where the agents that drove there were
slower than elsewhere. Factors stay in ``[1 / limit, limit]``.

Corrected costs turn distance into time at the nominal speed: ``J[i, j] / (f[i] * s)``, with
``s`` the harmonic mean of the region factors along the straight segment, so every policy
(learned or peer) still sees distance-like costs. Pure: numpy only.
"""

from dataclasses import dataclass
import math

import numpy as np


@dataclass(frozen=True)
class ObserverParams:
    """The observer's gains and bounds (the planner's ``model_*`` parameters).

    :ivar gain: forgetting per sample, in (0, 1): the agent's old samples decay by ``1 - gain``.
    :ivar region_prior: ridge weight pulling each region's log factor to 0 (samples' worth).
    :ivar clip: bound on one sample's log error (robustness to outliers).
    :ivar limit: factors stay in ``[1 / limit, limit]``.
    :ivar grid: regions per side of the world square.
    :ivar min_dt: shortest time (s) one sample spans, so odometry jitter does not count.
    """

    gain: float = 0.01
    region_prior: float = 0.5
    clip: float = math.log(3.0)
    limit: float = 5.0
    grid: int = 4
    min_dt: float = 0.2

    def __post_init__(self):
        if not (0.0 < self.gain < 1.0 and self.region_prior > 0):
            raise ValueError('observer gain must be in (0, 1), region_prior > 0')
        if not (self.clip > 0 and self.limit > 1.0 and self.grid >= 1 and self.min_dt > 0):
            raise ValueError('observer clip, limit, grid and min_dt must be positive, limit > 1')


class ProgressObserver:
    """Speed factors per agent and progress factors per region, corrected online.

    :param n_agents: agents; :param world_size: side of the world square (regions tile it).
    :param speed: nominal speed (world units per second).
    :param speeds: optional ``(n,)`` each agent's own nominal speed (a fleet of several
        speeds): the prior of its speed factor is ``speeds[i] / speed`` (None: 1).
    """

    def __init__(self, n_agents: int, world_size: float, speed: float,
                 params: ObserverParams = ObserverParams(), speeds=None):
        self.params = params
        self.n_agents = n_agents
        self.world_size = float(world_size)
        #: The regions tile the rectangle from ``origin`` of size ``extent`` (the world's
        #: bounds, :meth:`set_world`); by default ``[0, world_size]^2``.
        self.origin = (0.0, 0.0)
        self.extent = (self.world_size, self.world_size)
        self.speed = float(speed)
        regions = params.grid * params.grid
        # The fit's sufficient statistics per (agent, region): every sample is one agent in one
        # region, so the normal equations over [log f..., log s...] are built from these when
        # solving. Each agent forgets only its own samples (a sample of one robot says nothing
        # new of another's, and a region visited by one robot stays known while others drive
        # elsewhere).
        self._weight = np.zeros((n_agents, regions))
        self._ysum = np.zeros((n_agents, regions))
        # Ridge terms (1e-6 keeps an agent without samples at factor 1).
        self._ridge = np.concatenate([np.full(n_agents, 1e-6),
                                      np.full(regions, params.region_prior)])
        # The fit's prior: an agent without samples has its nominal speed (the ridge's mean).
        self._prior = np.zeros(n_agents + regions)
        self.set_prior(speeds)
        self._stale = False
        #: Counts the samples that changed the fit (a cache of derived values keys on it).
        self.version = 0
        self.samples = np.zeros(n_agents, dtype=np.int64)
        self.last_error = np.full(n_agents, math.nan)
        self._anchor = [None] * n_agents

    def set_prior(self, speeds) -> None:
        """Take each agent's nominal speed ``speeds`` (None: ``speed`` for all) as its prior."""
        n = self.n_agents
        if speeds is None:
            self._prior[:n] = 0.0
        else:
            speeds = np.asarray(speeds, dtype=float)
            if speeds.shape != (n,) or not (np.isfinite(speeds) & (speeds > 0)).all():
                raise ValueError(f'speeds must be {n} finite numbers > 0, got {speeds.tolist()}')
            bound = math.log(self.params.limit)
            self._prior[:n] = np.clip(np.log(speeds / self.speed), -bound, bound)
        self._theta = self._prior.copy()
        self._stale = True

    def _fit(self) -> np.ndarray:
        if self._stale:
            n, w = self.n_agents, self._weight
            per_agent, per_region = w.sum(1), w.sum(0)
            gram = np.diag(np.concatenate([per_agent, per_region]) + self._ridge)
            gram[:n, n:] = w
            gram[n:, :n] = w.T
            rhs = (np.concatenate([self._ysum.sum(1), self._ysum.sum(0)])
                   + self._ridge * self._prior)
            theta = np.linalg.solve(gram, rhs)
            # The samples fix only the sums log f[i] + log s[r]: a shift of every visited
            # region against every agent that drove fits them alike. Fix it where most of the
            # world is as modelled, so a detour zone shows as its regions' factor and not as
            # every agent's speed: the visited regions' median factor is 1 (of an even count
            # the upper one: a detour slows progress, it does not speed it up).
            visited, driven = per_region > 0, per_agent > 0
            if visited.any():
                logs = np.sort(theta[n:][visited])
                shift = float(logs[len(logs) // 2])
                theta[:n][driven] += shift
                theta[n:][visited] -= shift
            bound = math.log(self.params.limit)
            self._theta = np.clip(theta, -bound, bound)
            self._stale = False
        return self._theta

    @property
    def log_f(self) -> np.ndarray:
        """Each agent's log speed factor."""
        return self._fit()[:self.n_agents]

    @property
    def log_s(self) -> np.ndarray:
        """Each region's log progress factor, ``(grid, grid)`` indexed ``[ix, iy]``."""
        g = self.params.grid
        return self._fit()[self.n_agents:].reshape(g, g)

    @property
    def speed_factor(self) -> np.ndarray:
        """Each agent's estimated speed factor (true / nominal speed)."""
        return np.exp(self.log_f)

    @property
    def region_factor(self) -> np.ndarray:
        """Each region's estimated progress factor, ``(grid, grid)`` indexed ``[ix, iy]``."""
        return np.exp(self.log_s)

    def set_world(self, bounds) -> None:
        """Tile ``bounds`` (a :class:`mission_common.world.WorldBounds`) with the regions."""
        self.origin = (float(bounds.x_min), float(bounds.y_min))
        self.extent = (float(bounds.width), float(bounds.height))

    def region(self, xy) -> tuple:
        """Return the region indices ``(ix, iy)`` of the point ``xy`` (clamped to the world)."""
        g = self.params.grid
        xy = np.asarray(xy, dtype=float) - self.origin
        cell = np.clip((xy / self.extent * g).astype(int), 0, g - 1)
        return int(cell[0]), int(cell[1])

    def reset_agent(self, i: int) -> None:
        """Forget agent ``i``'s pending sample (a new goal, or it stopped driving)."""
        self._anchor[i] = None

    def observe(self, i: int, t: float, xy, goal) -> float | None:
        """Feed agent ``i``'s pose at time ``t`` while it drives to ``goal``.

        :returns: the clipped log error of the sample it completed (against the model before
            the sample), or None when the pose completed no sample.
        """
        # Plain Python up to a completed sample: this runs on every odometry message.
        x, y = float(xy[0]), float(xy[1])
        goal = (float(goal[0]), float(goal[1]))
        dist = math.hypot(goal[0] - x, goal[1] - y)
        anchor = self._anchor[i]
        if anchor is None or anchor[2] != goal:
            self._anchor[i] = (t, dist, goal, (x, y))
            return None
        t0, d0, _, xy0 = anchor
        dt = t - t0
        if dt < self.params.min_dt:
            return None
        self._anchor[i] = (t, dist, goal, (x, y))
        closed = d0 - dist
        if dist <= 1e-9 or closed <= 0.0:
            # Arrived (the sample would count the stop) or blocked: no rate to learn from.
            return None
        ix, iy = self.region(((xy0[0] + x) / 2.0, (xy0[1] + y) / 2.0))
        k = self.n_agents + ix * self.params.grid + iy
        theta = self._fit()
        error = float(np.clip(math.log(closed / dt / self.speed) - theta[i] - theta[k],
                              -self.params.clip, self.params.clip))
        y = theta[i] + theta[k] + error
        keep = 1.0 - self.params.gain
        r = k - self.n_agents
        self._weight[i] *= keep
        self._ysum[i] *= keep
        self._weight[i, r] += 1.0
        self._ysum[i, r] += y
        self._stale = True
        self.version += 1
        self.samples[i] += 1
        self.last_error[i] = error
        return error

    def agent_record(self, i: int) -> tuple[np.ndarray, np.ndarray, int]:
        """Return agent ``i``'s samples: weight and weighted log-rate sum per region, count."""
        return self._weight[i].copy(), self._ysum[i].copy(), int(self.samples[i])

    def check_record(self, weight, ysum) -> tuple[np.ndarray, np.ndarray]:
        """Return an agent record's arrays as floats; ValueError if it does not fit."""
        weight = np.asarray(weight, dtype=float)
        ysum = np.asarray(ysum, dtype=float)
        shape = self._weight[0].shape
        if weight.shape != shape or ysum.shape != shape:
            raise ValueError(f'an agent record needs {shape[0]} regions, got {weight.shape}')
        if not (np.isfinite(weight).all() and np.isfinite(ysum).all() and (weight >= 0).all()):
            raise ValueError('an agent record must be finite, its weights >= 0')
        return weight, ysum

    def restore_agent(self, i: int, weight, ysum, samples: int) -> None:
        """Take agent ``i``'s samples from :meth:`agent_record` (a saved model); validated."""
        self._weight[i], self._ysum[i] = self.check_record(weight, ysum)
        self.samples[i] = int(samples)
        self._stale = True
        self.version += 1

    def segment_factor(self, a, b, points: int = 8) -> float:
        """Harmonic mean of the region factors along the segment ``a -> b``."""
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        log_s = self.log_s
        inv = [1.0 / math.exp(log_s[self.region(a + (b - a) * (k + 0.5) / points)])
               for k in range(points)]
        return 1.0 / (sum(inv) / points)

    def time_scale(self, agent_xy, task_xy, points: int = 8, agents=None) -> np.ndarray:
        """Per pair, true time over nominal time: ``1 / (f[i] * s(segment))``, ``(n, m)``.

        Vectorised (it runs on every decision's inputs); an agent whose position is not finite
        (not seen yet) gets its speed factor alone. ``agents``: the agent of each row of
        ``agent_xy`` (default: row ``i`` is agent ``i``).
        """
        inv_s = self.region_scale(agent_xy, task_xy, points)
        f = self.speed_factor[:len(inv_s)] if agents is None else self.speed_factor[agents]
        return inv_s / f[:, None]

    def region_scale(self, from_xy, to_xy, points: int = 8) -> np.ndarray:
        """Per segment, ``1 / s(segment)``: the region factors' share of the time scale.

        ``(len(from_xy), len(to_xy))``; a start point that is not finite gets 1.
        """
        a = np.asarray(from_xy, dtype=float).reshape(-1, 2)
        b = np.asarray(to_xy, dtype=float).reshape(-1, 2)
        seen = np.isfinite(a).all(-1)
        a = np.where(seen[:, None], a, 0.0)
        frac = (np.arange(points) + 0.5) / points
        g = self.params.grid
        (ox, oy), (ex, ey) = self.origin, self.extent

        def cells(start, end, low, per_unit):   # (len(a), len(b), points) index on one axis
            along = start[:, None, None] + (end[None, :, None] - start[:, None, None]) * frac
            if low:
                along = along - low
            return np.minimum(np.maximum((along * per_unit).astype(np.int64), 0), g - 1)

        # One flat gather per point (a third of the time of a 2-D one with np.clip).
        flat = cells(a[:, 0], b[:, 0], ox, g / ex) * g + cells(a[:, 1], b[:, 1], oy, g / ey)
        inv_s = np.exp(-self.log_s).reshape(-1).take(flat).mean(-1)   # 1 / harmonic mean
        inv_s[~seen] = 1.0
        return inv_s

    def corrected_costs(self, costs, agent_xy, task_xy) -> np.ndarray:
        """Return ``costs`` scaled from nominal distance to time-equivalent distance."""
        return np.asarray(costs, dtype=float) * self.time_scale(agent_xy, task_xy)

    def predicted_arrival(self, i: int, t: float, xy, goal) -> float:
        """Predicted time agent ``i`` at ``xy`` reaches ``goal`` (from ``t``), corrected."""
        dist = float(np.hypot(*(np.asarray(goal, dtype=float) - np.asarray(xy, dtype=float))))
        scale = 1.0 / (math.exp(self.log_f[i]) * self.segment_factor(xy, goal))
        return t + dist / self.speed * scale
