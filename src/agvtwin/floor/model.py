"""The floor model pipeline: map -> (aligned) zones -> components -> graph of eq. (1).

This is the one place where the steps of section IV.A-B are put together, for the CLI, the
benchmarks and (later) the twin, which regenerates the model from every new map.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from agvtwin.floor.align import dominant_angle, rotate_grid
from agvtwin.floor.components import Components, components, keep_largest
from agvtwin.floor.graph import FloorGraph, build_graph
from agvtwin.floor.grid import OccupancyGrid, Pose
from agvtwin.floor.readers import read_map
from agvtwin.floor.zoning import (
    ZoneGrid,
    best_phase,
    crop_to_free,
    zone_grid,
    zone_pixels,
)


@dataclass(frozen=True)
class FloorOptions:
    """How to turn a map into zones and a graph.

    Attributes:
        zone_size: zone side in metres (rounded to whole map pixels).
        free_fraction: share of a zone's pixels that must be free for the zone to be free.
        wait: the wait parameter W on the diagonal of H.
        align: turn the zone grid to the dominant wall direction and shift it so that the most
            zones are wholly free.
        largest_component: keep only the biggest connected part of the floor.
        crop: crop to the free zones (default: yes, except for MovingAI maps).
    """

    zone_size: float = 1.0
    free_fraction: float = 1.0
    wait: float = 1.0
    align: bool = False
    largest_component: bool = False
    crop: bool | None = None


@dataclass(frozen=True, eq=False)
class FloorModel:
    """Everything known about a floor after zoning.

    Attributes:
        grid: the map as it was zoned (resampled when aligned).
        zones: the zone grid over ``grid``.
        components: connected components of the free zones.
        graph: the graph model.
        angle_deg: the rotation applied to the zone grid (0 unless aligned).
        options: the options used.
    """

    grid: OccupancyGrid
    zones: ZoneGrid
    components: Components
    graph: FloorGraph
    angle_deg: float
    options: FloorOptions

    def summary(self) -> dict[str, Any]:
        """Figures about the model, as printed by ``agvtwin floor --json``."""
        rows, cols = self.graph.shape
        return {
            "map": self.grid.source,
            "rows": rows,
            "cols": cols,
            "zones": rows * cols,
            "zones_free": self.graph.n_free,
            "edges": self.graph.n_edges,
            "components": self.components.count,
            "largest_component": int(self.components.sizes.max(initial=0)),
            "zone_size": self.zones.zone_size,
            "zone_px": self.zones.zone_px,
            "resolution": self.grid.resolution,
            "free_fraction": self.options.free_fraction,
            "wait": self.graph.wait,
            "angle_deg": self.angle_deg,
            "corner": [
                self.zones.geometry.corner.x,
                self.zones.geometry.corner.y,
                self.zones.geometry.corner.yaw,
            ],
        }


def build_floor(grid: OccupancyGrid, options: FloorOptions = FloorOptions()) -> FloorModel:
    """Zone a map and build its graph model.

    Raises:
        ParameterError: for a bad option value.
        EmptyFloorError: if no zone is free.
    """
    k = zone_pixels(options.zone_size, grid.resolution)
    phase = (0, 0)
    angle = 0.0
    if options.align:
        angle = dominant_angle(grid)
        grid = rotate_grid(grid, angle)
        phase = best_phase(grid, k)
    zones = zone_grid(grid, options.zone_size, options.free_fraction, options.crop, phase)
    comps = components(zones.free)
    if options.largest_component and comps.count > 1:
        zones = replace(zones, free=keep_largest(zones.free))
        crop = not grid.cells_are_zones if options.crop is None else options.crop
        zones = crop_to_free(grid, zones) if crop else zones
        comps = components(zones.free)
    graph = build_graph(zones.free, zones.geometry, options.wait)
    return FloorModel(grid, zones, comps, graph, round(math.degrees(angle), 2), options)


def load_floor(
    path: Path,
    options: FloorOptions = FloorOptions(),
    resolution: float | None = None,
    origin: Pose | None = None,
) -> FloorModel:
    """Read a map file and build its floor model (see :func:`read_map` for the arguments)."""
    return build_floor(read_map(path, resolution=resolution, origin=origin), options)
