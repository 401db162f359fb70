"""The floor model: map images in, zones and the graph of eq. (1) out (paper section IV.A-B).

Read a map with :func:`read_map`, build everything with :func:`build_floor` (or both at once with
:func:`load_floor`), and use the :class:`FloorGraph` it holds.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from agvtwin.floor.components import Components, components, keep_largest
    from agvtwin.floor.diff import GraphDiff, diff_graphs
    from agvtwin.floor.domain import PixelState, Pose, Zone, ZoneGeometry
    from agvtwin.floor.example import example_map_path
    from agvtwin.floor.graph import FloorGraph, build_graph, distances_from, shortest_path
    from agvtwin.floor.grid import OccupancyGrid
    from agvtwin.floor.model import FloorModel, FloorOptions, build_floor, load_floor, rebuild_floor
    from agvtwin.floor.readers import read_map
    from agvtwin.floor.zoning import ZoneGrid, zone_grid

_HOME = {
    "components": ("Components", "components", "keep_largest"),
    "diff": ("GraphDiff", "diff_graphs"),
    "domain": ("PixelState", "Pose", "Zone", "ZoneGeometry"),
    "example": ("example_map_path",),
    "graph": ("FloorGraph", "build_graph", "distances_from", "shortest_path"),
    "grid": ("OccupancyGrid",),
    "model": ("FloorModel", "FloorOptions", "build_floor", "load_floor", "rebuild_floor"),
    "readers": ("read_map",),
    "zoning": ("ZoneGrid", "zone_grid"),
}
_MODULE_OF = {name: module for module, names in _HOME.items() for name in names}


def __getattr__(name: str) -> Any:
    """The package's names, each imported from its module when first used (importing one
    module of the floor model, e.g. ``agvtwin.floor.domain``, does not load all of them: the
    graph's numba kernels, scipy)."""
    if name not in _MODULE_OF:
        raise AttributeError(f"module 'agvtwin.floor' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"agvtwin.floor.{_MODULE_OF[name]}"), name)
    globals()[name] = value
    return value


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
