"""The physical layer's fast safety action, and the contact check that proves it works.

:func:`safety_stops` is what an AGV's protective field does, whatever its plan says: an AGV
that drives (or is told to) brakes when another AGV is in front of it, in a lane as wide as
two footprints that bends with the AGV's current turn, closer than its braking distance plus
a safety gap; the same field stops it for other obstacles (pallets, people), given as
:class:`Discs`. :func:`contacts` counts pairs of AGVs whose footprints overlap (a collision),
:func:`obstacle_contacts` AGVs that touch an obstacle. The AGV checks bucket the fleet into a
grid of cells as large as the longest safety reach, so that each AGV is checked against its
neighbours only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray

from agvtwin.physical.model import AgvParams, FleetState


@dataclass(frozen=True)
class Discs:
    """Obstacles other than AGVs, each a disc (a pallet is covered by a few)."""

    x: NDArray[np.float64]
    y: NDArray[np.float64]
    r: NDArray[np.float64]

    @staticmethod
    def none() -> Discs:
        """No obstacles."""
        return Discs(np.zeros(0), np.zeros(0), np.zeros(0))

    @property
    def size(self) -> int:
        """Number of discs."""
        return int(self.x.size)


def safety_stops(
    state: FleetState,
    commanded: NDArray[np.float64],
    params: AgvParams,
    dt: float,
    curvature: NDArray[np.float64] | None = None,
    obstacles: Discs | None = None,
) -> NDArray[np.bool_]:
    """AGVs that must brake now: moving (or told to move) with another AGV in the way.

    The way is the path the AGV will sweep before it could stand: what it covers in this step
    of ``dt`` seconds, its braking distance after that and the safety gap, along the
    ``curvature`` it is told to drive (0: straight on), as wide as two footprints. Real AGVs
    switch their protective fields with the commanded motion in the same way.
    """
    vmax = params.max_speed
    reach = 2 * params.footprint_radius + params.safety_gap
    reach += vmax * dt + vmax**2 / (2 * params.brake_deceleration)
    stop = np.zeros(state.size, dtype=np.bool_)
    bend = np.zeros(state.size) if curvature is None else np.asarray(curvature, np.float64)
    if state.size:
        _ahead(
            state.x, state.y, state.yaw, state.v, bend, np.asarray(commanded, dtype=np.float64),
            params.footprint_radius, params.safety_gap, params.brake_deceleration,
            params.acceleration, dt, reach, stop,
        )  # fmt: skip
        if obstacles is not None and obstacles.size:
            _ahead_of_discs(
                state.x, state.y, state.yaw, state.v, bend,
                np.asarray(commanded, dtype=np.float64), params.footprint_radius,
                params.safety_gap, params.brake_deceleration, params.acceleration, dt,
                obstacles.x, obstacles.y, obstacles.r, stop,
            )  # fmt: skip
    return stop


def obstacle_contacts(state: FleetState, params: AgvParams, obstacles: Discs) -> int:
    """AGVs whose footprint overlaps an obstacle (by more than a micrometre)."""
    if not (state.size and obstacles.size):
        return 0
    dx = state.x[:, None] - obstacles.x[None, :]
    dy = state.y[:, None] - obstacles.y[None, :]
    touch = np.hypot(dx, dy) < params.footprint_radius + obstacles.r[None, :] - 1e-6
    return int(touch.any(axis=1).sum())


def contacts(state: FleetState, params: AgvParams) -> int:
    """Pairs of AGVs whose footprints overlap (by more than a micrometre)."""
    if state.size < 2:
        return 0
    return int(_overlaps(state.x, state.y, params.footprint_radius))


@njit(cache=True)
def _buckets(
    x: NDArray[np.float64], y: NDArray[np.float64], cell: float
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64], NDArray[np.int64], int, int]:
    """Linked lists of AGVs per grid cell: ``head[c]``, ``nxt[i]``, each AGV's cell column and
    row, and the grid's width and height."""
    n = x.size
    x0, y0 = x.min(), y.min()
    cx = ((x - x0) / cell).astype(np.int64)
    cy = ((y - y0) / cell).astype(np.int64)
    w, h = cx.max() + 1, cy.max() + 1
    head = np.full(w * h, -1, dtype=np.int64)
    nxt = np.full(n, -1, dtype=np.int64)
    for i in range(n):
        c = cy[i] * w + cx[i]
        nxt[i] = head[c]
        head[c] = i
    return head, nxt, cx, cy, w, h


