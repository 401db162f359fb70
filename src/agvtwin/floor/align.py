"""Aligning the zone grid with the walls of a map that was scanned at an angle.

A map recorded by an AGV is rarely square to the building: the AWS warehouse map is a few
degrees off. Zones cut along the image axes then break every aisle into half-blocked zones.
:func:`dominant_angle` finds the direction of the walls; :func:`rotate_grid` resamples the map in
a frame turned by that angle, keeping world coordinates exact.

The angle search is the projection-profile method used to deskew scanned documents: project the
wall pixels onto the normal of a candidate direction; when the direction matches the walls, many
pixels fall on few lines and the histogram is sharp. Walls at right angles count together, so
the answer lies in (-45, 45] degrees. It looks at whole walls, not local gradients, so pixel
staircases do not bias it towards the image axes.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from agvtwin.floor.domain import Pose
from agvtwin.floor.grid import OccupancyGrid

_MAX_POINTS = 200_000
MIN_GAIN = 1.5
"""How much sharper walls must be at the found angle than along the image axes to rotate."""


def wall_pixels(grid: OccupancyGrid) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Coordinates ``(x, y)`` in pixels (x right, y up) of occupied pixels next to free ones."""
    occupied = grid.levels <= grid.occupied_max
    free = grid.levels >= grid.free_min
    near_free = np.zeros_like(free)
    near_free[1:, :] |= free[:-1, :]
    near_free[:-1, :] |= free[1:, :]
    near_free[:, 1:] |= free[:, :-1]
    near_free[:, :-1] |= free[:, 1:]
    rows, cols = np.nonzero(occupied & near_free)
    if rows.size > _MAX_POINTS:  # a fixed stride keeps the answer deterministic
        step = rows.size // _MAX_POINTS + 1
        rows, cols = rows[::step], cols[::step]
    return cols.astype(np.float64), -rows.astype(np.float64)


def _sharpness(x: NDArray[np.float64], y: NDArray[np.float64], theta: float) -> float:
    """How concentrated the wall pixels are on lines at angle theta and theta + 90 degrees."""
    c, s = math.cos(theta), math.sin(theta)
    score = 0.0
    for proj in (-x * s + y * c, x * c + y * s):
        counts = np.bincount(np.floor(proj - proj.min()).astype(np.int64))
        score += float(np.dot(counts, counts))
    return score


def dominant_angle(grid: OccupancyGrid) -> float:
    """The direction of the map's walls in radians, in (-pi/4, pi/4], counter-clockwise.

    Returns 0.0 when the image axes serve as well: for a map without walls next to free space,
    or when no direction makes the walls clearly sharper (by :data:`MIN_GAIN`) than the axes do,
    as on maps with walls in many directions.
    """
    x, y = wall_pixels(grid)
    if x.size < 2:
        return 0.0
    best, best_score = 0.0, 0.0
    # Coarse to fine: 1 degree over the whole quarter turn, then 0.1 and 0.01 degrees around it.
    for span, step in ((45.0, 1.0), (1.0, 0.1), (0.1, 0.01)):
        centre = math.degrees(best)
        count = round(span / step)
        candidates = [centre + i * step for i in range(-count, count + 1)]
        scores = [_sharpness(x, y, math.radians(d)) for d in candidates]
        best, best_score = math.radians(candidates[int(np.argmax(scores))]), max(scores)
    if best_score < MIN_GAIN * _sharpness(x, y, 0.0):
        return 0.0
    deg = (math.degrees(best) + 45.0) % 90.0 - 45.0  # fold into [-45, 45)
    if deg == -45.0:
        deg = 45.0
    return math.radians(round(deg, 2))


def rotate_grid(grid: OccupancyGrid, theta: float) -> OccupancyGrid:
    """The map resampled in a frame turned by ``theta`` radians, so walls at theta are square.

    The new image covers the whole old one; pixels outside it are unknown. The new origin carries
    the rotation (its yaw grows by theta), so every world coordinate stays where it was.
    Resampling is nearest-neighbour: pixel states are categories, not intensities.
    """
    if theta == 0.0:
        return grid
    res, h, w = grid.resolution, grid.height, grid.width
    c, s = math.cos(theta), math.sin(theta)
    # Old image corners, in the rotated frame before translation.
    corners = np.array([[0, 0], [w, 0], [0, h], [w, h]], dtype=np.float64) * res
    qx = c * corners[:, 0] + s * corners[:, 1]
    qy = -s * corners[:, 0] + c * corners[:, 1]
    tx_new, ty_new = qx.min(), qy.min()
    new_w = max(1, math.ceil((qx.max() - tx_new) / res - 1e-6))
    new_h = max(1, math.ceil((qy.max() - ty_new) / res - 1e-6))
    # Translation t of the new frame's origin, in the old local frame: t = R(theta) (tx, ty).
    t_x, t_y = c * tx_new - s * ty_new, s * tx_new + c * ty_new

    def old_index(r_new: float, c_new: float) -> NDArray[np.float64]:
        """Old (row, col) index coordinates of a new pixel's centre."""
        xn, yn = (c_new + 0.5) * res, (new_h - r_new - 0.5) * res
        xo, yo = c * xn - s * yn + t_x, s * xn + c * yn + t_y
        return np.array([h - 0.5 - yo / res, xo / res - 0.5])

    base = old_index(0.0, 0.0)
    matrix = np.stack([old_index(1.0, 0.0) - base, old_index(0.0, 1.0) - base], axis=1)
    outside = grid.unknown_level
    levels = ndimage.affine_transform(
        grid.levels,
        matrix,
        offset=base,
        output_shape=(new_h, new_w),
        order=0,
        mode="constant",
        cval=outside,
    )
    ox, oy = grid.origin.apply(np.float64(t_x), np.float64(t_y))
    origin = Pose(float(ox), float(oy), grid.origin.yaw + theta)
    return OccupancyGrid(
        levels.astype(np.uint8),
        grid.free_min,
        grid.occupied_max,
        res,
        origin,
        grid.source,
        cells_are_zones=False,
    )
