# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Occupancy grid maps as Nav2 gives them: map_server YAML + image, or an OccupancyGrid's data.

One grid type, :class:`GridMap`, holds the cells in ``nav_msgs/OccupancyGrid`` order: row 0 is
the bottom row (the row at the map origin's y), each row runs toward +x. A map image is stored
the other way up (its first row is the top of the map), so :func:`read_map_image` flips it, as
Nav2's ``map_io`` does. Cell values are the message's: 0 free .. 100 occupied, -1 unknown.

Pure: numpy, yaml and Pillow (the image decoder).
"""

from dataclasses import dataclass
import math
from pathlib import Path

import numpy as np
from PIL import Image
import yaml

from mission_common.mission import read_yaml_file

#: OccupancyGrid cell values.
FREE, OCCUPIED, UNKNOWN = 0, 100, -1
#: A cell at or above this occupancy blocks a robot (what a trinary map's occupied cells are;
#: a scale map's grey cells below it are free to drive).
BLOCKING = 65
MODES = ('trinary', 'scale', 'raw')


class MapError(ValueError):
    """A map file or map message that cannot be used, with the reason."""


@dataclass(frozen=True)
class GridMap:
    """An occupancy grid in a world frame.

    :ivar data: ``(height, width)`` int8, row 0 at ``origin_y`` (OccupancyGrid order).
    :ivar resolution: metres per cell.
    :ivar origin_x: world x of the lower-left corner of cell (0, 0); :ivar origin_y: its y.
    :ivar frame_id: the frame the origin is in (``map`` for Nav2).
    """

    data: np.ndarray
    resolution: float
    origin_x: float = 0.0
    origin_y: float = 0.0
    frame_id: str = 'map'

    def __post_init__(self):
        data = np.asarray(self.data)
        if data.ndim != 2 or not data.size:
            raise MapError(f'a map needs a non-empty 2-D grid, got shape {data.shape}')
        if not (math.isfinite(self.resolution) and self.resolution > 0):
            raise MapError(f'map resolution must be finite and > 0, got {self.resolution}')
        if not (math.isfinite(self.origin_x) and math.isfinite(self.origin_y)):
            raise MapError(f'map origin must be finite, got ({self.origin_x}, {self.origin_y})')
        if data.dtype != np.int8:
            if data.min() < -1 or data.max() > 100:
                raise MapError('map cells must be -1 (unknown) or 0..100')
            data = data.astype(np.int8)
        object.__setattr__(self, 'data', data)

    @property
    def height(self) -> int:
        return int(self.data.shape[0])

    @property
    def width(self) -> int:
        return int(self.data.shape[1])

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(x_min, y_min, x_max, y_max)`` of the area the grid covers."""
        return (self.origin_x, self.origin_y, self.origin_x + self.width * self.resolution,
                self.origin_y + self.height * self.resolution)

    def blocked(self) -> np.ndarray:
        """``(height, width)`` bool: cells a robot may not enter (occupied or unknown)."""
        return (self.data >= BLOCKING) | (self.data < 0)

    def cell_of(self, x: float, y: float) -> tuple[int, int] | None:
        """Return ``(row, col)`` of the cell holding ``(x, y)``, None outside the grid."""
        col = math.floor((x - self.origin_x) / self.resolution)
        row = math.floor((y - self.origin_y) / self.resolution)
        if 0 <= row < self.height and 0 <= col < self.width:
            return row, col
        return None

    def occupancy_data(self) -> list:
        """Return the cells as ``OccupancyGrid.data``: row-major from the origin's row."""
        return self.data.ravel().tolist()


def grid_from_occupancy(width: int, height: int, resolution: float, origin_x: float,
                        origin_y: float, data, *, origin_yaw: float = 0.0,
                        frame_id: str = 'map') -> GridMap:
    """Build a :class:`GridMap` from an OccupancyGrid's fields (``data`` row-major, bottom first).

    :raises MapError: on a size that does not match, cell values outside -1..100 or a rotated
        origin (the stack plans in the map frame's axes).
    """
    if width <= 0 or height <= 0:
        raise MapError(f'map size must be > 0, got {width} x {height}')
    cells = np.asarray(data, dtype=np.int16)
    if cells.size != width * height:
        raise MapError(f'map data has {cells.size} cells, {width} x {height} needs '
                       f'{width * height}')
    if abs(origin_yaw) > 1e-9:
        raise MapError(f'map origin yaw must be 0, got {origin_yaw:g} rad')
    return GridMap(cells.reshape(height, width), float(resolution), float(origin_x),
                   float(origin_y), frame_id)


@dataclass(frozen=True)
class MapFileParams:
    """The fields of a map_server YAML file (Nav2's names and defaults)."""

    image: Path
    resolution: float
    origin: tuple[float, float, float]
    negate: bool = False
    occupied_thresh: float = 0.65
    free_thresh: float = 0.25
    mode: str = 'trinary'


def read_map_yaml(path) -> MapFileParams:
    """Parse a map_server YAML file; the image path is resolved against the file's folder."""
    path = Path(path)
    doc = read_yaml_file(path, MapError, f'{path}: cannot read map file')
    if not isinstance(doc, dict):
        raise MapError(f'{path}: a map file is a mapping (image, resolution, origin, ...)')
    missing = [key for key in ('image', 'resolution', 'origin') if key not in doc]
    if missing:
        raise MapError(f'{path}: map file lacks {", ".join(missing)}')
    try:
        origin = tuple(float(v) for v in doc['origin'])
        if len(origin) != 3:
            raise ValueError('origin is [x, y, yaw]')
        params = MapFileParams(
            image=(path.parent / str(doc['image'])),
            resolution=float(doc['resolution']), origin=origin,
            negate=bool(int(doc.get('negate', 0))),
            occupied_thresh=float(doc.get('occupied_thresh', 0.65)),
            free_thresh=float(doc.get('free_thresh', 0.25)),
            mode=str(doc.get('mode', 'trinary')).lower())
    except (TypeError, ValueError) as exc:
        raise MapError(f'{path}: malformed map file: {exc}') from exc
    if params.mode not in MODES:
        raise MapError(f'{path}: mode must be one of {", ".join(MODES)}, got {params.mode!r}')
    if not 0.0 <= params.free_thresh <= params.occupied_thresh <= 1.0:
        raise MapError(f'{path}: need 0 <= free_thresh <= occupied_thresh <= 1')
    return params


def occupancy_from_image(pixels: np.ndarray, params: MapFileParams,
                         alpha: np.ndarray | None = None) -> np.ndarray:
    """Convert image pixels (top row first) to cell values (bottom row first), as map_io does.

    :param pixels: ``(h, w)`` or ``(h, w, channels)`` 0..255 colour channels (no alpha).
    :param alpha: ``(h, w)`` 0..255 opacity, or None for an opaque image.
    """
    pixels = np.asarray(pixels)
    channels = pixels[..., None] if pixels.ndim == 2 else pixels
    parts = [channels]
    if params.mode == 'trinary' and alpha is not None:
        # map_io averages the opacity in with the colours in trinary mode.
        parts.append(np.asarray(alpha)[..., None])
    count = sum(part.shape[-1] for part in parts)
    # A cell depends on the channels' sum only: one lookup table over every possible sum
    # (the map's own arithmetic, on 255 * count + 1 values, not on every pixel).
    total = sum(part.astype(np.uint16).sum(axis=-1, dtype=np.uint16) for part in parts)
    table = _cell_table(params, count)
    cells = table[total]
    if params.mode == 'scale' and alpha is not None:
        cells[np.asarray(alpha) < 255] = UNKNOWN
    return cells[::-1].copy()


def _cell_table(params: MapFileParams, count: int) -> np.ndarray:
    """Cell value of each channel sum ``0 .. 255 * count`` (map_io's thresholds and modes)."""
    shade = np.arange(255 * count + 1, dtype=float) / count / 255.0
    occ = shade if params.negate else 1.0 - shade
    cells = np.full(shade.shape, UNKNOWN, dtype=np.int8)
    if params.mode == 'raw':
        value = np.round(shade * 255.0)
        ok = (value >= FREE) & (value <= OCCUPIED)
        cells[ok] = value[ok].astype(np.int8)
        return cells
    occupied = occ > params.occupied_thresh
    free = occ < params.free_thresh
    cells[occupied] = OCCUPIED
    cells[free & ~occupied] = FREE
    if params.mode == 'scale':
        between = ~occupied & ~free
        span = params.occupied_thresh - params.free_thresh
        scaled = np.rint((occ - params.free_thresh) / (span if span > 0 else 1.0) * 100.0)
        cells[between] = scaled[between].astype(np.int8)
    return cells


def read_map_image(params: MapFileParams) -> np.ndarray:
    """Decode the map image with Pillow and convert it (:func:`occupancy_from_image`)."""
    try:
        with Image.open(params.image) as img:
            img.load()
            alpha = None
            if img.mode in ('RGBA', 'LA', 'PA') or 'transparency' in img.info:
                rgba = np.asarray(img.convert('RGBA'))
                pixels, alpha = rgba[..., :3], rgba[..., 3]
            elif img.mode in ('L', '1', 'P', 'RGB'):
                pixels = np.asarray(img.convert('RGB' if img.mode in ('P', 'RGB') else 'L'))
            else:   # 16-bit greys and other modes: 8-bit grey as Pillow converts them
                pixels = np.asarray(img.convert('L'))
    except OSError as exc:
        raise MapError(f'{params.image}: cannot read map image: {exc}') from exc
    return occupancy_from_image(pixels, params, alpha)


def load_map(path, frame_id: str = 'map') -> GridMap:
    """Load a map_server YAML file and its image into a :class:`GridMap`."""
    params = read_map_yaml(path)
    cells = read_map_image(params)
    x, y, yaw = params.origin
    if abs(yaw) > 1e-9:
        raise MapError(f'{path}: map origin yaw must be 0, got {yaw:g} rad')
    try:
        return GridMap(cells, params.resolution, x, y, frame_id)
    except MapError as exc:
        raise MapError(f'{path}: {exc}') from exc


def save_map(grid: GridMap, path, image_name: str | None = None) -> Path:
    """Write ``grid`` as a map_server YAML + trinary PGM; return the YAML path.

    Occupied cells are black, free ones white (254), unknown ones grey (205), as map_saver
    writes them.
    """
    path = Path(path)
    image = image_name or path.with_suffix('.pgm').name
    shade = np.full(grid.data.shape, 205, dtype=np.uint8)
    shade[grid.data == FREE] = 254
    shade[grid.data >= BLOCKING] = 0
    Image.fromarray(shade[::-1]).save(path.parent / image)
    path.write_text(yaml.safe_dump({
        'image': image, 'mode': 'trinary', 'resolution': float(grid.resolution),
        'origin': [float(grid.origin_x), float(grid.origin_y), 0.0], 'negate': 0,
        # 0.196: the unknown grey (205) reads back unknown, not free (1 - 205 / 255 = 0.196).
        'occupied_thresh': 0.65, 'free_thresh': 0.196}, sort_keys=False))
    return path
