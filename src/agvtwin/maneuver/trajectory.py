"""Continuous reference trajectories of maneuvers: the AGV as a particle (paper, section III).

Each maneuver becomes a *primitive* in the floor's grid frame (metres, x along increasing zone
column = east, y towards decreasing zone row = north; zone ``(a, b)`` has its centre at
``((b + 0.5) s, -(a + 0.5) s)`` for zones of side ``s``): a straight line, a quarter circle of
radius ``s / 2`` about the zone corner between the two borders, or a spin on the spot.
:func:`speed_profile` gives a chain of primitives the fastest speed profile that keeps to the
AGV's maximum speed, acceleration and lateral acceleration in turns (forward and backward
passes over the chain, as in time-optimal path parametrisation), and :func:`reference` samples
the resulting trajectory in time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from agvtwin.maneuver.machine import Kind, Maneuver

UNIT = np.array([(1.0, 0.0), (0.0, -1.0), (-1.0, 0.0), (0.0, 1.0)])
"""Unit vector of each heading E, S, W, N in the grid frame."""


def yaw_of(heading: int) -> float:
    """The yaw (radians, counter-clockwise from east, in ``[-pi, pi)``) of a heading 0 E .. 3 N."""
    return float(wrap(-heading * math.pi / 2))


def heading_of(yaw: float) -> int:
    """The heading 0 E .. 3 N nearest a yaw (headings count clockwise); inverse of
    :func:`yaw_of`."""
    return round(-yaw / (math.pi / 2)) % 4


def wrap(angle: NDArray[np.float64] | float) -> NDArray[np.float64]:
    """Angles wrapped into ``[-pi, pi)``."""
    return np.asarray((np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi, dtype=np.float64)


@dataclass(frozen=True)
class Primitive:
    """The geometry of one maneuver.

    Attributes:
        kind: the maneuver's pattern.
        x, y: where it begins (grid frame, metres).
        yaw: the heading it begins with.
        length: its path length in metres (0 for a spin or a wait).
        curvature: ``1 / radius`` with sign (positive: counter-clockwise, a left turn).
        spin: the angle a spin turns by (radians, positive counter-clockwise), else 0.
    """

    kind: Kind
    x: float
    y: float
    yaw: float
    length: float
    curvature: float
    spin: float

    def at(self, sigma: NDArray[np.float64] | float) -> tuple[NDArray[np.float64], ...]:
        """Position and yaw after ``sigma`` metres along the primitive."""
        return along(self.x, self.y, self.yaw, self.curvature, np.asarray(sigma, np.float64))


Floats = NDArray[np.float64] | float


def along(
    x: Floats, y: Floats, yaw: Floats, curvature: Floats, sigma: Floats
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Position and yaw ``sigma`` metres along paths that start at ``(x, y)`` heading ``yaw``
    with constant ``curvature`` (0: a straight line); element-wise over arrays."""
    x, y, yaw, k, s = (np.asarray(a, dtype=np.float64) for a in (x, y, yaw, curvature, sigma))
    arc = k != 0
    safe = np.where(arc, k, 1.0)
    end = yaw + k * s
    px = np.where(arc, x + (np.sin(end) - np.sin(yaw)) / safe, x + np.cos(yaw) * s)
    py = np.where(arc, y - (np.cos(end) - np.cos(yaw)) / safe, y + np.sin(yaw) * s)
    return px, py, end


def progress(
    x: Floats, y: Floats, yaw: Floats, curvature: Floats, px: Floats, py: Floats
) -> NDArray[np.float64]:
    """Metres along such paths to the point nearest ``(px, py)`` (the inverse of
    :func:`along` for points on the path); element-wise over arrays."""
    x, y, yaw, k, px, py = (np.asarray(a, dtype=np.float64) for a in (x, y, yaw, curvature, px, py))
    c, s = np.cos(yaw), np.sin(yaw)
    straight = (px - x) * c + (py - y) * s
    arc = k != 0
    safe = np.where(arc, k, 1.0)
    ox, oy = x - s / safe, y + c / safe  # the turn's pivot
    swept = wrap(np.arctan2(py - oy, px - ox) - np.arctan2(y - oy, x - ox)) * np.sign(safe)
    return np.where(arc, swept / np.abs(safe), straight)


