"""The true floor of a simulation: the static map plus things that come and go.

The twin never reads this: it learns of pallets and people only through the AGVs' range
sensors (paper, section III: the twin "continually creates a new graph model from the latest
maps extracted by AGVs"). Two kinds of change are simulated:

- a :class:`Pallet` put down in a zone at ``appear`` seconds and taken away at ``remove``;
  like a forklift driver, it is put down only where no AGV is within :data:`CLEARANCE`;
- a :class:`Walker`, a person walking from zone to zone through waypoints; a person does not
  step into a zone an AGV holds or stands in, and walks round AGVs that stay in the way.

Everything is in the simulation's grid frame (metres, x along zone columns, y against zone
rows); :meth:`World.occupied` draws the floor in map pixels for the sensors.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from numpy.typing import NDArray

from agvtwin.errors import ParameterError
from agvtwin.physical.safety import Discs
from agvtwin.physical.sensor import pixel_of
from agvtwin.planning.lattice import Lattice

CLEARANCE = 2.0
"""Metres from a pallet's centre within which no AGV may be when it is put down (more than an
AGV's braking distance at full speed, so that its safety field can stop it in time)."""
PATIENCE = 3.0
"""Seconds a walker waits for a zone before it looks for a way round."""


@dataclass(frozen=True)
class Pallet:
    """A square load of side ``size`` metres on zone ``zone``, from ``appear`` to ``remove``
    seconds (None: it stays)."""

    zone: tuple[int, int]
    appear: float
    remove: float | None = None
    size: float = 0.8


@dataclass(frozen=True)
class Walker:
    """A person walking through ``waypoints`` (zones) at ``speed`` m/s from ``start`` seconds,
    round and round when ``loop``."""

    waypoints: tuple[tuple[int, int], ...]
    speed: float = 1.0
    radius: float = 0.3
    start: float = 0.0
    loop: bool = True


@dataclass
class _Walk:
    """Where a walker is: its position, the zones ahead, and since when it has waited."""

    x: float
    y: float
    zone: int
    path: deque[int]
    goal: int = 0
    waited: float = 0.0
    done: bool = False


