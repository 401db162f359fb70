"""Cutting the floor into square zones (the paper's Fig. 2).

A zone is free only when an AGV can stand in it: at least ``free_fraction`` of its pixels must be
free, and unknown pixels count as occupied. Zone ``(a, b)`` is row ``a`` (from the top) and
column ``b``. The zone lattice starts at the image's top-left pixel, shifted by ``phase`` pixels,
and the result is cropped to the bounding rectangle of the free zones (the floor's covering
rectangle of section IV.B); MovingAI maps keep their own cells as zones, uncropped.

This is a memory-bound job over up to 10^8 pixels, so every step is a whole-array reduction:
the minimum over each band of ``k`` image rows, then over each run of ``k`` columns.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from agvtwin.errors import EmptyFloorError, ParameterError
from agvtwin.floor.domain import Pose, ZoneGeometry
from agvtwin.floor.grid import OccupancyGrid

CHUNK_ZONE_ROWS = 64


@dataclass(frozen=True, eq=False)
class ZoneGrid:
    """The zones of a floor: which are free, and where they lie in the map image.

    Attributes:
        free: ``(n, m)`` boolean array, True for free zones.
        zone_px: side of a zone in map pixels.
        row0: pixel row of the top edge of zone row 0 (negative when the lattice is shifted).
        col0: pixel column of the left edge of zone column 0.
        geometry: the zones in world coordinates.
    """

    free: NDArray[np.bool_]
    zone_px: int
    row0: int
    col0: int
    geometry: ZoneGeometry

    @property
    def zone_size(self) -> float:
        """Side of a zone in metres."""
        return self.geometry.zone_size


def zone_pixels(
    zone_size: float, resolution: float, image_shape: tuple[int, ...] | None = None
) -> int:
    """Whole pixels per zone side for a zone size in metres.

    A zone that is not a whole number of pixels is rounded to the nearest one, and the effective
    zone size (``zone_px * resolution``) is what the floor model reports.

    Raises:
        ParameterError: if the zone size is not positive, smaller than one pixel, or (given the
            image's shape) larger than the whole map.
    """
    if not (isinstance(zone_size, (int, float)) and math.isfinite(zone_size) and zone_size > 0):
        raise ParameterError(
            f"zone size (--zone-size) must be a positive number of metres, got {zone_size}"
        )
    ratio = zone_size / resolution
    if ratio < 1 - 1e-9:
        raise ParameterError(
            f"zone size {zone_size} m is smaller than one pixel of this map ({resolution} m); "
            f"use --zone-size {resolution} or more"
        )
    k = max(1, round(ratio))
    if image_shape is not None and k > max(image_shape[:2]):
        h, w = image_shape[:2]
        raise ParameterError(
            f"zone size {zone_size} m is larger than the whole map ({w * resolution:g} m x "
            f"{h * resolution:g} m); use a smaller --zone-size"
        )
    return k


def zone_grid(
    grid: OccupancyGrid,
    zone_size: float = 1.0,
    free_fraction: float = 1.0,
    crop: bool | None = None,
    phase: tuple[int, int] = (0, 0),
) -> ZoneGrid:
    """Cut a map into zones and mark each free or not.

    Args:
        grid: the map.
        zone_size: zone side in metres (rounded to whole pixels, see :func:`zone_pixels`).
        free_fraction: share of a zone's pixels that must be free for the zone to be free.
        crop: crop to the free zones' bounding rectangle; default: yes, except for maps whose
            cells are zones already (MovingAI).
        phase: pixel offset ``(rows, cols)`` of the zone lattice, each in ``[0, zone_px)``.

    Raises:
        ParameterError: for a bad zone size, fraction or phase.
        EmptyFloorError: if no zone is free.
    """
    k = zone_pixels(zone_size, grid.resolution, grid.levels.shape)
    check_free_fraction(free_fraction)
    if not all(0 <= p < k for p in phase):
        raise ParameterError(f"phase {phase} must lie in [0, {k}) pixels")
    if free_fraction >= 1.0:
        free = _all_free_zones(grid.levels, grid.free_min, k, phase)
    else:
        free = _mostly_free_zones(grid.free_mask(), k, phase, free_fraction)
    row0 = phase[0] - k if phase[0] else 0
    col0 = phase[1] - k if phase[1] else 0
    if not free.any():
        raise EmptyFloorError(
            f"{grid.source}: no free zone at zone size {k * grid.resolution:g} m and free "
            f"fraction {free_fraction:g}; try a smaller --zone-size or a lower --free-fraction"
        )
    zones = make_zone_grid(grid, free, k, row0, col0)
    return crop_to_free(grid, zones) if crops(grid, crop) else zones


def crops(grid: OccupancyGrid, crop: bool | None) -> bool:
    """Whether zoning crops to the free zones: by default yes, except for maps whose cells are
    zones already (MovingAI), which keep their own indices."""
    return not grid.cells_are_zones if crop is None else crop


def check_free_fraction(free_fraction: float) -> None:
    """Raise :class:`ParameterError` unless the fraction lies in (0, 1]."""
    if not 0 < free_fraction <= 1:
        raise ParameterError(
            f"free fraction (--free-fraction) must be in (0, 1], got {free_fraction}"
        )


def crop_to_free(grid: OccupancyGrid, zones: ZoneGrid) -> ZoneGrid:
    """The zones cut down to the bounding rectangle of the free ones."""
    rows = np.flatnonzero(zones.free.any(axis=1))
    cols = np.flatnonzero(zones.free.any(axis=0))
    if not rows.size:
        return zones
    free = zones.free[rows[0] : rows[-1] + 1, cols[0] : cols[-1] + 1]
    k = zones.zone_px
    return make_zone_grid(
        grid, free, k, zones.row0 + int(rows[0]) * k, zones.col0 + int(cols[0]) * k
    )


def make_zone_grid(
    grid: OccupancyGrid, free: NDArray[np.bool_], k: int, row0: int, col0: int
) -> ZoneGrid:
    """A :class:`ZoneGrid` whose zone ``(0, 0)`` has its top-left corner at pixel (row0, col0)."""
    cx, cy = grid.pixel_to_world(np.float64(row0), np.float64(col0))
    corner = Pose(float(cx), float(cy), grid.origin.yaw)
    geometry = ZoneGeometry(int(free.shape[0]), int(free.shape[1]), k * grid.resolution, corner)
    return ZoneGrid(np.ascontiguousarray(free), k, row0, col0, geometry)


def _lattice(length: int, k: int, phase: int) -> tuple[int, int, int, int]:
    """Zones along one axis: (zone count, first whole zone's index, its first pixel, whole zones).

    Boundaries lie at ``phase + j*k``; a partial zone before ``phase`` or at the end counts.
    """
    lead = 1 if phase else 0
    whole = max(0, (length - phase) // k)
    total = lead + math.ceil(max(0, length - phase) / k)
    return total, lead, phase, whole


def _all_free_zones(
    levels: NDArray[np.uint8], free_min: int, k: int, phase: tuple[int, int]
) -> NDArray[np.bool_]:
    """Zones whose every pixel is free: the block minimum of the levels is free.

    Partial zones at the edges of the image are never wholly free, so only whole zones are
    reduced and the partial ones stay False.
    """
    n, lead_r, start_r, whole_r = _lattice(levels.shape[0], k, phase[0])
    m, lead_c, start_c, whole_c = _lattice(levels.shape[1], k, phase[1])
    free = np.zeros((n, m), dtype=bool)
    if whole_r and whole_c:
        block = levels[start_r : start_r + whole_r * k, start_c : start_c + whole_c * k]
        free[lead_r : lead_r + whole_r, lead_c : lead_c + whole_c] = (
            np.asarray(block_reduce(block, k, np.minimum)) >= free_min
        )
    return free


def _mostly_free_zones(
    mask: NDArray[np.bool_], k: int, phase: tuple[int, int], fraction: float
) -> NDArray[np.bool_]:
    """Zones with at least ``fraction`` of their pixels free; pixels off the image are not."""
    n, _, _, _ = _lattice(mask.shape[0], k, phase[0])
    m, _, _, _ = _lattice(mask.shape[1], k, phase[1])
    top = (k - phase[0]) % k
    left = (k - phase[1]) % k
    padded = np.zeros((n * k, m * k), dtype=np.uint8)
    padded[top : top + mask.shape[0], left : left + mask.shape[1]] = mask
    counts = block_reduce(padded, k, np.add, dtype=np.uint32)
    need = max(1, math.ceil(fraction * k * k - 1e-9))  # a free zone has at least one free pixel
    return np.asarray(counts >= need, dtype=np.bool_)


def block_reduce(
    image: NDArray[Any], k: int, ufunc: np.ufunc, dtype: type | None = None
) -> NDArray[Any]:
    """Reduce every ``k x k`` block of an image whose sides are multiples of ``k``.

    The image is taken in chunks of :data:`CHUNK_ZONE_ROWS` zone rows, so that the row-reduced
    chunk is still in the CPU cache when its columns are reduced.
    """
    if k == 1:
        return image if dtype is None else np.asarray(image, dtype=dtype)
    n, m = image.shape[0] // k, image.shape[1] // k
    out = np.empty((n, m), dtype=dtype or image.dtype)
    for a0 in range(0, n, CHUNK_ZONE_ROWS):
        a1 = min(n, a0 + CHUNK_ZONE_ROWS)
        out[a0:a1] = _reduce_columns(
            _reduce_rows(image[a0 * k : a1 * k], k, ufunc, dtype), k, ufunc
        )
    return out


def _reduce_rows(
    image: NDArray[Any], k: int, ufunc: np.ufunc, dtype: type | None = None
) -> NDArray[Any]:
    """Combine each band of ``k`` whole rows: one vectorised pass over the image."""
    h, w = image.shape
    return np.asarray(ufunc.reduce(image.reshape(h // k, k, w), axis=1, dtype=dtype))


def _reduce_columns(bands: NDArray[Any], k: int, ufunc: np.ufunc) -> NDArray[Any]:
    """Combine each run of ``k`` columns by ``k`` strided passes over a small array.

    This is several times faster than reducing a short innermost axis of length ``k``.
    """
    out = np.ascontiguousarray(bands[:, 0::k])
    for j in range(1, k):
        ufunc(out, bands[:, j::k], out=out)
    return out


def best_phase(grid: OccupancyGrid, k: int) -> tuple[int, int]:
    """The lattice offset ``(rows, cols)`` that gives the most wholly free zones.

    A running minimum over every ``k x k`` window (two 1-D passes over the image) gives each
    possible zone's minimum at once; every offset then only samples it with stride ``k``, so the
    exhaustive search over all ``k^2`` offsets costs about one more pass. Ties go to the
    smallest offset.
    """
    if k == 1:
        return (0, 0)
    window = ndimage.minimum_filter1d(grid.levels, k, axis=0, mode="nearest")
    window = ndimage.minimum_filter1d(window, k, axis=1, mode="nearest")
    centre = k // 2  # window[r, c] is the minimum over rows r-k//2 .. r-k//2+k-1, same for c
    height, width = grid.levels.shape
    best, best_count = (0, 0), -1
    for pr in range(k):
        whole_r = (height - pr) // k
        for pc in range(k):
            whole_c = (width - pc) // k
            if whole_r == 0 or whole_c == 0:
                continue
            zones = window[
                pr + centre : pr + centre + whole_r * k : k,
                pc + centre : pc + centre + whole_c * k : k,
            ]
            count = int(np.count_nonzero(zones >= grid.free_min))
            if count > best_count:
                best, best_count = (pr, pc), count
    return best


def zone_window(
    grid: OccupancyGrid,
    k: int,
    row0: int,
    col0: int,
    rows: int,
    cols: int,
    free_fraction: float = 1.0,
) -> ZoneGrid:
    """Zones of ``k`` pixels on a given lattice window: ``rows x cols`` zones from pixel
    ``(row0, col0)``, which may reach past the image (zones there are not free).

    This is how a newer map of the same floor is zoned exactly like an older one, so that the two
    graphs can be compared zone by zone.
    """
    phase = (row0 % k, col0 % k)
    if free_fraction >= 1.0:
        full = _all_free_zones(grid.levels, grid.free_min, k, phase)
    else:
        full = _mostly_free_zones(grid.free_mask(), k, phase, free_fraction)
    # Zone (0, 0) of `full` starts at pixel phase - k (or 0 when the phase is 0).
    first_r = (row0 - (phase[0] - k if phase[0] else 0)) // k
    first_c = (col0 - (phase[1] - k if phase[1] else 0)) // k
    free = np.zeros((rows, cols), dtype=bool)
    r_lo, r_hi = max(first_r, 0), min(first_r + rows, full.shape[0])
    c_lo, c_hi = max(first_c, 0), min(first_c + cols, full.shape[1])
    if r_lo < r_hi and c_lo < c_hi:
        free[r_lo - first_r : r_hi - first_r, c_lo - first_c : c_hi - first_c] = full[
            r_lo:r_hi, c_lo:c_hi
        ]
    return make_zone_grid(grid, free, k, row0, col0)
