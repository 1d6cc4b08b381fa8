# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Path lengths on an occupancy grid: the cost source of every policy and route leg on a map.

:class:`PlanningGrid` is the map at a planning resolution (a block of map cells is blocked when
any of its cells is), inflated by the robot radius (Euclidean distance transform), as an
8-connected graph whose diagonal moves never cut a blocked corner. :class:`PathCosts` keeps one
distance field per task (Dijkstra from the task over the free cells, scipy's csgraph), so an
agent's cost to a task, or a leg between two tasks, is one lookup; a pair with no path costs
``inf``. With ``path_costs`` False the lengths are straight lines, the unreachable pairs still
``inf``. Without a map (:meth:`PathCosts.open_world`) every length is the straight line.

Pure: numpy and scipy.
"""

import math

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, dijkstra

from mission_common.costs import distances
from mission_common.maps import BLOCKING, GridMap

#: The automatic planning resolution keeps the planning grid at most this many cells.
AUTO_MAX_CELLS = 90_000
#: A pose in a blocked planning cell starts from the nearest free cell this many cells away at
#: most (beyond the robot radius): a robot that grazes the inflation is not stuck.
SNAP_CELLS = 2.0
_SQRT2 = math.sqrt(2.0)


def planning_factor(grid: GridMap, planning_resolution: float = 0.0) -> int:
    """Map cells per planning cell side: from ``planning_resolution`` (0: automatic)."""
    if planning_resolution > 0:
        return max(1, int(round(planning_resolution / grid.resolution)))
    return max(1, math.ceil(math.sqrt(grid.width * grid.height / AUTO_MAX_CELLS)))


class PlanningGrid:
    """The map as the planner drives it: coarse, inflated, a graph of free cells.

    :ivar free: ``(rows, cols)`` bool, a robot's centre may be in the cell.
    :ivar resolution: metres per planning cell; :ivar origin: ``(x, y)`` of cell (0, 0)'s corner.
    :ivar component: ``(rows * cols,)`` int, the connected component of each free cell (-1:
        blocked).
    """

    def __init__(self, grid: GridMap, robot_radius: float = 0.0,
                 planning_resolution: float = 0.0):
        if not (math.isfinite(robot_radius) and robot_radius >= 0):
            raise ValueError(f'robot_radius must be finite and >= 0, got {robot_radius}')
        factor = planning_factor(grid, planning_resolution)
        self.map = grid
        self.factor = factor
        self.resolution = grid.resolution * factor
        self.origin = np.array([grid.origin_x, grid.origin_y])
        self.robot_radius = float(robot_radius)
        blocked = grid.blocked()
        rows, cols = -(-grid.height // factor), -(-grid.width // factor)
        if factor > 1:
            padded = np.ones((rows * factor, cols * factor), dtype=bool)
            padded[:grid.height, :grid.width] = blocked
            blocked = padded.reshape(rows, factor, cols, factor).any(axis=(1, 3))
        clearance = ndimage.distance_transform_edt(~blocked, sampling=self.resolution)
        self.free = clearance > robot_radius
        self.shape = self.free.shape
        self.graph = _grid_graph(self.free, self.resolution)
        _, labels = connected_components(self.graph, directed=False)
        self.component = np.where(self.free.ravel(), labels, -1)
        # Nearest free cell of every cell, for poses that start in a blocked one.
        gap, nearest = ndimage.distance_transform_edt(~self.free, return_indices=True)
        self._nearest = np.ravel_multi_index(nearest, self.shape)
        self._gap = gap * self.resolution
        self.snap_reach = self.robot_radius + SNAP_CELLS * self.resolution

    @property
    def n_cells(self) -> int:
        return int(self.free.size)

    def cells_of(self, xy) -> np.ndarray:
        """Return the planning cell (flat index) of each position ``(..., 2)``; -1 outside."""
        xy = np.asarray(xy, dtype=float)
        with np.errstate(invalid='ignore'):
            rc = np.floor((xy[..., ::-1] - self.origin[::-1]) / self.resolution)
        inside = np.isfinite(rc).all(-1) & (rc >= 0).all(-1) & (rc[..., 0] < self.shape[0]) \
            & (rc[..., 1] < self.shape[1])
        rc = np.where(inside[..., None], rc, 0).astype(np.int64)
        flat = rc[..., 0] * self.shape[1] + rc[..., 1]
        return np.where(inside, flat, -1)

    def snap(self, xy, reach: float | None = None) -> np.ndarray:
        """Return the free cell each position ``(..., 2)`` plans from; -1 for none.

        A position in a free cell plans from it; one in a blocked cell from the nearest free
        cell within ``reach`` (default :attr:`snap_reach`); one outside the grid from none.
        """
        reach = self.snap_reach if reach is None else reach
        cells = self.cells_of(xy)
        safe = np.maximum(cells, 0)
        ok = (cells >= 0) & (self._gap.ravel()[safe] <= reach)
        return np.where(ok, self._nearest.ravel()[safe], -1)

    def centres(self, cells) -> np.ndarray:
        """Return the world ``(x, y)`` of the centre of each flat cell index."""
        r, c = np.divmod(np.asarray(cells, dtype=np.int64), self.shape[1])
        return np.stack([self.origin[0] + (c + 0.5) * self.resolution,
                         self.origin[1] + (r + 0.5) * self.resolution], axis=-1)

    def blocked_at(self, x: float, y: float) -> str:
        """Return why a pose cannot hold a task (its map cell occupied or unknown), or ``''``."""
        cell = self.map.cell_of(x, y)
        if cell is None:
            return f'({x:.6g}, {y:.6g}) is outside the map'
        value = int(self.map.data[cell])
        if value < 0 or value >= BLOCKING:
            what = 'unknown' if value < 0 else f'occupied ({value})'
            return f'({x:.6g}, {y:.6g}) is in map cell (row {cell[0]}, col {cell[1]}), {what}'
        return ''

    def map_blocked(self, xy) -> np.ndarray:
        """``(...)`` bool: each position ``(..., 2)`` is in an occupied or unknown map cell."""
        xy = np.asarray(xy, dtype=float)
        res, m = self.map.resolution, self.map
        with np.errstate(invalid='ignore'):
            col = np.floor((xy[..., 0] - m.origin_x) / res)
            row = np.floor((xy[..., 1] - m.origin_y) / res)
        inside = (col >= 0) & (col < m.width) & (row >= 0) & (row < m.height)
        r = np.where(inside, row, 0).astype(np.int64)
        c = np.where(inside, col, 0).astype(np.int64)
        value = m.data[r, c]
        return inside & ((value < 0) | (value >= BLOCKING))

    def line_free(self, a, b) -> bool:
        """Tell whether the straight segment ``a`` -> ``b`` stays in free planning cells."""
        a, b = np.asarray(a, float), np.asarray(b, float)
        n = max(2, int(math.ceil(float(np.hypot(*(b - a))) / (0.25 * self.resolution))) + 1)
        points = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
        cells = self.cells_of(points)
        return bool((cells >= 0).all() and self.free.ravel()[cells].all())


def _grid_graph(free: np.ndarray, resolution: float):
    """Build the 8-connected graph of the free cells (both directions), weights in metres.

    A diagonal move needs both cells beside it free, so a path never squeezes between two
    blocked cells that touch at a corner.
    """
    rows, cols = free.shape
    index = np.arange(rows * cols).reshape(rows, cols)
    heads, tails, weights = [], [], []

    def edges(a, b, mask, length):
        heads.append(a[mask])
        tails.append(b[mask])
        weights.append(np.full(int(mask.sum()), length))

    edges(index[:, :-1], index[:, 1:], free[:, :-1] & free[:, 1:], resolution)
    edges(index[:-1, :], index[1:, :], free[:-1, :] & free[1:, :], resolution)
    square = free[:-1, :-1] & free[1:, 1:] & free[:-1, 1:] & free[1:, :-1]
    edges(index[:-1, :-1], index[1:, 1:], square, resolution * _SQRT2)
    edges(index[:-1, 1:], index[1:, :-1], square, resolution * _SQRT2)
    n = rows * cols
    heads, tails = np.concatenate(heads), np.concatenate(tails)
    weights = np.concatenate(weights)
    # Both directions stored: a directed search does not symmetrise the graph on every call.
    return coo_matrix((np.concatenate([weights, weights]),
                       (np.concatenate([heads, tails]), np.concatenate([tails, heads]))),
                      shape=(n, n)).tocsr()


def _key(x: float, y: float) -> tuple:
    return round(float(x), 6), round(float(y), 6)


class PathCosts:
    """Distances agent -> task and task -> task, on a map or straight, with one field per task.

    :param grid: the planning grid, or None for the open world (straight lines, all reachable).
    :param path_costs: False: straight lines on the same map, unreachable pairs still ``inf``.
    """

    def __init__(self, grid: PlanningGrid | None, *, path_costs: bool = True):
        self.grid = grid
        self.path_costs = bool(path_costs)
        self._fields: dict = {}
        self._parents: dict = {}
        self._cells: dict = {}

    @classmethod
    def open_world(cls) -> 'PathCosts':
        return cls(None)

    @property
    def on_map(self) -> bool:
        return self.grid is not None

    @property
    def cached_tasks(self) -> int:
        return len(self._fields)

    def forget(self, keep_xy=()) -> None:
        """Drop the fields of every task but those at ``keep_xy`` (a task cancelled or moved)."""
        keep = {_key(x, y) for x, y in np.asarray(keep_xy, float).reshape(-1, 2)}
        for store in (self._fields, self._parents, self._cells):
            for key in [k for k in store if k not in keep]:
                del store[key]

    def task_cells(self, task_xy) -> np.ndarray:
        """Return the planning cell each task is reached at (-1: none).

        A task in an occupied or unknown map cell has none; one the inflation covers is reached
        from the nearest free planning cell a robot can stop at.
        """
        task_xy = np.asarray(task_xy, float).reshape(-1, 2)
        cells = self.grid.snap(task_xy)
        return np.where(self.grid.map_blocked(task_xy), -1, cells)

    def prepare(self, task_xy) -> None:
        """Compute the fields of the tasks at ``task_xy`` not cached yet, in one search."""
        if self.grid is not None and self.path_costs:
            self._search(task_xy)

    def _search(self, task_xy) -> None:
        task_xy = np.asarray(task_xy, float).reshape(-1, 2)
        new = {}
        for xy in task_xy:
            key = _key(*xy)
            if key not in self._fields and key not in new:
                new[key] = xy
        if not new:
            return
        keys = list(new)
        cells = self.task_cells(np.array([new[k] for k in keys]))
        reachable = cells >= 0
        if reachable.any():
            found, parents = dijkstra(self.grid.graph, directed=True,
                                      indices=cells[reachable], return_predecessors=True)
            offsets = np.hypot(*(np.array([new[k] for k in keys])[reachable]
                                 - self.grid.centres(cells[reachable])).T)
        row = 0
        for key, cell, ok in zip(keys, cells, reachable):
            self._cells[key] = int(cell)
            if ok:
                self._fields[key] = (found[row] + offsets[row]).astype(np.float32)
                self._parents[key] = parents[row].astype(np.int32)
                row += 1
            else:
                self._fields[key] = None
                self._parents[key] = None

    def _field(self, x, y):
        key = _key(x, y)
        if key not in self._fields:
            self.prepare([[x, y]])
        return self._fields[key]

    def reachable(self, from_xy, task_xy) -> np.ndarray:
        """``(n, m)`` bool: a path leads from each point ``(n, 2)`` to each task ``(m, 2)``."""
        from_xy = np.asarray(from_xy, float).reshape(-1, 2)
        task_xy = np.asarray(task_xy, float).reshape(-1, 2)
        if self.grid is None:
            return np.ones((len(from_xy), len(task_xy)), dtype=bool)
        src = self.grid.snap(from_xy)
        dst = self.task_cells(task_xy)
        comp = self.grid.component
        a = np.where(src >= 0, comp[np.maximum(src, 0)], -2)
        b = np.where(dst >= 0, comp[np.maximum(dst, 0)], -3)
        return a[:, None] == b[None, :]

    def lengths(self, from_xy, task_xy) -> np.ndarray:
        """``(n, m)`` path lengths from points ``(n, 2)`` to tasks ``(m, 2)``; ``inf``: no path.

        Never shorter than the straight line; a point in the task's own planning cell is the
        straight line away.
        """
        from_xy = np.asarray(from_xy, float).reshape(-1, 2)
        task_xy = np.asarray(task_xy, float).reshape(-1, 2)
        straight = distances(from_xy, task_xy)
        if self.grid is None:
            return straight
        if not self.path_costs:
            return np.where(self.reachable(from_xy, task_xy), straight, np.inf)
        self.prepare(task_xy)
        src = self.grid.snap(from_xy)
        offset = np.where(src >= 0, np.hypot(*(from_xy - self.grid.centres(
            np.maximum(src, 0))).T), np.inf)
        out = np.full(straight.shape, np.inf)
        for j, (x, y) in enumerate(task_xy):
            field = self._field(x, y)
            if field is None:
                continue
            via = field[np.maximum(src, 0)] + offset
            same = src == self._cells[_key(x, y)]
            out[:, j] = np.where(src >= 0, np.where(same, straight[:, j], via), np.inf)
        return np.maximum(out, straight)

    def legs(self, task_xy) -> np.ndarray:
        """``(m, m)`` path lengths between tasks (symmetric, 0 on the diagonal, ``inf``: none)."""
        task_xy = np.asarray(task_xy, float).reshape(-1, 2)
        between = self.lengths(task_xy, task_xy)
        between = np.minimum(between, between.T)
        np.fill_diagonal(between, 0.0)
        return between

    def route(self, from_xy, task_xy) -> np.ndarray | None:
        """Return the waypoints ``(k, 2)`` a robot drives from ``from_xy`` to the task.

        The grid's shortest path, shortened where a straight segment stays in free cells
        (string pulling), ending at the task; None when there is no path. Without a map, or
        with line of sight, the one segment.
        """
        goal = np.asarray(task_xy, float).reshape(2)
        start = np.asarray(from_xy, float).reshape(2)
        if self.grid is None:
            return goal[None, :]
        if self.grid.line_free(start, goal):
            return goal[None, :]
        key = _key(*goal)
        if key not in self._parents:
            # Straight-line costs still drive robots on paths: the field is made on demand.
            self._search(goal[None, :])
        parents = self._parents.get(key)
        cell = int(self.grid.snap(start[None, :])[0])
        if parents is None or cell < 0 or (parents[cell] < 0 and cell != self._cells[key]):
            return None
        chain = [cell]
        while parents[chain[-1]] >= 0:
            chain.append(int(parents[chain[-1]]))
        points = np.vstack([start, self.grid.centres(chain), goal])
        return _pull_string(self.grid, points)[1:]


def _pull_string(grid: PlanningGrid, points: np.ndarray) -> np.ndarray:
    """Drop the waypoints a straight free segment can skip (greedy, one pass from the start)."""
    last = len(points) - 1
    kept, anchor = [0], 0
    for j in range(1, last):
        if not grid.line_free(points[anchor], points[j + 1]):
            kept.append(j)
            anchor = j
    kept.append(last)
    return points[kept]


def advance(waypoints: np.ndarray, xy, step: float) -> tuple[np.ndarray, np.ndarray]:
    """Move ``step`` along ``waypoints`` from ``xy``; return the new position and what is left.

    The last waypoint is reached exactly when the remaining length is at most ``step``.
    """
    pos = np.asarray(xy, float).reshape(2)
    left = float(step)
    points = np.asarray(waypoints, float).reshape(-1, 2)
    k = 0
    while k < len(points):
        gap = float(np.hypot(*(points[k] - pos)))
        if gap > left:
            pos = pos + (points[k] - pos) * (left / gap)
            return pos, points[k:]
        pos = points[k].copy()
        left -= gap
        k += 1
    return pos, points[len(points):]