@dataclass
class World:
    """The true floor and its obstacles.

    Attributes:
        static: ``(H, W)`` map pixels that stop a beam (walls, racks, unknown).
        resolution: metres per pixel.
        row0, col0: the pixel of the grid frame's origin (the top-left corner of zone (0, 0)).
        pallets, walkers: the obstacles.
    """

    static: NDArray[np.bool_]
    resolution: float
    row0: float
    col0: float
    pallets: list[Pallet] = field(default_factory=list)
    walkers: list[Walker] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.down = [False] * len(self.pallets)
        self.gone = [False] * len(self.pallets)
        self.walks: list[_Walk | None] = [None] * len(self.walkers)
        self.lattice: Lattice | None = None
        self.size = 1.0
        self.cols = 1

    def attach(self, lattice: Lattice, zone_size: float, cols: int) -> None:
        """Check the obstacles against the floor's zones (the engine calls this)."""
        self.lattice, self.size, self.cols = lattice, zone_size, cols
        for p in self.pallets:
            self._vertex(p.zone, "a pallet")
            if p.size >= 2 * zone_size:
                raise ParameterError(f"a pallet of {p.size:g} m does not fit a zone's surroundings")
        for w in self.walkers:
            if not w.waypoints:
                raise ParameterError("a walker needs at least one waypoint")
            stops = [self._vertex(z, "a walker's waypoint") for z in w.waypoints]
            for a, b in zip(stops, stops[1:] + stops[:1], strict=True):
                if a != b and not self._route(a, b, set()):
                    raise ParameterError(
                        f"a walker cannot walk from waypoint {self._zone(a)} to {self._zone(b)}: "
                        "no way of free zones joins them"
                    )

    def _vertex(self, zone: tuple[int, int], what: str) -> int:
        assert self.lattice is not None
        a, b = zone
        n = self.lattice.vertex_of_zone.size // self.cols
        v = (
            self.lattice.vertex_of_zone[a * self.cols + b]
            if 0 <= a < n and 0 <= b < self.cols
            else -1
        )
        if v < 0:
            raise ParameterError(f"{what} is in zone {tuple(zone)}, which is not a free zone")
        return int(v)

    def _zone(self, v: int) -> tuple[int, int]:
        assert self.lattice is not None
        a, b = divmod(int(self.lattice.zone_of_vertex[v]), self.cols)
        return a, b

    def _centre(self, v: int) -> tuple[float, float]:
        assert self.lattice is not None
        a, b = divmod(int(self.lattice.zone_of_vertex[v]), self.cols)
        return (b + 0.5) * self.size, -(a + 0.5) * self.size

    # the clock ---------------------------------------------------------------------------------

    def tick(
        self,
        t: float,
        dt: float,
        agv_x: NDArray[np.float64],
        agv_y: NDArray[np.float64],
        agv_radius: float,
        held: NDArray[np.int64],
    ) -> None:
        """Move the world on to time ``t``: put down and take away pallets, walk the walkers.

        ``held[v]`` is the AGV that holds zone vertex ``v`` (-1: none).
        """
        for k, p in enumerate(self.pallets):
            if self.down[k] and p.remove is not None and t >= p.remove:
                self.down[k], self.gone[k] = False, True
            elif not self.down[k] and not self.gone[k] and t >= p.appear:
                v = self._vertex(p.zone, "a pallet")
                cx, cy = self._centre(v)
                near = np.hypot(agv_x - cx, agv_y - cy) < CLEARANCE
                if not near.any() and held[v] < 0:
                    self.down[k] = True
        for k, w in enumerate(self.walkers):
            if t >= w.start:
                self._walk(k, w, dt, agv_x, agv_y, agv_radius, held)

    def _walk(
        self,
        k: int,
        w: Walker,
        dt: float,
        agv_x: NDArray[np.float64],
        agv_y: NDArray[np.float64],
        agv_radius: float,
        held: NDArray[np.int64],
    ) -> None:
        walk = self.walks[k]
        if walk is None:
            v = self._vertex(w.waypoints[0], "a walker's waypoint")
            x, y = self._centre(v)
            walk = self.walks[k] = _Walk(x, y, v, deque(), goal=0)
        if walk.done:
            return
        if not walk.path:
            walk.goal += 1
            if walk.goal >= len(w.waypoints):
                if not w.loop:
                    walk.done = True
                    return
                walk.goal = 0
            goal = self._vertex(w.waypoints[walk.goal], "a walker's waypoint")
            walk.path = deque(self._route(walk.zone, goal, set()))
            if not walk.path:
                return
        u = walk.path[0]
        ux, uy = self._centre(u)
        # a person does not step into a zone an AGV holds, or one an AGV's body reaches into
        reach = self.size / 2 + agv_radius + w.radius
        inside = (np.abs(agv_x - ux) < reach) & (np.abs(agv_y - uy) < reach)
        if held[u] >= 0 or inside.any():
            walk.waited += dt
            if walk.waited >= PATIENCE:  # look for a way round the zones AGVs hold now
                avoid = set(np.flatnonzero(held >= 0).tolist())
                goal = self._vertex(w.waypoints[walk.goal], "a walker's waypoint")
                way = self._route(walk.zone, goal, avoid - {walk.zone})
                if way:
                    walk.path = deque(way)
                walk.waited = 0.0
            return
        walk.waited = 0.0
        dx, dy = ux - walk.x, uy - walk.y
        gap = float(np.hypot(dx, dy))
        stride = w.speed * dt
        if gap <= stride:
            walk.x, walk.y, walk.zone = ux, uy, u
            walk.path.popleft()
        else:
            walk.x += dx / gap * stride
            walk.y += dy / gap * stride

    def _route(self, start: int, goal: int, avoid: set[int]) -> list[int]:
        """Zones from ``start`` (not included) to ``goal`` by breadth-first search."""
        assert self.lattice is not None
        nbr = self.lattice.nbr
        parent = {start: start}
        todo = deque([start])
        while todo:
            v = todo.popleft()
            if v == goal:
                break
            for u in nbr[v].tolist():
                if u >= 0 and u not in parent and u not in avoid:
                    parent[u] = v
                    todo.append(u)
        if goal not in parent:
            return []
        way = [goal]
        while way[-1] != start:
            way.append(parent[way[-1]])
        return way[-2::-1]

    # what is where -------------------------------------------------------------------------------

    def discs(self) -> Discs:
        """The obstacles now: each pallet down as four discs over its square, each walker as
        one."""
        xs: list[float] = []
        ys: list[float] = []
        rs: list[float] = []
        for k, p in enumerate(self.pallets):
            if self.down[k]:
                cx, cy = self._centre(self._vertex(p.zone, "a pallet"))
                q = p.size / 4
                for sx in (-q, q):
                    for sy in (-q, q):  # four discs of radius q*sqrt(2) cover the square
                        xs.append(cx + sx)
                        ys.append(cy + sy)
                        rs.append(q * np.sqrt(2))
        for walk, w in zip(self.walks, self.walkers, strict=True):
            if walk is not None and not walk.done:
                xs.append(walk.x)
                ys.append(walk.y)
                rs.append(w.radius)
        return Discs(np.array(xs), np.array(ys), np.array(rs))

    def pixel(
        self, x: NDArray[np.float64], y: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Continuous map pixel ``(row, col)`` of grid-frame points."""
        return pixel_of(x, y, self.row0, self.col0, self.resolution)

    def occupied(
        self, agv_x: NDArray[np.float64], agv_y: NDArray[np.float64], agv_radius: float
    ) -> NDArray[np.bool_]:
        """The true floor in map pixels: the static map, the obstacles and the AGVs' bodies."""
        grid = self.static.copy()
        d = self.discs()
        xs = np.concatenate([d.x, np.asarray(agv_x, np.float64)])
        ys = np.concatenate([d.y, np.asarray(agv_y, np.float64)])
        rs = np.concatenate([d.r, np.full(np.asarray(agv_x).size, agv_radius)])
        rows, cols = self.pixel(xs, ys)
        stamp_discs(grid, rows, cols, rs / self.resolution)
        return grid


@njit(cache=True)
def stamp_discs(
    grid: NDArray[np.bool_],
    rows: NDArray[np.float64],
    cols: NDArray[np.float64],
    radii: NDArray[np.float64],
) -> None:
    """Mark the cells whose centres lie within the discs (pixel units) as occupied."""
    h, w = grid.shape
    for k in range(rows.size):
        r, c, rad = rows[k], cols[k], radii[k]
        for i in range(max(0, int(r - rad)), min(h, int(r + rad) + 1)):
            for j in range(max(0, int(c - rad)), min(w, int(c + rad) + 1)):
                if (i + 0.5 - r) ** 2 + (j + 0.5 - c) ** 2 <= rad * rad:
                    grid[i, j] = True
