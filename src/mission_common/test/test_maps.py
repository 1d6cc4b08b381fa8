# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Maps as Nav2 gives them (map_server YAML + image, OccupancyGrid data) and world bounds."""

import math

import numpy as np
from PIL import Image
import pytest

from mission_common.maps import (
    FREE,
    grid_from_occupancy,
    GridMap,
    load_map,
    MapError,
    OCCUPIED,
    read_map_yaml,
    save_map,
    UNKNOWN,
)
from mission_common.world import bounds_from_parameters, WorldBounds, WorldError


def _write(tmp_path, pixels, mode_line='', name='m.pgm', extra=''):
    Image.fromarray(np.asarray(pixels, dtype=np.uint8)).save(tmp_path / name)
    path = tmp_path / 'm.yaml'
    path.write_text(f'image: {name}\nresolution: 0.5\norigin: [-3.0, 2.0, 0.0]\n'
                    f'negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n{mode_line}{extra}')
    return path


def test_image_top_row_is_the_last_occupancy_row(tmp_path):
    # A 2 x 3 image: its top row black (occupied), its bottom row white (free).
    pixels = [[0, 0, 0], [255, 255, 255]]
    grid = load_map(_write(tmp_path, pixels))
    assert (grid.height, grid.width) == (2, 3)
    # OccupancyGrid order: data[0:width] is the row at the origin (the image's bottom row).
    assert grid.occupancy_data() == [FREE] * 3 + [OCCUPIED] * 3
    assert grid.cell_of(-2.9, 2.1) == (0, 0)
    assert grid.data[grid.cell_of(-2.9, 2.9)] == OCCUPIED
    assert grid.bounds == (-3.0, 2.0, -1.5, 3.0)


def test_trinary_thresholds_and_negate(tmp_path):
    # occ = 1 - shade: 0 -> 1.0 occupied, 205 -> 0.196 (not < free_thresh: unknown), 254 free.
    pixels = [[0, 205, 254, 120]]
    grid = load_map(_write(tmp_path, pixels))
    assert grid.occupancy_data() == [OCCUPIED, UNKNOWN, FREE, UNKNOWN]
    path = _write(tmp_path, pixels)
    path.write_text(path.read_text().replace('negate: 0', 'negate: 1'))
    negated = load_map(path)
    # negate: occ = shade, so black is free and white occupied.
    assert negated.occupancy_data()[0] == FREE and negated.occupancy_data()[2] == OCCUPIED


def test_scale_and_raw_modes(tmp_path):
    pixels = [[0, 255, 153]]      # 153: occ = 0.4, between the thresholds
    scale = load_map(_write(tmp_path, pixels, 'mode: scale\n'))
    expected = round((0.4 - 0.196) / (0.65 - 0.196) * 100)
    assert scale.occupancy_data() == [OCCUPIED, FREE, expected]
    raw = load_map(_write(tmp_path, [[0, 100, 101, 255]], 'mode: raw\n'))
    assert raw.occupancy_data() == [0, 100, UNKNOWN, UNKNOWN]


def test_scale_mode_transparent_pixel_is_unknown(tmp_path):
    rgba = np.zeros((1, 2, 4), dtype=np.uint8)
    rgba[..., :3] = 255
    rgba[0, 0, 3] = 255
    rgba[0, 1, 3] = 0
    Image.fromarray(rgba, 'RGBA').save(tmp_path / 'a.png')
    path = _write(tmp_path, [[0]], 'mode: scale\n')
    path.write_text(path.read_text().replace('m.pgm', 'a.png'))
    assert load_map(path).occupancy_data() == [FREE, UNKNOWN]


def test_save_and_load_round_trip(tmp_path):
    rng = np.random.default_rng(4)
    cells = rng.choice([FREE, OCCUPIED, UNKNOWN], size=(7, 5)).astype(np.int8)
    grid = GridMap(cells, 0.05, -10.0, -4.5)
    back = load_map(save_map(grid, tmp_path / 'round.yaml'))
    np.testing.assert_array_equal(back.data, cells)
    assert (back.resolution, back.origin_x, back.origin_y) == (0.05, -10.0, -4.5)


@pytest.mark.parametrize('text, reason', [
    ('image: m.pgm\nresolution: 0.5\n', 'lacks origin'),
    ('image: m.pgm\nresolution: 0.5\norigin: [0, 0]\n', 'malformed'),
    ('image: m.pgm\nresolution: 0.5\norigin: [0, 0, 0]\nmode: fancy\n', 'mode must be'),
    ('image: m.pgm\nresolution: 0.5\norigin: [0, 0, 0]\nfree_thresh: 0.9\n', 'free_thresh'),
    ('- 1\n', 'mapping'),
])
def test_bad_map_files_raise_map_error(tmp_path, text, reason):
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    with pytest.raises(MapError, match=reason):
        read_map_yaml(path)


def test_missing_image_and_rotated_origin_raise(tmp_path):
    path = tmp_path / 'm.yaml'
    path.write_text('image: none.pgm\nresolution: 0.5\norigin: [0, 0, 0]\n')
    with pytest.raises(MapError, match='cannot read map image'):
        load_map(path)
    path = _write(tmp_path, [[0]])
    path.write_text(path.read_text().replace('[-3.0, 2.0, 0.0]', '[0, 0, 0.5]'))
    with pytest.raises(MapError, match='yaw'):
        load_map(path)


def test_grid_from_occupancy_checks_size_and_values():
    grid = grid_from_occupancy(3, 2, 0.1, -1.0, -2.0, [0, 0, 100, -1, 0, 0])
    assert grid.data[0, 2] == OCCUPIED and grid.data[1, 0] == UNKNOWN
    with pytest.raises(MapError, match='5 cells'):
        grid_from_occupancy(3, 2, 0.1, 0.0, 0.0, [0] * 5)
    with pytest.raises(MapError, match='-1'):
        grid_from_occupancy(1, 1, 0.1, 0.0, 0.0, [101])
    with pytest.raises(MapError, match='resolution'):
        grid_from_occupancy(1, 1, 0.0, 0.0, 0.0, [0])


def test_square_bounds_keep_world_size_as_cost_scale():
    square = WorldBounds.square(4.0)
    assert square.cost_scale == 4.0 and square.describe() == '[0, 4]^2'
    assert bounds_from_parameters(4.0) == square
    rect = bounds_from_parameters(4.0, [-3.0, -1.0, 5.0, 5.0])
    assert rect.cost_scale == pytest.approx(math.sqrt((64 + 36) / 2))
    assert rect.outside(-2.5, 0.0) == ''
    assert 'outside the world [-3, 5] x [-1, 5]' in rect.outside(-3.5, 0.0)
    assert rect.outside(-3.1, 0.0, margin=0.2) == ''
    assert rect.outside(math.nan, 0.0)
    np.testing.assert_allclose(rect.to_unit([[-3.0, -1.0], [5.0, 5.0]]), [[0, 0], [1, 1]])
    xy = rect.uniform(np.random.default_rng(0), 100)
    assert all(rect.outside(x, y) == '' for x, y in xy)


@pytest.mark.parametrize('values', [[0, 0, 1], [0, 0, 0, 1], [0, 0, math.inf, 1]])
def test_bad_world_bounds_raise(values):
    with pytest.raises(WorldError):
        bounds_from_parameters(1.0, values)