@njit(cache=True)
def _ahead(
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    yaw: NDArray[np.float64],
    v: NDArray[np.float64],
    bend: NDArray[np.float64],
    commanded: NDArray[np.float64],
    radius: float,
    gap: float,
    brake: float,
    acceleration: float,
    dt: float,
    reach: float,
    stop: NDArray[np.bool_],
) -> None:
    head, nxt, cx, cy, w, h = _buckets(x, y, reach)
    for i in range(x.size):
        if v[i] <= 1e-9 and commanded[i] <= 0.0:
            continue  # standing and staying: nothing to brake for
        sweep = _sweep(v[i], commanded[i], gap, brake, acceleration, dt)
        k = bend[i]
        for gy in range(max(0, cy[i] - 1), min(h, cy[i] + 2)):
            for gx in range(max(0, cx[i] - 1), min(w, cx[i] + 2)):
                j = head[gy * w + gx]
                while j >= 0 and not stop[i]:
                    if j != i:
                        dx, dy = x[j] - x[i], y[j] - y[i]
                        stop[i] = _in_sweep(dx, dy, yaw[i], k, sweep, 2 * radius)
                    j = nxt[j]


@njit(cache=True)
def _ahead_of_discs(
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    yaw: NDArray[np.float64],
    v: NDArray[np.float64],
    bend: NDArray[np.float64],
    commanded: NDArray[np.float64],
    radius: float,
    gap: float,
    brake: float,
    acceleration: float,
    dt: float,
    ox: NDArray[np.float64],
    oy: NDArray[np.float64],
    orad: NDArray[np.float64],
    stop: NDArray[np.bool_],
) -> None:
    for i in range(x.size):
        if stop[i] or (v[i] <= 1e-9 and commanded[i] <= 0.0):
            continue
        sweep = _sweep(v[i], commanded[i], gap, brake, acceleration, dt)
        for j in range(ox.size):
            dx, dy = ox[j] - x[i], oy[j] - y[i]
            if dx * dx + dy * dy > (sweep + radius + orad[j]) ** 2:
                continue  # too far to matter
            if _in_sweep(dx, dy, yaw[i], bend[i], sweep, radius + orad[j]):
                stop[i] = True
                break


@njit(cache=True)
def _sweep(
    v: float, commanded: float, gap: float, brake: float, acceleration: float, dt: float
) -> float:
    """Metres an AGV's centre travels before it can stand: this step at the speed it has by
    the step's end, then its braking distance, plus the gap."""
    fast = max(v, min(commanded, v + acceleration * dt))
    return gap + fast * dt + fast * fast / (2 * brake)


@njit(cache=True)
def _in_sweep(dx: float, dy: float, yaw: float, k: float, sweep: float, clear: float) -> bool:
    """Whether a point ``(dx, dy)`` from an AGV, ahead of it, comes closer than ``clear`` to
    the path it sweeps: ``sweep`` metres along curvature ``k`` from heading ``yaw``."""
    if np.cos(yaw) * dx + np.sin(yaw) * dy <= 0.0:
        return False  # behind: driving away from it
    samples = 8
    for m in range(1, samples + 1):  # points of the swept path
        ell = sweep * m / samples
        if abs(k) < 1e-9:
            px, py = ell * np.cos(yaw), ell * np.sin(yaw)
        else:
            turn = yaw + k * ell
            px = (np.sin(turn) - np.sin(yaw)) / k
            py = -(np.cos(turn) - np.cos(yaw)) / k
        if (dx - px) ** 2 + (dy - py) ** 2 < clear * clear:
            return True
    return False


@njit(cache=True)
def _overlaps(x: NDArray[np.float64], y: NDArray[np.float64], radius: float) -> int:
    head, nxt, cx, cy, w, h = _buckets(x, y, 2 * radius)
    count = 0
    limit = (2 * radius - 1e-6) ** 2
    for i in range(x.size):
        for gy in range(max(0, cy[i] - 1), min(h, cy[i] + 2)):
            for gx in range(max(0, cx[i] - 1), min(w, cx[i] + 2)):
                j = head[gy * w + gx]
                while j >= 0:
                    if j > i and (x[j] - x[i]) ** 2 + (y[j] - y[i]) ** 2 < limit:
                        count += 1
                    j = nxt[j]
    return count
