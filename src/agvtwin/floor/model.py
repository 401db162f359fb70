"""The floor model pipeline: map -> (aligned) zones -> components -> graph of eq. (1).

This is the one place where the steps of section IV.A-B are put together, for the CLI, the
benchmarks and (later) the twin, which regenerates the model from every new map.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from agvtwin.errors import ParameterError
from agvtwin.floor.align import dominant_angle, rotate_grid
from agvtwin.floor.components import Components, components, keep_largest
from agvtwin.floor.domain import Pose
from agvtwin.floor.graph import FloorGraph, build_graph, check_wait
from agvtwin.floor.grid import OccupancyGrid
from agvtwin.floor.readers import read_map
from agvtwin.floor.zoning import (
    ZoneGrid,
    best_phase,
    check_free_fraction,
    crop_to_free,
    crops,
    zone_grid,
    zone_pixels,
    zone_window,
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
            "zone_size": round(self.zones.zone_size, 9),  # 0.35, not 0.35000000000000003
            "zone_px": self.zones.zone_px,
            "resolution": self.grid.resolution,
            "free_fraction": self.options.free_fraction,
            "wait": self.graph.wait,
            "angle_deg": self.angle_deg,
            "corner": [
                round(self.zones.geometry.corner.x, 9),
                round(self.zones.geometry.corner.y, 9),
                round(self.zones.geometry.corner.yaw, 9),
            ],
        }


def build_floor(grid: OccupancyGrid, options: FloorOptions = FloorOptions()) -> FloorModel:
    """Zone a map and build its graph model.

    Raises:
        ParameterError: for a bad option value.
        EmptyFloorError: if no zone is free.
    """
    # Check every option before the expensive steps.
    k = zone_pixels(options.zone_size, grid.resolution, grid.levels.shape)
    check_free_fraction(options.free_fraction)
    check_wait(options.wait)
    phase = (0, 0)
    angle = 0.0
    if options.align and not grid.cells_are_zones:  # MovingAI cells stay the planning grid
        angle = dominant_angle(grid)
        grid = rotate_grid(grid, angle)
        phase = best_phase(grid, k)
    zones = zone_grid(grid, options.zone_size, options.free_fraction, options.crop, phase)
    comps = components(zones.free)
    if options.largest_component and comps.count > 1:
        zones = replace(zones, free=keep_largest(zones.free))
        zones = crop_to_free(grid, zones) if crops(grid, options.crop) else zones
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


def rebuild_floor(grid: OccupancyGrid, previous: FloorModel) -> FloorModel:
    """The model of a newer map of the same floor, on exactly the previous model's zones.

    The twin regenerates the graph from every new map (paper, section IV.C). Zoning the new map
    afresh could move the crop or the lattice; this keeps the previous zone grid (its rotation,
    lattice and window) so that :func:`~agvtwin.floor.diff.diff_graphs` compares zone by zone.

    Raises:
        ParameterError: if the new map's resolution or frame differs from the previous one's.
    """
    options = previous.options
    grid = rotate_grid(grid, math.radians(previous.angle_deg))
    old = previous.grid
    if not math.isclose(grid.resolution, old.resolution, rel_tol=1e-9):
        raise ParameterError(
            f"{grid.source}: resolution {grid.resolution} m differs from the previous map's "
            f"{old.resolution} m; build a new floor model instead"
        )
    if not math.isclose(grid.origin.yaw, old.origin.yaw, abs_tol=1e-9):
        raise ParameterError(f"{grid.source}: the map frame is turned against the previous map's")
    corner = previous.zones.geometry.corner
    r, c = grid.world_to_pixel(corner.x, corner.y)
    n, m = previous.graph.shape
    zones = zone_window(
        grid,
        previous.zones.zone_px,
        round(float(r)),
        round(float(c)),
        n,
        m,
        options.free_fraction,
    )
    if options.largest_component:
        zones = replace(zones, free=keep_largest(zones.free))
    zones = replace(zones, geometry=previous.zones.geometry)
    comps = components(zones.free)
    graph = build_graph(zones.free, zones.geometry, options.wait)
    return FloorModel(grid, zones, comps, graph, previous.angle_deg, options)
