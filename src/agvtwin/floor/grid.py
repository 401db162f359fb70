"""The occupancy grid: what a map image says about every pixel of the floor.

A grid keeps the image's own 8-bit grey levels and two cut points instead of a converted copy:
converting 64 million pixels through a look-up table costs ten times more than reading them,
and every later step (zoning, drawing) only ever asks "is this pixel free?", which is one
comparison against ``free_min``. Levels run the ROS way: 255 is surely free (white), 0 is surely
occupied (black), and values between the cut points are unknown.

Coordinates: pixel ``(row, col)`` has row 0 at the top of the image. World coordinates are in
metres with y up, as in ROS: ``origin`` is the world pose of the lower-left corner of the image.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from agvtwin.floor.domain import PixelState, Pose

# Levels used when a reader has to build its own image (MovingAI maps, colour or raw ROS maps).
LEVEL_FREE = 255
LEVEL_UNKNOWN = 128
LEVEL_OCCUPIED = 0
CANONICAL_FREE_MIN = 192
CANONICAL_OCCUPIED_MAX = 63


@dataclass(frozen=True, eq=False)
class OccupancyGrid:
    """A map of the floor, one grey level per pixel.

    Attributes:
        levels: ``(height, width)`` uint8 array, row 0 at the top; 255 surely free, 0 occupied.
        free_min: a pixel is free when its level is at least this.
        occupied_max: a pixel is occupied when its level is at most this; levels strictly
            between ``occupied_max`` and ``free_min`` are unknown.
        resolution: metres per pixel.
        origin: world pose of the lower-left corner of the image (ROS map_server convention).
        source: where the map came from, for messages.
        cells_are_zones: True for maps whose cells already are the planning grid (MovingAI
            ``.map``): zoning then keeps the map's own indices instead of cropping to the floor.
    """

    levels: NDArray[np.uint8]
    free_min: int = CANONICAL_FREE_MIN
    occupied_max: int = CANONICAL_OCCUPIED_MAX
    resolution: float = 1.0
    origin: Pose = Pose()
    source: str = "<memory>"
    cells_are_zones: bool = False

    @property
    def height(self) -> int:
        """Number of pixel rows."""
        return int(self.levels.shape[0])

    @property
    def width(self) -> int:
        """Number of pixel columns."""
        return int(self.levels.shape[1])

    @property
    def unknown_level(self) -> int:
        """A level that reads as unknown (occupied when the cut points leave no unknown level):
        what a resampled map shows where it has no data."""
        if self.occupied_max + 1 < self.free_min:
            return (self.occupied_max + self.free_min) // 2
        return LEVEL_OCCUPIED

    def free_mask(self) -> NDArray[np.bool_]:
        """Boolean image, True where the pixel is free."""
        return self.levels >= self.free_min

    def states(self) -> NDArray[np.uint8]:
        """The :class:`PixelState` of every pixel (a full-size array: for drawing and tests)."""
        return classify(self.levels, self.free_min, self.occupied_max)

    def pixel_to_world(
        self, row: ArrayLike, col: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """World coordinates of continuous pixel coordinates (edges at integers).

        The centre of pixel ``(r, c)`` is at ``(r + 0.5, c + 0.5)``.
        """
        local_x = np.asarray(col, dtype=np.float64) * self.resolution
        local_y = (self.height - np.asarray(row, dtype=np.float64)) * self.resolution
        return self.origin.apply(local_x, local_y)

    def world_to_pixel(
        self, x: ArrayLike, y: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Continuous pixel coordinates ``(row, col)`` of world points; inverse of the above."""
        local_x, local_y = self.origin.invert(x, y)
        return self.height - local_y / self.resolution, local_x / self.resolution

    def with_levels(self, levels: NDArray[np.uint8], origin: Pose | None = None) -> OccupancyGrid:
        """The same map with other levels (and optionally another origin), same cut points."""
        return replace(self, levels=levels, origin=self.origin if origin is None else origin)


def classify(levels: NDArray[np.uint8], free_min: int, occupied_max: int) -> NDArray[np.uint8]:
    """The :class:`PixelState` of grey levels, given the cut points."""
    out = np.full(levels.shape, PixelState.UNKNOWN, dtype=np.uint8)
    out[levels >= free_min] = PixelState.FREE
    out[levels <= occupied_max] = PixelState.OCCUPIED
    return out


def canonical_levels(states: NDArray[np.uint8]) -> NDArray[np.uint8]:
    """Grey levels for an array of :class:`PixelState` codes, to match the canonical cut points."""
    lut = np.array([LEVEL_FREE, LEVEL_OCCUPIED, LEVEL_UNKNOWN], dtype=np.uint8)
    return lut[states]


def grid_from_free(
    free: NDArray[np.bool_],
    resolution: float = 1.0,
    origin: Pose = Pose(),
    source: str = "<memory>",
    cells_are_zones: bool = False,
) -> OccupancyGrid:
    """An occupancy grid from a boolean image (True = free, False = occupied)."""
    levels = np.where(free, np.uint8(LEVEL_FREE), np.uint8(LEVEL_OCCUPIED)).astype(np.uint8)
    return OccupancyGrid(
        levels, resolution=resolution, origin=origin, source=source, cells_are_zones=cells_are_zones
    )
