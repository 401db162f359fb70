"""The twin's latest map: range scans fused into the floor map, and the graph regenerated.

The paper's twin "continually creates a new graph model from the latest maps extracted by
AGVs" (section III). :class:`LatestMap` keeps the floor map the graph was first built from as
its prior and marks, per map pixel, when a beam last ended on it. A pixel counts as occupied
while it was seen so within :attr:`LatestMap.forget_after` seconds; a beam that passes through
it clears it at once (the ray-tracing clearing of ROS costmaps), so a pallet taken away or a
person walking on leaves no trace once an AGV looks again. Beams that end on an AGV's own body
(the twin knows where every AGV is) mark nothing: AGVs are the fleet, not obstacles.

:func:`regenerate` zones the latest map on the floor model's own zone grid and returns the new
graph; :func:`~agvtwin.floor.diff.diff_graphs` tells the twin what changed. Zones that were not
free in the original model stay closed (the fleet's vertex set is fixed while it runs).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from agvtwin.floor.graph import FloorGraph
from agvtwin.floor.grid import OccupancyGrid
from agvtwin.floor.model import FloorModel
from agvtwin.floor.zoning import zone_window
from agvtwin.physical.sensor import SAMPLE, RangeSensor, pixel_of

FORGET_AFTER = 30.0
"""Seconds an obstacle pixel stays in the latest map after it was last seen."""


class LatestMap:
    """The floor map with what the AGVs' scanners saw fused in.

    Args:
        floor: the floor model whose map is the prior (its grid, as zoned).
        forget_after: seconds a pixel seen occupied stays so without being seen again.
    """

    def __init__(self, floor: FloorModel, forget_after: float = FORGET_AFTER) -> None:
        self.floor = floor
        self.prior_free = floor.grid.free_mask()
        self.forget_after = forget_after
        self.seen = np.full(self.prior_free.shape, -np.inf)
        self.first = np.full(self.prior_free.shape, np.inf)  # since when it has been seen
        zones = floor.zones
        self.row0, self.col0 = float(zones.row0), float(zones.col0)
        self.resolution = floor.grid.resolution
        self.scans = 0
        self.changes = 0
        """Pixels that turned occupied or free in scans so far (forgetting not counted)."""

    def pixel(
        self, x: NDArray[np.float64], y: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Continuous map pixel ``(row, col)`` of points in the zone grid's frame."""
        return pixel_of(x, y, self.row0, self.col0, self.resolution)

    def fuse(
        self,
        t: float,
        x: NDArray[np.float64],
        y: NDArray[np.float64],
        yaw: NDArray[np.float64],
        ranges: NDArray[np.float64],
        sensor: RangeSensor,
        start: float,
        body: float,
    ) -> None:
        """Fuse one scan of every AGV taken at time ``t`` from poses ``x, y, yaw`` (zone grid
        frame; the AGVs' bodies, of radius ``body``, are masked out)."""
        rows, cols = self.pixel(x, y)
        self.changes += _fuse(
            self.seen, self.prior_free, rows, cols, np.asarray(yaw, np.float64), sensor.angles(),
            np.asarray(ranges, np.float64) / self.resolution, start / self.resolution,
            sensor.range_m / self.resolution, (body + 1.5 * self.resolution) / self.resolution, t,
            self.forget_after, self.first,
        )  # fmt: skip
        self.scans += 1

    def next_expiry(self, t: float) -> float:
        """When the first obstacle pixel seen lately is forgotten (inf: none)."""
        recent = self.seen[self.seen >= t - self.forget_after]
        return float(recent.min()) + self.forget_after if recent.size else np.inf

    def occupied(self, t: float) -> NDArray[np.bool_]:
        """Map pixels occupied at time ``t``: the prior's and the obstacles seen lately."""
        recent: NDArray[np.bool_] = self.seen >= t - self.forget_after
        return ~self.prior_free | recent

    def grid(self, t: float) -> OccupancyGrid:
        """The latest map as a map image (occupied 0, free 255)."""
        levels = np.where(self.occupied(t), 0, 255).astype(np.uint8)
        return self.floor.grid.with_levels(levels)


def first_seen(latest: LatestMap, zone: tuple[int, int], t: float) -> float:
    """When the obstacle that closes ``zone`` at time ``t`` was first seen (inf: none)."""
    zones = latest.floor.zones
    k = zones.zone_px
    r0, c0 = zones.row0 + zone[0] * k, zones.col0 + zone[1] * k
    r_lo, c_lo = max(r0, 0), max(c0, 0)
    window = np.s_[r_lo : max(r0 + k, 0), c_lo : max(c0 + k, 0)]
    recent = latest.seen[window] >= t - latest.forget_after
    return float(latest.first[window][recent].min(initial=np.inf))


def regenerate(latest: LatestMap, t: float) -> FloorGraph:
    """The zone graph of the latest map at time ``t``, on the floor model's zone grid."""
    floor = latest.floor
    zones = floor.zones
    n, m = floor.graph.shape
    now = zone_window(
        latest.grid(t), zones.zone_px, zones.row0, zones.col0, n, m, floor.options.free_fraction
    )
    return floor.graph.with_free(now.free & floor.graph.free)


@njit(cache=True)
def _fuse(
    seen: NDArray[np.float64],
    prior_free: NDArray[np.bool_],
    rows: NDArray[np.float64],
    cols: NDArray[np.float64],
    yaw: NDArray[np.float64],
    angles: NDArray[np.float64],
    ranges: NDArray[np.float64],  # pixels
    first: float,
    reach: float,
    body: float,
    t: float,
    forget: float,
    first_seen: NDArray[np.float64],
) -> int:
    h, w = seen.shape
    changes = 0
    step = SAMPLE
    for i in range(rows.size):
        for k in range(angles.size):
            a = yaw[i] + angles[k]
            dc, dr = np.cos(a) * step, -np.sin(a) * step
            hit = np.isfinite(ranges[i, k])
            # the sample the beam ended on (the sensor samples beams the same way)
            last = round(ranges[i, k] / step) if hit else int(reach / step)
            for s in range(int(first / step), last + 1):
                r, c = rows[i] + dr * s, cols[i] + dc * s
                ri, ci = int(np.floor(r)), int(np.floor(c))
                if ri < 0 or ci < 0 or ri >= h or ci >= w:
                    break
                if not prior_free[ri, ci]:
                    break  # a wall the prior knows: nothing to learn beyond it
                if hit and s == last:
                    on_agv = False
                    for j in range(rows.size):
                        if (rows[j] - r) ** 2 + (cols[j] - c) ** 2 <= body * body:
                            on_agv = True
                            break
                    if not on_agv:
                        if seen[ri, ci] < t - forget:
                            first_seen[ri, ci] = t
                            changes += 1
                        seen[ri, ci] = t
                else:
                    if seen[ri, ci] >= t - forget:
                        changes += 1
                    seen[ri, ci] = -np.inf
    return changes
