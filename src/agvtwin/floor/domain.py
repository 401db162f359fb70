"""The words of the floor model, in one place: zones, poses, pixel states, zone geometry.

Conventions (see DESIGN.md): a zone is ``(a, b)`` = (row, column) with row 0 at the top, and the
flat index ``a*m + b`` on an ``n x m`` grid. World coordinates are metres with y up, as in ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from numpy.typing import ArrayLike, NDArray

Zone = tuple[int, int]
"""A zone as ``(a, b)`` = (row, column), row 0 at the top."""


class PixelState(IntEnum):
    """What a pixel of the map says about the floor."""

    FREE = 0
    OCCUPIED = 1
    UNKNOWN = 2


@dataclass(frozen=True)
class Pose:
    """A 2-D pose in the world frame: position in metres, yaw in radians counter-clockwise."""

    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0

    def apply(
        self, local_x: ArrayLike, local_y: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Map points from this pose's local frame into the world frame."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        if isinstance(local_x, float | int) and isinstance(local_y, float | int):  # one point:
            lx, ly = float(local_x), float(local_y)  # the same arithmetic, without numpy's
            return np.float64(self.x + c * lx - s * ly), np.float64(self.y + s * lx + c * ly)
        lx, ly = np.asarray(local_x, dtype=np.float64), np.asarray(local_y, dtype=np.float64)
        return self.x + c * lx - s * ly, self.y + s * lx + c * ly

    def invert(
        self, world_x: ArrayLike, world_y: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Map points from the world frame into this pose's local frame."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        if isinstance(world_x, float | int) and isinstance(world_y, float | int):  # one point
            px, py = float(world_x) - self.x, float(world_y) - self.y
            return np.float64(c * px + s * py), np.float64(-s * px + c * py)
        dx = np.asarray(world_x, dtype=np.float64) - self.x
        dy = np.asarray(world_y, dtype=np.float64) - self.y
        return c * dx + s * dy, -s * dx + c * dy


@dataclass(frozen=True)
class ZoneGeometry:
    """Where the zones lie in the world.

    Attributes:
        rows: number of zone rows ``n``.
        cols: number of zone columns ``m``.
        zone_size: side of a zone in metres.
        corner: world pose of the top-left corner of zone ``(0, 0)``; its yaw is the direction
            of increasing column ``b``; increasing row ``a`` points 90 degrees clockwise of it.
    """

    rows: int
    cols: int
    zone_size: float
    corner: Pose

    def centres(
        self, a: ArrayLike, b: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """World coordinates (metres) of the centres of zones ``(a, b)``."""
        fa = np.asarray(a, dtype=np.float64)
        fb = np.asarray(b, dtype=np.float64)
        return self.corner.apply((fb + 0.5) * self.zone_size, -(fa + 0.5) * self.zone_size)

    def locate(self, x: ArrayLike, y: ArrayLike) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """Zone ``(a, b)`` that contains world points; may lie outside ``rows x cols``."""
        lx, ly = self.corner.invert(x, y)
        return (
            np.floor(-ly / self.zone_size).astype(np.int64),
            np.floor(lx / self.zone_size).astype(np.int64),
        )