def primitive(maneuver: Maneuver, centre: tuple[float, float], size: float) -> Primitive:
    """The geometry of ``maneuver`` in the zone with ``centre`` and side ``size``."""
    cx, cy = centre
    h, half = maneuver.heading, size / 2
    yaw = yaw_of(h)
    kind = maneuver.kind
    if kind in (Kind.WAIT, Kind.SPIN):
        turn = float(wrap(yaw_of(maneuver.turn_to) - yaw)) if kind == Kind.SPIN else 0.0
        if kind == Kind.SPIN and abs(turn + math.pi) < 1e-9:
            turn = math.pi  # a half turn: either way; keep counter-clockwise
        return Primitive(kind, cx, cy, yaw, 0.0, 0.0, turn)
    if kind == Kind.START:
        return Primitive(kind, cx, cy, yaw, half, 0.0, 0.0)
    ex = float(cx - half * UNIT[h, 0])  # the midpoint of the entry border
    ey = float(cy - half * UNIT[h, 1])
    if kind == Kind.STOP:
        return Primitive(kind, ex, ey, yaw, half, 0.0, 0.0)
    if kind == Kind.STRAIGHT:
        return Primitive(kind, ex, ey, yaw, size, 0.0, 0.0)
    sign = 1.0 if kind == Kind.LEFT else -1.0
    return Primitive(kind, ex, ey, yaw, math.pi * half / 2, sign / half, 0.0)


def release_at(p: Primitive, radius: float) -> float:
    """Metres along a maneuver that begins on a border after which an AGV of footprint
    ``radius`` has wholly left the zone behind that border (0 for maneuvers that begin at
    the centre)."""
    if p.kind in (Kind.START, Kind.WAIT, Kind.SPIN):
        return 0.0
    if p.curvature == 0.0:
        return min(radius, p.length)
    r = 1.0 / abs(p.curvature)  # the distance from the entry border is r sin(angle swept)
    return r * math.asin(min(1.0, radius / r))


def need_at(p: Primitive, radius: float) -> float:
    """Metres along a maneuver that ends on a border after which an AGV of footprint
    ``radius`` reaches into the zone beyond it (the primitive's length for maneuvers that
    end at the centre)."""
    if p.kind in (Kind.STOP, Kind.WAIT, Kind.SPIN):
        return p.length
    if p.curvature == 0.0:
        return max(0.0, p.length - radius)
    r = 1.0 / abs(p.curvature)  # the distance from the exit border is r cos(angle swept)
    return r * math.acos(min(1.0, radius / r))


TURN_HEADROOM = 0.7
"""Share of the AGV's turn rate a turn may use at speed: the rest is for the controller to
correct with (at the full turn rate an AGV drifts out of its turn by up to 9 cm)."""


def speed_limit(
    p: Primitive, max_speed: float, lateral_acceleration: float, turn_rate: float = math.inf
) -> float:
    """The highest speed on a primitive: the maximum speed, less in a turn so that
    ``v^2 * curvature`` stays within the lateral acceleration and ``v * curvature`` within
    :data:`TURN_HEADROOM` of the turn rate."""
    if p.curvature == 0.0:
        return max_speed
    k = abs(p.curvature)
    return min(max_speed, math.sqrt(lateral_acceleration / k), TURN_HEADROOM * turn_rate / k)


@dataclass(frozen=True)
class Profile:
    """A speed profile sampled along a chain of primitives.

    Attributes:
        s: ``(K,)`` metres along the chain.
        v: ``(K,)`` speed at each sample.
        t: ``(K,)`` time at each sample (seconds from the start of the chain).
        limit: ``(K,)`` the speed limit of the primitive at each sample.
    """

    s: NDArray[np.float64]
    v: NDArray[np.float64]
    t: NDArray[np.float64]
    limit: NDArray[np.float64]


