# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The task inputs a planner decision uses: a consistent snapshot, and costs kept live.

**Consistent snapshot.** The three task topics are separate messages; while a task is being
added they disagree on the task count for a moment, and a bad publisher may send a message of
the wrong size. :class:`SnapshotAssembler` keeps each topic's latest message per task count; the
snapshot a decision uses is the most recently completed task count for which all three topics
have a message. A message of a size no other topic agrees with never replaces the last good
snapshot.

**Live costs.** The task server recomputes costs at its ``cost_rate``; the planner also receives
every agent's odometry. Between two cost messages :func:`live_costs` advances the spatial term
by the planner's own odometry:
``J'[i, j] = max(J[i, j] + d(x_i(now), task_j) - d(x_i(at J), task_j), 0)``, where
``x_i(at J)`` is the position the planner had when ``J`` arrived. This is exact for the default
distance-only cost outside the completion radius (the move is divided by the task's priority,
as the cost model divides the cost), keeps ``inf`` (forbidden) and finished tasks (0) as they
are, and the next cost message replaces the estimate. So an odometry message can change the
reduced state a policy decides from.

**The operator.** A task is finished when it is done or cancelled
(:func:`~mission_common.operator_state.finished`): every policy sees it as done. The task
server's costs carry the operator's forbids (``inf``) and priorities; :func:`policy_inputs`
applies the operator's forbids to the live costs too, so a forbid is honoured from the moment
the planner's ``operator/state`` has it, whatever cost message is the latest.

Pure: numpy only, no rclpy.
"""

from dataclasses import dataclass
import math

import numpy as np

from mission_common.operator_state import finished
from mission_planner.policy.protocol import DecisionInputs, Scene

#: How many task counts per topic are remembered for the consistent snapshot.
KEEP_SIZES = 8
_TOPICS = ('poses', 'costs', 'status')


@dataclass(frozen=True)
class Snapshot:
    """A consistent set of task inputs: ``xy (m, 2)``, ``costs (n, m)``, ``status (m,)``."""

    xy: np.ndarray
    costs: np.ndarray
    status: np.ndarray
    #: agent positions when ``costs`` arrived (an agent's first odometry if it had none yet).
    ref_xy: np.ndarray
    #: ``(m,)`` bool, the task is finished: done or cancelled.
    done: np.ndarray = None

    def __post_init__(self):
        object.__setattr__(self, 'done', finished(self.status))

    @property
    def n_tasks(self) -> int:
        return len(self.status)


class SnapshotAssembler:
    """Assemble the consistent :class:`Snapshot` of the three task topics (module docstring).

    Every ``add_*`` returns whether the snapshot's task count changed (a first snapshot is a
    change): the planner then drops allocations and goals of tasks that no longer exist.

    :param n_agents: the rows every cost matrix must have.
    """

    def __init__(self, n_agents: int):
        self.n_agents = n_agents
        self._latest = {topic: {} for topic in _TOPICS}  # topic -> m -> (seq, value)
        self._seq = 0
        self._key = None
        #: The consistent task inputs, or None until all three topics agree once.
        self.snapshot = None

    def add_poses(self, xy) -> bool:
        """Task poses ``(m, 2)`` (validated by the caller)."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        return self._store('poses', len(xy), xy)

    def add_costs(self, costs, ref_xy) -> bool:
        """Cost matrix ``(n, m)`` in world units, computed with the agents at ``ref_xy (n, 2)``."""
        costs = np.asarray(costs, dtype=float)
        if costs.ndim != 2 or costs.shape[0] != self.n_agents:
            raise ValueError(f'cost matrix {costs.shape} for {self.n_agents} agents')
        return self._store('costs', costs.shape[1], (costs, np.array(ref_xy, dtype=float)))

    def add_status(self, status) -> bool:
        """Task status ``(m,)`` (0 open, 1 in progress, 2 done)."""
        status = np.asarray(status, dtype=np.int64).reshape(-1)
        return self._store('status', len(status), status)

    def adopt_first_position(self, i: int, xy) -> None:
        """Agent ``i`` is seen for the first time at ``xy``.

        Costs that arrived before its first odometry were computed where it then was: its first
        position becomes their reference.
        """
        for _, (_, ref_xy) in self._latest['costs'].values():
            if math.isnan(ref_xy[i, 0]):
                ref_xy[i] = xy

    def latest_counts(self) -> tuple:
        """Return the task count of each topic's latest message (poses, costs, status; or None)."""
        # Each topic's sizes are in arrival order (_store re-inserts): the last is the latest.
        return tuple(next(reversed(self._latest[t]), None) for t in _TOPICS)

    def forget_messages(self) -> None:
        """Forget every message so far, keeping the snapshot until a new one is complete.

        For a re-synchronisation (:mod:`mission_planner.node.graph_check`): what arrives next is
        assembled from scratch, so nothing a vanished publisher sent can complete a snapshot.
        """
        for sizes in self._latest.values():
            sizes.clear()

    def _store(self, topic: str, m: int, value) -> bool:
        self._seq += 1
        sizes = self._latest[topic]
        sizes.pop(m, None)
        sizes[m] = (self._seq, value)
        while len(sizes) > KEEP_SIZES:
            sizes.pop(next(iter(sizes)))
        return self._refresh()

    def _refresh(self) -> bool:
        latest = self._latest
        best = None
        for m in latest['status']:
            if m in latest['costs'] and m in latest['poses']:
                seq = max(latest[t][m][0] for t in _TOPICS)
                if best is None or seq > best[0]:
                    best = (seq, m)
        if best is None:
            return False
        m = best[1]
        key = tuple(latest[t][m][0] for t in _TOPICS)
        if key == self._key:
            return False
        previous = self.snapshot
        costs, ref_xy = latest['costs'][m][1]
        self.snapshot = Snapshot(latest['poses'][m][1], costs, latest['status'][m][1], ref_xy)
        self._key = key
        return previous is None or previous.n_tasks != m


