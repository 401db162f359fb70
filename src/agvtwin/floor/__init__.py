"""The floor model: map images in, zones and the graph of eq. (1) out (paper section IV.A-B).

Read a map with :func:`read_map`, build everything with :func:`build_floor` (or both at once with
:func:`load_floor`), and use the :class:`FloorGraph` it holds.
"""

from agvtwin.floor.components import Components, components, keep_largest
from agvtwin.floor.diff import GraphDiff, diff_graphs
from agvtwin.floor.domain import PixelState, Pose, Zone, ZoneGeometry
from agvtwin.floor.example import example_map_path
from agvtwin.floor.graph import FloorGraph, build_graph, distances_from, shortest_path
from agvtwin.floor.grid import OccupancyGrid
from agvtwin.floor.model import FloorModel, FloorOptions, build_floor, load_floor, rebuild_floor
from agvtwin.floor.readers import read_map
from agvtwin.floor.zoning import ZoneGrid, zone_grid

__all__ = [
    "Components",
    "FloorGraph",
    "FloorModel",
    "FloorOptions",
    "GraphDiff",
    "OccupancyGrid",
    "PixelState",
    "Pose",
    "Zone",
    "ZoneGeometry",
    "ZoneGrid",
    "build_floor",
    "build_graph",
    "components",
    "diff_graphs",
    "example_map_path",
    "distances_from",
    "keep_largest",
    "load_floor",
    "read_map",
    "rebuild_floor",
    "shortest_path",
    "zone_grid",
]
