# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""BatchSim's paper setting, row-wise over the batch (:class:`~.simulator.BatchSim` calls these).

decision_step and cost_matrix broadcast over tiny trailing axes (agents, tasks, x/y), where
numpy's per-inner-loop overhead dominates; at radius 0, no dwell, no time windows and
distance-only costs the same element-wise arithmetic runs on whole rows over the batch instead
(tests check both paths equal bit for bit, random stream included). ``sim`` is the
:class:`~.simulator.BatchSim`, whose state is stored env-minor.
"""

import numpy as np


def paper_costs(sim, which=None):
    """Return cost_matrix's distances (0 for done tasks), computed pair-major.

    Returned as the ``(B, n, m)`` view of an ``(n, m, B)`` array: the batch encoders work
    pair-major too, so they need no transposed copy.
    """
    n, coords, done = sim.n, sim._coords, sim._done
    if which is not None:
        which = np.asarray(which)
        which = np.flatnonzero(which) if which.dtype == bool else which
        coords, done = coords.take(which, 2), done.take(which, 1)
    # One agent at a time against the task rows (broadcasting over the short agent and
    # task axes together is several times slower), into one (n, m, B) array.
    dist = np.empty((n, sim.m, coords.shape[-1]))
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
    return cost if sim.world_size == 1.0 else cost / sim.world_size


def paper_step(sim, action):
    """Apply :func:`~.simulator.decision_step` at radius 0, no dwell, no windows.

    The same arithmetic, row-wise. Returns ``(terminal, completed)`` per env.
    """
    b, n, m = sim.num_envs, sim.n, sim.m
    step = sim.step_len
    act = np.ascontiguousarray(action.T)                  # (n, B)
    # Each agent's task as a flat index into the (m, B) rows.
    flat_task = np.minimum(np.maximum(act, 0), m - 1)
    flat_task *= b
    flat_task += sim._env
    flat_task = flat_task.reshape(-1)
    done_flat = sim._done.reshape(-1)
    allocated = act.reshape(-1) >= 0
    allocated &= ~done_flat.take(flat_task)
    gx = sim._coords[0, n:].reshape(-1).take(flat_task)
    gy = sim._coords[1, n:].reshape(-1).take(flat_task)
    x, y = sim._coords[0, :n].reshape(-1), sim._coords[1, :n].reshape(-1)   # views
    # motion.move_agents: a heading drawn for every agent, step_toward or wander.
    # uniform(0, 2 pi) is 0 + 2 pi u per draw: the same values as random() * 2 pi, faster.
    heading = sim.rng.random((b, n))
    heading *= 2.0 * np.pi
    # cos and sin (the costly part) only for the wandering agents (numpy's cos and sin
    # give each value the same bits wherever it sits in an array: tested).
    wandering = np.flatnonzero(~allocated)
    if wandering.size:
        # Wanderer (agent i, env e) has the heading drawn at (e, i).
        agent, env = np.divmod(wandering, b)
        env *= n
        env += agent
        head = heading.reshape(-1).take(env)
        world = sim.world_size
        # np.clip's bounds as minimum(maximum()): the same values, less overhead.
        wander_x = np.minimum(np.maximum(x[wandering] + np.cos(head) * step, 0.0), world)
        wander_y = np.minimum(np.maximum(y[wandering] + np.sin(head) * step, 0.0), world)
    dx, dy = gx - x, gy - y
    dist = np.sqrt(dx * dx + dy * dy)
    # step_toward's where(dist > step, step / dist, 1): step / dist rounds to <= 1 exactly
    # when dist > step, and fmin maps the rest (>= 1, inf or nan at dist 0) to 1.
    with np.errstate(divide='ignore', invalid='ignore'):
        scale = np.fmin(step / dist, 1.0)
    dx *= scale
    dy *= scale
    x += dx             # in place: x + dx * scale, the same sum as (dx * scale) + x
    y += dy
    if wandering.size:
        x[wandering] = wander_x
        y[wandering] = wander_y
    # progress.update_progress: an allocated agent on its open task does it at once.
    ex, ey = x - gx, y - gy
    ex *= ex
    ey *= ey
    ex += ey
    np.sqrt(ex, out=ex)
    at_task = ex <= 0.0 + 1e-9
    at_task &= allocated
    # Tasks reached this step (they were open), per task and agent: row ops on each agent's
    # task where it arrived (-1 elsewhere), no scatter of repeated indices.
    task8 = act.astype(np.int8)
    arrived = task8 + np.int8(1)
    arrived *= at_task.reshape(n, b)
    arrived -= np.int8(1)
    terminal = np.ones(b, dtype=bool)
    completed = np.zeros(b, dtype=np.int8)
    for j in range(m):
        reached = arrived[0] == j
        for i in range(1, n):
            reached |= arrived[i] == j
        sim._done[j] |= reached
        completed += reached.view(np.int8)
        terminal &= sim._done[j]
    # An allocated agent keeps its task unless an agent arrived at it (it was open).
    keep = allocated.reshape(n, b)
    for i in range(n):
        for k in range(n):
            keep[i] &= arrived[k] != task8[i]
    # The allocation kept, -1 otherwise: a product (np.where over integers is slower).
    alloc = act + 1
    alloc *= keep
    alloc -= 1
    sim._alloc = alloc
    sim.t += sim.dt
    return terminal, completed.astype(np.int64)
