# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Where a node's map comes from: the ``map`` topic (Nav2's map_server) or a ``map_file``.

:class:`MapSource` gives its owner a :class:`~mission_common.path_costs.PathCosts` for every
new map: loaded once from ``map_file`` (a map_server YAML; the task server also publishes it on
``map``, latched, so every node and RViz get the same grid), else from each ``nav_msgs/
OccupancyGrid`` on ``map``. A malformed map message is rejected with a counter and the last
good map kept. The parameter fields every node with a map declares are here too.
"""

from array import array
from collections import OrderedDict
from dataclasses import dataclass
import hashlib
from pathlib import Path
from typing import Callable

from nav_msgs.msg import OccupancyGrid

from mission_common.maps import grid_from_occupancy, GridMap, load_map, MapError
from mission_common.messages import RejectedInput
from mission_common.node_params import param
from mission_common.package_files import package_file
from mission_common.path_costs import PathCosts, PlanningGrid
from mission_common.topics import MAP
from mission_common.world import bounds_from_parameters, WorldBounds


def map_file_param():
    return param('', 'map_server YAML (image, resolution, origin, ...) of the world; relative '
                 'names are also looked up in mission_planner/maps; empty = the map topic if '
                 'one is published, else no map', read_only=True)


def world_bounds_param():
    return param((), '[x_min, y_min, x_max, y_max] of the world frame without a map; empty = '
                 '[0, 0, world_size, world_size]', read_only=True)


def path_costs_param():
    return param(True, 'costs are path lengths on the map (false: straight lines on the same '
                 'map, unreachable pairs still inf)', read_only=True)


def robot_radius_param():
    return param(0.2, 'robot radius (m) the map is inflated by', read_only=True)


def planning_resolution_param():
    return param(0.0, 'cell side (m) of the path search grid; 0 = the map resolution, coarser '
                 'on a large map', read_only=True)


@dataclass(frozen=True)
class MapSettings:
    """The map parameters of one node."""

    map_file: str = ''
    path_costs: bool = True
    robot_radius: float = 0.2
    planning_resolution: float = 0.0
    frame_id: str = 'map'

    def planning(self, grid: GridMap) -> PathCosts:
        """Return a cost source of its own over the (process-wide shared) planning grid."""
        return PathCosts(shared_planning_grid(grid, self.robot_radius,
                                              self.planning_resolution),
                         path_costs=self.path_costs)


#: The planning grids of this process, newest last: the nodes of one process (``mission``)
#: that read the same map hold one grid, not one each.
_GRIDS: OrderedDict = OrderedDict()
_GRIDS_KEPT = 2


_FILES: OrderedDict = OrderedDict()


def shared_map_file(path: Path, frame_id: str) -> GridMap:
    """Return :func:`~mission_common.maps.load_map` of ``path``, read once per process.

    Read again when the YAML file changed since (a new modification time).
    """
    path = Path(path)
    try:
        stamp = path.stat().st_mtime_ns
    except OSError:
        stamp = None        # load_map names the problem
    key = (str(path.resolve()), stamp, frame_id)
    found = _FILES.get(key)
    if found is None:
        found = _FILES[key] = load_map(path, frame_id)
        while len(_FILES) > _GRIDS_KEPT:
            _FILES.popitem(last=False)
    return found


def shared_planning_grid(grid: GridMap, robot_radius: float,
                         planning_resolution: float) -> PlanningGrid:
    """Return the planning grid of ``grid``, made once per process for equal maps."""
    digest = hashlib.blake2b(grid.data.tobytes(), digest_size=16).hexdigest()
    key = (digest, grid.data.shape, grid.resolution, grid.origin_x, grid.origin_y,
           float(robot_radius), float(planning_resolution))
    found = _GRIDS.get(key)
    if found is None:
        found = _GRIDS[key] = PlanningGrid(grid, robot_radius, planning_resolution)
        while len(_GRIDS) > _GRIDS_KEPT:
            _GRIDS.popitem(last=False)
    _GRIDS.move_to_end(key)
    return found


def resolve_map_file(path: str) -> Path:
    """``path`` as given if it exists, else the same name among mission_planner's maps."""
    given = Path(path).expanduser()
    if given.is_absolute() or given.exists():
        return given
    # The source tree's mission_planner beside this package (a run from the sources).
    shipped = package_file('mission_planner', Path('maps', given),
                           Path(__file__).resolve().parents[2] / 'mission_planner')
    return given if shipped is None else shipped


