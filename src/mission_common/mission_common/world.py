# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The world's extent in its frame: bounds from a map, a ``world_bounds`` rectangle or a side.

Everything that checks, samples, encodes or draws a pose uses :class:`WorldBounds`. The cost
scale the encodings divide by is :attr:`WorldBounds.cost_scale`, the rectangle's root mean
square side: a square of side ``s`` has scale ``s`` (today's ``world_size``), a rectangle one
between its sides.
"""

from dataclasses import dataclass
import math

import numpy as np


class WorldError(ValueError):
    """World bounds that cannot be used, with the reason."""


@dataclass(frozen=True)
class WorldBounds:
    """The rectangle ``[x_min, x_max] x [y_min, y_max]`` of the world frame."""

    x_min: float
    y_min: float
    x_max: float
    y_max: float

    def __post_init__(self):
        values = (self.x_min, self.y_min, self.x_max, self.y_max)
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in values):
            raise WorldError(f'world bounds must be finite numbers, got {list(values)}')
        if not (self.x_max > self.x_min and self.y_max > self.y_min):
            raise WorldError(f'world bounds need x_max > x_min and y_max > y_min, '
                             f'got {list(values)}')

    @classmethod
    def square(cls, side: float) -> 'WorldBounds':
        """``[0, side]^2``: what ``world_size`` means."""
        return cls(0.0, 0.0, float(side), float(side))

    @property
    def width(self) -> float:
        return self.x_max - self.x_min

    @property
    def height(self) -> float:
        return self.y_max - self.y_min

    @property
    def is_unit_origin_square(self) -> bool:
        """True for ``[0, s]^2`` (the abstract simulator's world)."""
        return self.x_min == 0.0 and self.y_min == 0.0 and self.width == self.height

    @property
    def cost_scale(self) -> float:
        """The length costs are divided by for the encodings: ``s`` for a square of side s."""
        if self.width == self.height:
            return self.width
        return math.sqrt((self.width * self.width + self.height * self.height) / 2.0)

    def as_list(self) -> list:
        return [self.x_min, self.y_min, self.x_max, self.y_max]

    def describe(self) -> str:
        if self.is_unit_origin_square:
            return f'[0, {self.width:g}]^2'
        return (f'[{self.x_min:g}, {self.x_max:g}] x [{self.y_min:g}, {self.y_max:g}]')

    def outside(self, x: float, y: float, margin: float = 0.0) -> str:
        """Return why ``(x, y)`` lies outside the bounds grown by ``margin``, or ``''``.

        Non-finite coordinates are outside.
        """
        if not (self.x_min - margin <= x <= self.x_max + margin
                and self.y_min - margin <= y <= self.y_max + margin):   # False for nan too
            return (f'({x:.6g}, {y:.6g}) is outside the world {self.describe()}'
                    + (f' grown by {margin:g}' if margin else ''))
        return ''

    def clip(self, xy: np.ndarray) -> np.ndarray:
        """Clip positions ``(..., 2)`` into the bounds."""
        return np.clip(xy, [self.x_min, self.y_min], [self.x_max, self.y_max])

    def uniform(self, rng: np.random.Generator, size: int) -> np.ndarray:
        """Return ``(size, 2)`` positions uniform in the rectangle."""
        unit = rng.uniform(0.0, 1.0, size=(size, 2))
        return np.array([self.x_min, self.y_min]) + unit * np.array([self.width, self.height])

    def to_unit(self, xy: np.ndarray) -> np.ndarray:
        """Map positions into ``[0, 1]^2`` (the observer's regions, the pictures' axes)."""
        return (np.asarray(xy, float) - [self.x_min, self.y_min]) / [self.width, self.height]


def bounds_from_parameters(world_size: float, world_bounds=()) -> WorldBounds:
    """Return the bounds a node's parameters give: ``world_bounds`` if set, else the square.

    :param world_bounds: ``[x_min, y_min, x_max, y_max]``, or empty for ``[0, world_size]^2``.
    """
    values = list(world_bounds or ())
    if not values:
        return WorldBounds.square(world_size)
    if len(values) != 4:
        raise WorldError(f'world_bounds is [x_min, y_min, x_max, y_max], got {values}')
    return WorldBounds(*(float(v) for v in values))
