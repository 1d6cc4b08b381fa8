# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Agent motion model: straight-line goal following and random wandering.

The same functions drive the simulated ROS agents (small ``step`` at the odometry rate) and the
trainer's simulator (one ``step`` per decision). All broadcast over leading batch dimensions.
"""

import numpy as np


def step_toward(xy: np.ndarray, goal: np.ndarray, step) -> np.ndarray:
    """Move ``min(step, distance)`` straight toward ``goal``, so the goal is reached exactly."""
    diff = goal - xy
    # Component-wise square sum: the arithmetic of a sum over the last axis, without a reduce.
    dist = np.sqrt(diff[..., 0:1] * diff[..., 0:1] + diff[..., 1:2] * diff[..., 1:2])
    step = np.asarray(step, dtype=float)[..., None]
    scale = np.where(dist > step, step / np.where(dist > 0, dist, 1.0), 1.0)
    return xy + diff * scale


def wander(xy: np.ndarray, step, rng: np.random.Generator, world_size: float,
           heading=None) -> np.ndarray:
    """Move ``step`` along a random (or given) heading, clipped to ``[0, world_size]^2``."""
    if heading is None:
        heading = rng.uniform(0.0, 2.0 * np.pi, size=xy.shape[:-1])
    step = np.asarray(step, dtype=float)
    delta = np.stack([np.cos(heading), np.sin(heading)], axis=-1) * step[..., None]
    return np.clip(xy + delta, 0.0, world_size)


def move_agents(xy, goals, allocated, step, rng: np.random.Generator, world_size: float,
                heading=None):
    """One decision step of the paper's dynamics for every agent.

    A wander heading is drawn for every agent, allocated or not, so the random stream advances by
    the same amount whatever the allocation: two policies run from one seed see the same
    headings (paired evaluation).

    :param xy: ``(..., n, 2)`` positions; :param goals: ``(..., n, 2)`` goal of each agent (ignored
        where not allocated); :param allocated: ``(..., n)`` bool; :param step: scalar or
        ``(..., n)`` step length; :param heading: optional ``(..., n)`` wander headings to use
        instead of drawing them from ``rng`` (a batch replaying per-episode streams).
    """
    step = np.broadcast_to(np.asarray(step, dtype=float), xy.shape[:-1])
    return np.where(allocated[..., None], step_toward(xy, goals, step),
                    wander(xy, step, rng, world_size, heading=heading))
