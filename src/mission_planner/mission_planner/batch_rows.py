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


def paper_pair_costs(sim):
    """Return paper_costs' distances pair-major ``(n m, B)``, +inf for done tasks, and done.

    The order encoder's trainer path: the same values for the open tasks; a done task's x is
    taken as +inf, so ``(x - inf)^2`` and the distance are +inf. ``done`` is the ``(m, B)``
    flags.
    """
    n, coords, done = sim.n, sim._coords, sim._done
    # 0.0 or +inf by the bits (an integer product: np.where is several times slower).
    task_x = done.astype(np.int64)
    task_x *= np.int64(0x7FF0000000000000)
    task_x = task_x.view(float)
    task_x += coords[0, n:]
    dist = np.empty((n, sim.m, coords.shape[-1]))
    dy = np.empty(dist.shape[1:])
    for i in range(n):
        dx = dist[i]
        np.subtract(coords[0, i], task_x, out=dx)
        dx *= dx
        np.subtract(coords[1, i], coords[1, n:], out=dy)
        dy *= dy
        dx += dy
    np.sqrt(dist, out=dist)
    if sim.world_size != 1.0:
        dist /= sim.world_size
    return dist.reshape(n * sim.m, -1), done


def paper_step(sim, action):
    """Apply :func:`~.simulator.decision_step` at radius 0, no dwell, no windows.

    The same arithmetic, row-wise. Returns ``(terminal, completed)`` per env.
    """
    b, n, m = sim.num_envs, sim.n, sim.m
    step = sim.step_len
    act = np.ascontiguousarray(action.T)                  # (n, B)
    # Each agent's task as a flat index into the (m, B) rows.
    flat_task = np.maximum(act, 0)
    np.minimum(flat_task, m - 1, out=flat_task)
    flat_task *= b
    flat_task += sim._env
    flat_task = flat_task.reshape(-1)
    done_flat = sim._done.reshape(-1)
    allocated = act.reshape(-1) >= 0
    # Gathers with mode='clip' (the indices are valid; numpy's default mode is slower).
    allocated &= ~done_flat.take(flat_task, mode='clip')
    gx = sim._coords[0, n:].reshape(-1).take(flat_task, mode='clip')
    gy = sim._coords[1, n:].reshape(-1).take(flat_task, mode='clip')
    x, y = sim._coords[0, :n].reshape(-1), sim._coords[1, :n].reshape(-1)   # views
    # motion.move_agents: a heading drawn for every agent, step_toward or wander.
    # uniform(0, 2 pi) is 0 + 2 pi u per draw: the same values as random() * 2 pi, faster.
    # (Only the wanderers' draws are scaled: the same product per value.)
    heading = sim.rng.random((b, n))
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
        world = sim.world_size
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
