"""The AGVs' range sensor: a planar laser scanner, simulated by ray casting.

Each AGV carries a scanner at its centre that sends ``rays`` beams spread evenly over its field
of view around the heading and reports, per beam, the distance to the first occupied cell of
the *true* floor (walls, pallets, people and the other AGVs), or ``inf`` when nothing is within
range (as ROS ``LaserScan`` does). The twin fuses these scans into its latest map
(:mod:`agvtwin.twin.mapping`).

Cells are addressed like a map image: row 0 at the top, ``(row, col)`` continuous pixel
coordinates with cell edges at integers; a heading ``yaw`` points along ``(cos, -sin)`` in
``(col, row)``, i.e. counter-clockwise with rows growing downwards.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray

from agvtwin.errors import ParameterError

SAMPLE = 0.5
"""Cells between the samples along a beam (half a cell: no cell is jumped over diagonally by
more than a corner). The twin's map fusion walks beams with the same samples."""


@dataclass(frozen=True)
class RangeScan:
    """One scan of every AGV's sensor at time ``t``: the AGVs' poses (x, y in the zone grid's
    frame, metres) and ``ranges`` ``(n, rays)`` in metres (``inf``: no return)."""

    t: float
    x: NDArray[np.float64]
    y: NDArray[np.float64]
    yaw: NDArray[np.float64]
    ranges: NDArray[np.float64]


@dataclass(frozen=True)
class RangeSensor:
    """A scanner's parameters.

    Attributes:
        range_m: how far it sees, metres.
        fov_deg: its field of view, degrees around the heading (360: all round).
        rays: beams per scan.
        period: seconds between scans.
    """

    range_m: float = 5.0
    fov_deg: float = 270.0
    rays: int = 91
    period: float = 0.5

    def __post_init__(self) -> None:
        if not self.range_m > 0:
            raise ParameterError(f"sensor range must be > 0 m, got {self.range_m}")
        if not 0 < self.fov_deg <= 360:
            raise ParameterError(
                f"sensor field of view must be in (0, 360] deg, got {self.fov_deg}"
            )
        if self.rays < 1:
            raise ParameterError(f"a sensor needs at least one ray, got {self.rays}")
        if not self.period > 0:
            raise ParameterError(f"sensor period must be > 0 s, got {self.period}")

    def angles(self) -> NDArray[np.float64]:
        """Beam directions relative to the heading, radians (left to right is not implied)."""
        fov = math.radians(self.fov_deg)
        if self.rays == 1:
            return np.zeros(1)
        if self.fov_deg >= 360:  # all round: no beam twice
            return np.linspace(-math.pi, math.pi, self.rays, endpoint=False)
        return np.linspace(-fov / 2, fov / 2, self.rays)


def pixel_of(
    x: NDArray[np.float64], y: NDArray[np.float64], row0: float, col0: float, resolution: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Continuous map pixel ``(row, col)`` of points in a zone grid's frame (x along columns, y
    against rows, origin at map pixel ``(row0, col0)``)."""
    return row0 - np.asarray(y) / resolution, col0 + np.asarray(x) / resolution


def scan(
    occupied: NDArray[np.bool_],
    row: NDArray[np.float64],
    col: NDArray[np.float64],
    yaw: NDArray[np.float64],
    resolution: float,
    sensor: RangeSensor,
    start: float = 0.0,
) -> NDArray[np.float64]:
    """Ranges (metres from the scanner, ``inf``: no return) of every beam, ``(n, rays)``.

    Beams start ``start`` metres out (an AGV does not see its own body) and end at the range
    or the edge of the map (no return there: outside the map nothing is known).

    Args:
        occupied: the true floor, True where a cell stops a beam.
        row, col: each scanner's position in continuous pixel coordinates.
        yaw: each scanner's heading (see the module docstring for the frame).
        resolution: metres per cell.
        sensor: the scanners' parameters.
    """
    out = np.full((np.asarray(row).size, sensor.rays), np.inf)
    _cast(
        occupied, np.asarray(row, np.float64), np.asarray(col, np.float64),
        np.asarray(yaw, np.float64), sensor.angles(), start / resolution,
        sensor.range_m / resolution, resolution, out,
    )  # fmt: skip
    return out


@njit(cache=True)
def _cast(
    occupied: NDArray[np.bool_],
    row: NDArray[np.float64],
    col: NDArray[np.float64],
    yaw: NDArray[np.float64],
    angles: NDArray[np.float64],
    first: float,
    reach: float,
    resolution: float,
    out: NDArray[np.float64],
) -> None:
    h, w = occupied.shape
    step = SAMPLE
    samples = int(reach / step)
    for i in range(row.size):
        for k in range(angles.size):
            a = yaw[i] + angles[k]
            dc, dr = np.cos(a) * step, -np.sin(a) * step
            for s in range(int(first / step), samples + 1):
                r, c = row[i] + dr * s, col[i] + dc * s
                ri, ci = int(np.floor(r)), int(np.floor(c))
                if ri < 0 or ci < 0 or ri >= h or ci >= w:
                    break
                if occupied[ri, ci]:
                    out[i, k] = s * step * resolution
                    break