def live_costs(snap: Snapshot, agent_xy, scale: float = 1.0, priority=None,
               paths=None) -> np.ndarray:
    """Return ``snap``'s costs advanced by the agents' moves since they arrived (module doc).

    :param agent_xy: ``(n, 2)`` the agents' positions now (nan = not seen yet: left as is).
    :param scale: multiplies the result (``1 / world_size`` for the policy).
    :param priority: optional ``(m,)`` task priorities (the move is divided by them).
    :param paths: the map's cost source (:class:`mission_common.path_costs.PathCosts`): the
        move is the change of path length (a pair with no path now costs ``inf``); None or off
        the map: of the straight line.
    """
    costs = snap.costs
    if not costs.size:
        return costs * scale
    if paths is not None and paths.on_map:
        return _live_path_costs(snap, np.asarray(agent_xy, dtype=float), scale, priority, paths)
    # Plain Python: a few agents x tasks, on every odometry message.
    hypot, isfinite = math.hypot, math.isfinite
    task_xy = snap.xy.tolist()
    done = snap.done.tolist()
    inv_p = [1.0] * len(done) if priority is None else [1.0 / p for p in np.asarray(
        priority, dtype=float).tolist()]
    out = costs.tolist()
    for i, ((x, y), (rx, ry)) in enumerate(zip(np.asarray(agent_xy).tolist(),
                                               snap.ref_xy.tolist())):
        if not (isfinite(x) and isfinite(rx)):
            continue
        row = out[i]
        for j, (tx, ty) in enumerate(task_xy):
            c = row[j]
            if done[j] or not isfinite(c):
                continue
            c += (hypot(x - tx, y - ty) - hypot(rx - tx, ry - ty)) * inv_p[j]
            row[j] = c if c > 0.0 else 0.0
    if scale != 1.0:
        out = [[c * scale for c in row] for row in out]
    return np.array(out)


def _live_path_costs(snap, agent_xy, scale, priority, paths) -> np.ndarray:
    """:func:`live_costs` on a map: the snapshot's costs plus the change of path length."""
    seen = np.isfinite(agent_xy).all(-1) & np.isfinite(snap.ref_xy).all(-1)
    costs = np.array(snap.costs, dtype=float)
    if seen.any():
        now = paths.lengths(agent_xy[seen], snap.xy)
        then = paths.lengths(snap.ref_xy[seen], snap.xy)
        inv_p = 1.0 if priority is None else 1.0 / np.asarray(priority, dtype=float)
        rows = costs[seen]
        with np.errstate(invalid='ignore'):
            moved = np.where(np.isfinite(then), (now - then) * inv_p, 0.0)
        live = np.where(np.isfinite(rows), np.maximum(rows + moved, 0.0), rows)
        live = np.where(np.isinf(now) & ~snap.done, np.inf, live)
        costs[seen] = np.where(snap.done, rows, live)
    return costs * scale


def decision_scene(snap: Snapshot, agent_xy, step: float, radius: float,
                   paths=None) -> Scene:
    """Return the :class:`Scene` of a decision, in world units (an unseen agent at its task 0).

    On a map (``paths``) the legs are the cost source's lengths.
    """
    xy = np.array(agent_xy, dtype=float)
    unseen = ~np.isfinite(xy).all(-1)
    if unseen.any():
        xy[unseen] = snap.xy[0] if snap.n_tasks else 0.0
    radii = np.full(snap.n_tasks, float(radius))
    if paths is None or not paths.on_map:
        return Scene(xy, snap.xy, float(step), radii)
    return Scene(xy, snap.xy, float(step), radii, start_length=paths.lengths(xy, snap.xy),
                 between_length=paths.legs(snap.xy))


def policy_inputs(snap: Snapshot, alloc, agent_xy, available, world_size: float, *,
                  forbidden=(), priority=None, scene=None, paths=None) -> DecisionInputs:
    """Build the inputs of a decision from the snapshot, the allocation and the odometry.

    :param forbidden: the operator's forbidden ``(agent, task)`` pairs: their cost is ``inf``.
    :param priority: optional ``(m,)`` task priorities (:func:`live_costs`).
    """
    # Plain Python on a few agents: this runs in the callback of the input that decides.
    done_l, ok = snap.done.tolist(), available.tolist()
    masked = np.array([j if j >= 0 and ok[i] and not done_l[j] else -1
                       for i, j in enumerate(alloc.tolist())], dtype=np.int64)
    costs = live_costs(snap, agent_xy, scale=1.0 / world_size, priority=priority, paths=paths)
    m = snap.n_tasks
    for i, j in forbidden:
        if i < len(ok) and j < m and not done_l[j]:
            costs[i, j] = math.inf
            if masked[i] == j:
                masked[i] = -1
    return DecisionInputs(masked, costs, snap.done, available, scene)