def speed_profile(
    chain: list[Primitive],
    v_in: float,
    v_out: float,
    max_speed: float,
    acceleration: float,
    lateral_acceleration: float,
    step: float = 0.01,
    turn_rate: float = math.inf,
) -> Profile:
    """The fastest speed profile along ``chain`` (spins and waits contribute no distance)
    that starts at ``v_in``, ends at ``v_out`` and never exceeds the maximum speed, the
    lateral acceleration and the turn rate's share in turns (:func:`speed_limit`) or
    ``acceleration`` (speeding up or braking)."""
    lengths = np.array([p.length for p in chain], dtype=np.float64)
    total = float(lengths.sum())
    k = max(2, math.ceil(total / step) + 1)
    s = np.linspace(0.0, total, k)
    ends = np.cumsum(lengths)
    which = np.minimum(np.searchsorted(ends, s, side="left"), len(chain) - 1)
    limits = np.array([speed_limit(p, max_speed, lateral_acceleration, turn_rate) for p in chain])
    limit = limits[which]
    # a sample on the border between two primitives keeps to the lower of their limits
    at_joint = np.isin(np.round(s, 9), np.round(ends[:-1], 9))
    following = np.minimum(which + 1, len(chain) - 1)
    limit = np.where(at_joint, np.minimum(limit, limits[following]), limit)
    v = limit.copy()
    v[0] = min(v[0], v_in)
    v[-1] = min(v[-1], v_out)
    ds = np.diff(s)
    for i in range(1, k):  # forward: speed up no faster than the acceleration allows
        v[i] = min(v[i], math.sqrt(v[i - 1] ** 2 + 2 * acceleration * ds[i - 1]))
    for i in range(k - 2, -1, -1):  # backward: brake in time for what comes
        v[i] = min(v[i], math.sqrt(v[i + 1] ** 2 + 2 * acceleration * ds[i]))
    mean = (v[1:] + v[:-1]) / 2
    dt = np.where(mean > 0, ds / np.maximum(mean, 1e-12), 0.0)
    t = np.concatenate([[0.0], np.cumsum(dt)])
    return Profile(s, v, t, limit)


def reference(
    chain: list[Primitive],
    v_in: float,
    v_out: float,
    max_speed: float,
    acceleration: float,
    lateral_acceleration: float,
    turn_rate: float,
    dt: float = 0.1,
) -> dict[str, NDArray[np.float64]]:
    """The reference trajectory of ``chain`` sampled every ``dt`` seconds: ``t``, ``x``,
    ``y``, ``yaw`` and ``v``. The AGV stands still for a spin (which turns at ``turn_rate``;
    a wait takes no time here: how long it lasts is the caller's), so the moves around one
    end and begin at rest."""
    runs: list[list[Primitive]] = []  # moving primitives grouped; each spin or wait alone
    for p in chain:
        still = p.kind in (Kind.SPIN, Kind.WAIT)
        if still or not runs or runs[-1][0].kind in (Kind.SPIN, Kind.WAIT):
            runs.append([p])
        else:
            runs[-1].append(p)
    rows: list[tuple[float, float, float, float, float]] = []
    clock = 0.0
    for j, run in enumerate(runs):
        first = run[0]
        if first.kind in (Kind.SPIN, Kind.WAIT):
            duration = abs(first.spin) / turn_rate
            for tau in np.arange(0.0, duration, dt):
                turned = math.copysign(tau * turn_rate, first.spin)
                rows.append((clock + tau, first.x, first.y, first.yaw + turned, 0.0))
            clock += duration
            continue
        start = v_in if j == 0 else 0.0
        end = v_out if j == len(runs) - 1 else 0.0
        prof = speed_profile(
            run, start, end, max_speed, acceleration, lateral_acceleration, turn_rate=turn_rate
        )
        ends = np.cumsum([p.length for p in run])
        for tau in np.arange(0.0, prof.t[-1], dt):
            sigma = float(np.interp(tau, prof.t, prof.s))
            i = min(int(np.searchsorted(ends, sigma, side="right")), len(run) - 1)
            x, y, yaw = run[i].at(sigma - (ends[i] - run[i].length))
            speed = float(np.interp(sigma, prof.s, prof.v))
            rows.append((clock + tau, float(x), float(y), float(yaw), speed))
        clock += float(prof.t[-1])
    last = chain[-1]
    x, y, yaw = last.at(last.length)
    final = v_out if last.kind not in (Kind.SPIN, Kind.WAIT) else 0.0
    rows.append((clock, float(x), float(y), float(yaw) + last.spin, final))
    table = np.array(rows, dtype=np.float64)
    return {
        "t": table[:, 0],
        "x": table[:, 1],
        "y": table[:, 2],
        "yaw": wrap(table[:, 3]),
        "v": table[:, 4],
    }
