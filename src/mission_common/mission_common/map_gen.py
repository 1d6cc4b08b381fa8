# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Maps to test and benchmark on: the shipped warehouse, office and cave, a seeded family.

Each builder draws walls into a free grid and returns a :class:`~mission_common.maps.GridMap`;
the randomised ones take a ``numpy.random.Generator``. Pure: numpy and scipy.
"""

import numpy as np
from scipy import ndimage

from mission_common.maps import FREE, GridMap, OCCUPIED
from mission_common.path_costs import PlanningGrid


class _Canvas:
    """A grid in metres: fill rectangles, draw the border."""

    def __init__(self, width_m, height_m, resolution, origin=(0.0, 0.0)):
        self.resolution = resolution
        self.origin = origin
        self.cells = np.full((round(height_m / resolution), round(width_m / resolution)), FREE,
                             dtype=np.int8)

    def box(self, x0, y0, x1, y1, value=OCCUPIED):
        """Fill ``[x0, x1] x [y0, y1]`` (world metres)."""
        r = self.resolution
        ox, oy = self.origin
        c0, c1 = int(round((x0 - ox) / r)), int(round((x1 - ox) / r))
        r0, r1 = int(round((y0 - oy) / r)), int(round((y1 - oy) / r))
        self.cells[max(r0, 0):max(r1, r0 + 1), max(c0, 0):max(c1, c0 + 1)] = value

    def border(self, thickness):
        t = max(1, int(round(thickness / self.resolution)))
        self.cells[:t, :] = self.cells[-t:, :] = OCCUPIED
        self.cells[:, :t] = self.cells[:, -t:] = OCCUPIED

    def grid(self) -> GridMap:
        return GridMap(self.cells, self.resolution, self.origin[0], self.origin[1])


def warehouse(resolution: float = 0.05) -> GridMap:
    """Build a 30 m x 20 m warehouse: six racks 24 m long, aisles between, cross aisles."""
    canvas = _Canvas(30.0, 20.0, resolution)
    canvas.border(0.2)
    for k in range(6):
        y = 2.5 + 2.6 * k
        canvas.box(3.0, y, 27.0, y + 1.0)
    return canvas.grid()


def office(resolution: float = 0.05) -> GridMap:
    """Build a 24 m x 16 m office: a corridor between two rows of rooms with doors, one closed.

    The closed room (the top right one) has no door: a task in it is unreachable.
    """
    canvas = _Canvas(24.0, 16.0, resolution)
    canvas.border(0.2)
    wall = 0.15
    canvas.box(0.0, 6.5, 24.0, 6.5 + wall)      # corridor's lower wall
    canvas.box(0.0, 9.5, 24.0, 9.5 + wall)      # corridor's upper wall
    for x in (6.0, 12.0, 18.0):
        canvas.box(x, 0.0, x + wall, 6.5)
        canvas.box(x, 9.5, x + wall, 16.0)
    doors = [(2.0, 6.5), (8.5, 6.5), (14.0, 6.5), (20.5, 6.5),
             (4.0, 9.5), (9.0, 9.5), (15.5, 9.5)]
    for x, y in doors:
        canvas.box(x, y, x + 1.0, y + wall, FREE)
    return canvas.grid()


def cave(rng: np.random.Generator, resolution: float = 0.1,
         origin=(-15.0, -10.0)) -> GridMap:
    """Build a 30 m x 20 m outdoor / cave map with a negative origin: smoothed noise, cut."""
    canvas = _Canvas(30.0, 20.0, resolution, origin)
    noise = ndimage.gaussian_filter(rng.standard_normal(canvas.cells.shape),
                                    sigma=1.2 / resolution)
    rock = noise > np.quantile(noise, 0.7)
    canvas.cells[rock] = OCCUPIED
    canvas.border(0.3)
    return canvas.grid()


def family_map(rng: np.random.Generator, side: float = 20.0, resolution: float = 0.1,
               door: float = 1.2, extra_doors: float = 0.3) -> GridMap:
    """Build one map of the generated family: a square of rooms (3 x 3 or 4 x 4) with doors.

    The doors on a random spanning tree of the rooms keep every room reachable; every other
    wall between two rooms has a door with probability ``extra_doors``. Room sizes vary.
    """
    canvas = _Canvas(side, side, resolution)
    canvas.border(0.2)
    k = int(rng.integers(3, 5))
    thick = 0.2
    cuts = np.sort(rng.uniform(0.15, 0.85, size=(2, k - 1)) * side, axis=1)
    xs = np.concatenate([[0.0], cuts[0], [side]])
    ys = np.concatenate([[0.0], cuts[1], [side]])
    for x in cuts[0]:
        canvas.box(x, 0.0, x + thick, side)
    for y in cuts[1]:
        canvas.box(0.0, y, side, y + thick)
    # Walls between neighbouring rooms (r, c): vertical ones at xs[c + 1], horizontal at ys[r + 1].
    walls = [('v', r, c) for r in range(k) for c in range(k - 1)] + \
        [('h', r, c) for r in range(k - 1) for c in range(k)]
    order = rng.permutation(len(walls))
    parent = list(range(k * k))

    def root(a):
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    for w in order:
        kind, r, c = walls[w]
        a, b = r * k + c, (r * k + c + 1) if kind == 'v' else ((r + 1) * k + c)
        joins = root(a) != root(b)
        if joins:
            parent[root(a)] = root(b)
        if not joins and rng.uniform() >= extra_doors:
            continue
        if kind == 'v':
            lo, hi = ys[r] + thick, ys[r + 1] - door
            at = float(rng.uniform(lo, max(lo, hi)))
            canvas.box(xs[c + 1], at, xs[c + 1] + thick, at + door, FREE)
        else:
            lo, hi = xs[c] + thick, xs[c + 1] - door
            at = float(rng.uniform(lo, max(lo, hi)))
            canvas.box(at, ys[r + 1], at + door, ys[r + 1] + thick, FREE)
    return canvas.grid()


def sample_free(rng: np.random.Generator, grid: PlanningGrid, size: int) -> np.ndarray:
    """Return ``(size, 2)`` poses uniform over the free cells of the grid's largest component.

    Each pose is uniform within its planning cell, so tasks are not all on cell centres.
    """
    comp = grid.component
    labels, counts = np.unique(comp[comp >= 0], return_counts=True)
    if not labels.size:
        raise ValueError('the map has no free cell')
    cells = np.flatnonzero(comp == labels[np.argmax(counts)])
    chosen = cells[rng.integers(cells.size, size=size)]
    centre = grid.centres(chosen)
    # Within the middle half of the cell: the pose's own cell stays the free one it was drawn in.
    return centre + rng.uniform(-0.25, 0.25, size=(size, 2)) * grid.resolution