def world_bounds(world_size: float, bounds, grid: GridMap | None) -> WorldBounds:
    """Return the world's bounds: the map's when there is one, else the parameters'."""
    if grid is not None:
        return WorldBounds(*grid.bounds)
    return bounds_from_parameters(world_size, bounds)


def grid_from_msg(msg: OccupancyGrid, frame_id: str) -> GridMap:
    """Convert an OccupancyGrid (validated) to a :class:`GridMap`; raise RejectedInput."""
    if msg.header.frame_id.lstrip('/') != frame_id.lstrip('/'):
        raise RejectedInput('wrong_frame_id', f'map in {msg.header.frame_id!r}, expected '
                                              f'{frame_id!r}')
    info = msg.info
    q = info.origin.orientation
    if abs(q.x) > 1e-9 or abs(q.y) > 1e-9 or abs(q.z) > 1e-9:
        raise RejectedInput('rotated_map', 'the map origin must not be rotated')
    try:
        return grid_from_occupancy(info.width, info.height, info.resolution,
                                   info.origin.position.x, info.origin.position.y,
                                   msg.data, frame_id=frame_id)
    except MapError as exc:
        raise RejectedInput('bad_map', str(exc)) from exc


def map_msg(grid: GridMap, stamp) -> OccupancyGrid:
    msg = OccupancyGrid()
    msg.header.frame_id = grid.frame_id
    msg.header.stamp = stamp
    msg.info.map_load_time = stamp
    msg.info.resolution = float(grid.resolution)
    msg.info.width, msg.info.height = grid.width, grid.height
    msg.info.origin.position.x = float(grid.origin_x)
    msg.info.origin.position.y = float(grid.origin_y)
    msg.info.origin.orientation.w = 1.0
    msg.data = array('b', grid.data.ravel().tobytes())
    return msg


class MapSource:
    """A node's map: from ``map_file`` or the ``map`` topic, as a new PathCosts each time.

    :param node: the owning node (its subscription / publisher are made here).
    :param guard: the node's :class:`~mission_common.input_guard.InputGuard`.
    :param on_map: called ``on_map(grid, paths)`` with each new map.
    :param publish: with ``map_file``, publish the map on ``map`` (latched).
    :raises MapError: ``map_file`` cannot be read (a start-up error).
    """

    def __init__(self, node, guard, settings: MapSettings, on_map: Callable, *,
                 publish: bool = False):
        self._guard = guard
        self._settings = settings
        self._on_map = on_map
        self.grid: GridMap | None = None
        self.paths: PathCosts = PathCosts.open_world()
        self.updates = 0
        self._pub = None
        if settings.map_file:
            self._take(shared_map_file(resolve_map_file(settings.map_file), settings.frame_id))
            if publish:
                self._pub = node.create_publisher(MAP.msg_type, MAP.name, MAP.qos)
                self._pub.publish(map_msg(self.grid, node.get_clock().now().to_msg()))
        else:
            self._sub = node.create_subscription(MAP.msg_type, MAP.name, self._on_msg, MAP.qos)

    @property
    def on_map(self) -> bool:
        return self.grid is not None

    def _on_msg(self, msg) -> None:
        grid = self._guard.check(MAP.name, grid_from_msg, msg, self._settings.frame_id)
        if grid is not None:
            self._take(grid)

    def _take(self, grid: GridMap) -> None:
        self.paths = self._settings.planning(grid)
        # The shared grid's map: this node's own copy of an equal map is let go.
        self.grid = self.paths.grid.map
        self.updates += 1
        self._on_map(grid, self.paths)
