# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Cost model of the paper's Eq. 1-2: ``J[n][m] = j_nm(coupling) + j_m(spatial, temporal)``.

Every function broadcasts over leading batch dimensions, so the batched trainer, the one-episode
simulator and the task server node all compute costs with this one piece of code.
"""

from dataclasses import dataclass
import math

import numpy as np

from mission_common.mission import Mission, TaskArrays


@dataclass(frozen=True)
class CostWeights:
    """Weights of the cost terms; the defaults give the paper's distance-only cost.

    :ivar spatial: cost per world unit of distance beyond the task radius.
    :ivar wait: cost per second until the task's time window opens.
    :ivar lateness: cost per second past the task's deadline (``window_close``).
    :ivar dwell: cost per second of dwell still to do.
    """

    spatial: float = 1.0
    wait: float = 0.0
    lateness: float = 0.0
    dwell: float = 0.0

    def __post_init__(self):
        for name in ('spatial', 'wait', 'lateness', 'dwell'):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0:
                raise ValueError(f'cost weight {name} must be finite and >= 0, got {value}')


DISTANCE_ONLY = CostWeights()
#: The largest cost of an allowed pair. Finite but absurd inputs (a pose of 1e300, a weight or
#: penalty of 1e300, a priority of 1e-300) saturate here instead of overflowing to ``inf``,
#: which means forbidden; two of them still fit a float32 (``tasks/costs``).
MAX_COST = 1e30


def coupling_costs(mission: Mission) -> np.ndarray:
    """Return the agent-task term j_nm, ``(n, m)``; ``inf`` where the pair is forbidden."""
    out = np.zeros((len(mission.agents), len(mission.tasks)))
    for j, task in enumerate(mission.tasks):
        c = task.coupling
        penalties = dict(c.penalties)
        for i, agent in enumerate(mission.agents):
            if agent.name in c.forbidden or (
                    c.required_capability and c.required_capability not in agent.capabilities):
                out[i, j] = math.inf
                continue
            cost = penalties.get(agent.name, 0.0)
            if c.preferred and agent.name not in c.preferred:
                cost += c.preference_cost   # Python floats: an overflow is inf, no warning
            out[i, j] = min(cost, MAX_COST)
    return out


def distances(agent_xy: np.ndarray, task_xy: np.ndarray) -> np.ndarray:
    """Euclidean distances ``(..., n, m)`` from agents ``(..., n, 2)`` to tasks ``(..., m, 2)``."""
    # Component-wise: the same arithmetic as a dot product over the last axis, several times
    # faster than einsum on the small trailing dimensions of a batch.
    dx = agent_xy[..., :, None, 0] - task_xy[..., None, :, 0]
    dy = agent_xy[..., :, None, 1] - task_xy[..., None, :, 1]
    dx *= dx
    dy *= dy
    dx += dy
    return np.sqrt(dx, out=dx)


def cost_matrix(agent_xy: np.ndarray, tasks: TaskArrays, done: np.ndarray, *, t=0.0,
                dwell_done=None, coupling=None, weights: CostWeights = DISTANCE_ONLY,
                task_xy=None, lengths=None) -> np.ndarray:
    """Cost of every agent-task pair, ``(..., n, m)``, >= 0, exactly 0 for done tasks.

    :param agent_xy: agent positions ``(..., n, 2)``.
    :param tasks: the static task attributes (``tasks.xy`` is overridden by ``task_xy``, which
        the batched simulator uses for per-episode task positions ``(..., m, 2)``).
    :param done: ``(..., m)`` bool.
    :param t: mission time in seconds, scalar or ``(...)``.
    :param dwell_done: seconds of dwell accumulated per task ``(..., m)``.
    :param coupling: j_nm ``(n, m)`` from :func:`coupling_costs`, or None for no coupling.
    :param lengths: the travel lengths ``(..., n, m)`` of a map's cost source
        (:meth:`mission_common.path_costs.PathCosts.lengths`, ``inf``: no path) instead of the
        straight lines; an unreachable pair costs ``inf`` like a forbidden one.
    :returns: ``inf`` only where ``coupling`` forbids the pair or ``lengths`` has no path; any
        other cost is at most ``2 * MAX_COST``, whatever finite inputs it comes from, and no
        overflow warning is given.
    """
    xy = tasks.xy if task_xy is None else task_xy
    # Nothing may overflow to inf (forbidden) or warn: see MAX_COST. Every array below is new,
    # so saturating in place is safe.
    with np.errstate(over='ignore'):
        spatial = distances(agent_xy, xy) if lengths is None else np.array(lengths, float)
        unreachable = None if lengths is None else np.isinf(spatial)
        if unreachable is not None:
            spatial[unreachable] = 0.0
        # The skipped operations (subtracting a zero radius, scaling by 1) would not change a
        # bit. (Array methods: np.any costs several microseconds more per call.)
        if tasks.radius.any():
            spatial = np.maximum(spatial - tasks.radius[..., None, :], 0.0)
        cost = spatial if weights.spatial == 1.0 else weights.spatial * spatial
        if weights.wait or weights.lateness or weights.dwell:
            t = np.asarray(t, dtype=float)[..., None]
            temporal = (weights.wait * np.maximum(tasks.window_open - t, 0.0)
                        + weights.lateness * np.maximum(
                            np.where(np.isinf(tasks.window_close), 0.0,
                                     t - tasks.window_close), 0.0))
            if dwell_done is not None:
                temporal = temporal + weights.dwell * np.maximum(tasks.dwell - dwell_done, 0.0)
            else:
                temporal = temporal + weights.dwell * tasks.dwell
            cost = cost + temporal[..., None, :]
        if (tasks.priority != 1.0).any():
            cost = cost / tasks.priority[..., None, :]
        # A write pass costs a batch several times a reduction; on a few entries the ufunc wins.
        if cost.size <= 64 or not cost.max() <= MAX_COST:
            np.minimum(cost, MAX_COST, out=cost)
    if coupling is not None:
        cost = cost + coupling   # both <= MAX_COST unless forbidden (inf): no overflow
    if unreachable is not None and unreachable.any():
        cost = np.where(unreachable, np.inf, cost)
    return np.where(np.asarray(done, dtype=bool)[..., None, :], 0.0, cost)
