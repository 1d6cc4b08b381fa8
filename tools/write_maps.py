# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Write the shipped maps (map_server YAML + PGM) into src/mission_planner/maps (`make maps`).

The maps are :mod:`mission_common.map_gen`'s builders; the cave's seed is fixed here, and a
test checks the shipped files against the builders.
"""

from pathlib import Path
import sys

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
# The builders of this source tree, never an installed (maybe stale) copy.
sys.path[:0] = [str(ROOT / 'src' / 'mission_common')]

from mission_common import map_gen  # noqa: E402
from mission_common.maps import save_map  # noqa: E402

MAPS = ROOT / 'src' / 'mission_planner' / 'maps'
#: The seed of the shipped cave map.
CAVE_SEED = 2026


def shipped_maps() -> dict:
    """Name -> GridMap of every shipped map."""
    return {'warehouse': map_gen.warehouse(), 'office': map_gen.office(),
            'cave': map_gen.cave(np.random.default_rng(CAVE_SEED))}


def main() -> None:
    MAPS.mkdir(parents=True, exist_ok=True)
    for name, grid in shipped_maps().items():
        print(f'wrote {save_map(grid, MAPS / f"{name}.yaml")}')


if __name__ == '__main__':
    main()
