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
``y = log(rate / speed) = log f[i] + log s[r]``, and the correction is recursive least squares
with forgetting: each sample enters with weight 1 while the old ones decay by ``1 - gain`` (the
gain K of Fig. 2: about ``1 / gain`` samples are remembered, so the model follows a robot that
changes). Robust to outliers: a sample's error against the current model is clipped to
``+-clip`` before it enters, so one stopped robot or pose jump moves the fit by a bounded amount.
A ridge term ``region_prior`` pulls every region's factor to 1: a factor every region shares is
the agent's; a region's own factor is what several agents' samples in it agree on. Factors stay
in ``[1 / limit, limit]``.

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

    :ivar gain: forgetting per sample, in (0, 1): old samples decay by ``1 - gain``.
    :ivar region_prior: ridge weight pulling each region's log factor to 0 (samples' worth).
    :ivar clip: bound on one sample's log error (robustness to outliers).
    :ivar limit: factors stay in ``[1 / limit, limit]``.
    :ivar grid: regions per side of the world square.
    :ivar min_dt: shortest time (s) one sample spans, so odometry jitter does not count.
    """

    gain: float = 0.02
    region_prior: float = 2.0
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
    """

    def __init__(self, n_agents: int, world_size: float, speed: float,
                 params: ObserverParams = ObserverParams()):
        self.params = params
        self.n_agents = n_agents
        self.world_size = float(world_size)
        self.speed = float(speed)
        size = n_agents + params.grid * params.grid
        # Normal equations of the weighted fit over [log f..., log s...]; the ridge terms are
        # added when solving (1e-6 keeps an agent without samples at factor 1).
        self._gram = np.zeros((size, size))
        self._rhs = np.zeros(size)
        self._ridge = np.concatenate([np.full(n_agents, 1e-6),
                                      np.full(size - n_agents, params.region_prior)])
        self._theta = np.zeros(size)
        self._stale = False
        #: Counts the samples that changed the fit (a cache of derived values keys on it).
        self.version = 0
        self.samples = np.zeros(n_agents, dtype=np.int64)
        self.last_error = np.full(n_agents, math.nan)
        self._anchor = [None] * n_agents

    def _fit(self) -> np.ndarray:
        if self._stale:
            bound = math.log(self.params.limit)
            theta = np.linalg.solve(self._gram + np.diag(self._ridge), self._rhs)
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

    def region(self, xy) -> tuple:
        """Return the region indices ``(ix, iy)`` of the point ``xy`` (clamped to the world)."""
        g = self.params.grid
        cell = np.clip((np.asarray(xy, dtype=float) / self.world_size * g).astype(int), 0, g - 1)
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
        self._gram *= keep
        self._rhs *= keep
        for p in (i, k):
            self._rhs[p] += y
            for q in (i, k):
                self._gram[p, q] += 1.0
        self._stale = True
        self.version += 1
        self.samples[i] += 1
        self.last_error[i] = error
        return error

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
        per_unit = g / self.world_size

        def cells(start, end):   # (len(a), len(b), points) cell index along one axis
            along = start[:, None, None] + (end[None, :, None] - start[:, None, None]) * frac
            return np.minimum(np.maximum((along * per_unit).astype(np.int64), 0), g - 1)

        # One flat gather per point (a third of the time of a 2-D one with np.clip).
        flat = cells(a[:, 0], b[:, 0]) * g + cells(a[:, 1], b[:, 1])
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
