"""The simulation model: the three layers of the paper running together in one process.

Every tick of ``dt`` seconds (a fixed step, so a run is deterministic):

1. **Missions** released by now wait for an AGV; an AGV without one gets the oldest waiting
   mission if it is the nearest free AGV to its origin (the second layer's dispatch).
2. **Second control layer**, now and then: the lifelong planner moves every AGV's *planned*
   position one zone on (or not), towards its mission's current station. Planned moves are
   appended to each AGV's route and to each zone's queue of AGVs in the order the plan
   enters it. The planned positions run at most ``max_ahead`` zones ahead of the fleet.
3. **First control layer**, per AGV: the border state machine turns the route into
   maneuvers; the speed profile keeps to the limits of the maneuvers ahead and stops where
   the route ends, at stations, and before any zone the AGV may not yet enter. An AGV may
   enter a zone only when it heads that zone's queue, i.e. when every AGV the plan sent
   there before it has released it (its footprint has left). Timing drift can delay the
   fleet, never put two AGVs into one zone; the plan's order also keeps it free of
   deadlocks, provided the plan has no cycle of AGVs moving into each other's zones at once
   (such cycles are turned into waits before they reach the routes).
4. **Physical layer**: the tracking controller follows the reference, the safety action
   brakes AGVs that come too close to another, and the fleet's kinematics and batteries
   move on by one step.

Positions are in the floor's grid frame (metres; x along zone columns, y against zone rows);
:meth:`Simulation.world` maps them to the map's world frame.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from agvtwin.errors import ParameterError
from agvtwin.floor.graph import FloorGraph
from agvtwin.maneuver.machine import STAY, Kind, Maneuver, Place, opposite, transition
from agvtwin.maneuver.trajectory import (
    Primitive,
    along,
    need_at,
    primitive,
    progress,
    release_at,
    speed_limit,
    wrap,
    yaw_of,
)
from agvtwin.physical.control import Reference, track
from agvtwin.physical.model import AgvParams, fleet, step
from agvtwin.physical.safety import contacts, safety_stops
from agvtwin.planning.lattice import UNREACHABLE, Lattice, bfs_distances, lattice_of
from agvtwin.planning.lifelong import (
    MOVE_WAIT,
    DistanceTables,
    EpibtPlanner,
    Goals,
    PaperPlanner,
)
from agvtwin.sim.missions import Mission
from agvtwin.sim.traffic import break_cycles, parking_zones

SIM_PLANNERS = ("epibt", "paper")
"""Planners the simulation can drive (both plan on the 4-neighbour model: turns are part of
the first layer's maneuvers, not steps of their own)."""
MAX_DT = 0.1
"""The longest time step: at 0.2 s footprints reached 14 cm into zones not yet held."""
LOOKAHEAD = 6
"""Maneuvers ahead that the speed profile looks at (enough to brake from full speed)."""
DONE = 0.005
"""Metres short of a maneuver's end at which it counts as done."""
SPUN = 0.01
"""Radians of heading error at which a spin counts as done."""
BRAKING = 0.8
"""Share of the AGV's deceleration that the speed profile plans with (the rest is margin
for the controller's lag)."""
TRACKING = 0.02
"""Metres an AGV may stray from its path: zones are taken and released as if its footprint
were this much larger. (An AGV waiting for the zone ahead must stand clear of the zone behind,
so footprint, this and :data:`MARGIN` must fit in half a zone: 0.45 + 0.02 + 0.02 < 0.5.)"""
MARGIN = 0.02
"""Metres short of a zone it may not enter yet at which an AGV aims to stand."""
PLAN_PERIOD = 1.0
"""Plan steps at most this often, in the time an AGV takes to cross a zone at full speed."""
PLAN_DEPTH = 3
"""Steps per EPIBT operation: 125 moves-and-waits strings in the 4-neighbour model (depth 4
would be 625, five times the planning time for little gain)."""
STALL_STEPS = 8
"""Plan steps without getting nearer its station after which an AGV gets an escape (plan
steps are slower than LoRR steps: each waits for the fleet to drive one zone)."""
ESCAPES = 4
"""Escapes that may run at once in different parts of the floor (LoRR runs one)."""
IDLE = -1
"""The ``kind`` of an AGV at a zone centre with nothing to do."""
TURNS = (Kind.LEFT, Kind.RIGHT)


@dataclass(frozen=True)
class SimOptions:
    """How a simulation runs.

    Attributes:
        dt: the fixed time step, seconds.
        duration: simulated seconds.
        dwell: seconds an AGV stays at a station to load or unload.
        deadlock_after: seconds without progress after which an AGV with work counts as
            deadlocked.
        record_every: seconds between recorded poses (None: no recording).
        planner: one of :data:`SIM_PLANNERS`.
        seed: seed of the planner.
        max_ahead: zones the planned positions may run ahead of an AGV.
    """

    dt: float = 0.1
    duration: float = 3600.0
    dwell: float = 10.0
    deadlock_after: float = 120.0
    record_every: float | None = None
    planner: str = "epibt"
    seed: int = 0
    max_ahead: int = 6

    def __post_init__(self) -> None:
        if not 0 < self.dt <= MAX_DT:
            raise ParameterError(
                f"the time step must be > 0 and at most {MAX_DT:g} s (the controller and the "
                f"zone reservations are tuned to it), got {self.dt}"
            )
        if not self.duration > 0:
            raise ParameterError(f"the duration must be > 0 s, got {self.duration}")
        if self.dwell < 0:
            raise ParameterError(f"the dwell time must be >= 0 s, got {self.dwell}")
        if self.planner not in SIM_PLANNERS:
            raise ParameterError(
                f"unknown planner {self.planner!r}; choose one of {', '.join(SIM_PLANNERS)}"
            )
        if self.max_ahead < 2:
            raise ParameterError(f"max_ahead must be at least 2 zones, got {self.max_ahead}")


@dataclass(frozen=True)
class Setup:
    """What a simulation runs on (a scenario, resolved).

    Attributes:
        graph: the floor's zone graph.
        stations: zone ``(a, b)`` of each named station.
        starts: start zone ``(a, b)`` of each AGV.
        headings: start heading of each AGV (0 E .. 3 N).
        params: the AGVs' parameters (one type for the fleet).
        missions: the missions, in release order.
    """

    graph: FloorGraph
    stations: dict[str, tuple[int, int]]
    starts: list[tuple[int, int]]
    headings: list[int]
    params: AgvParams
    missions: list[Mission]


@dataclass(frozen=True)
class Dwell:
    """A route entry: stop at the zone centre for ``seconds`` (a station visit)."""

    seconds: float
    mission: int
    delivery: bool


@dataclass
class Metrics:
    """What a run measured (see :meth:`Simulation.metrics`)."""

    missions_released: int = 0
    missions_completed: int = 0
    mission_seconds: list[float] = field(default_factory=list)
    collisions: int = 0
    safety_stops: int = 0
    deadlocks: int = 0
    plan_steps: int = 0
    plan_seconds: float = 0.0


Progress = Callable[[float], None]


class Simulation:
    """A deterministic fixed-step simulation of planner, maneuvers and physics."""

    def __init__(self, setup: Setup, options: SimOptions = SimOptions()) -> None:
        self.setup, self.options = setup, options
        params = setup.params
        self.params = params
        graph = setup.graph
        self.lattice: Lattice = lattice_of(graph)
        self.size = graph.geometry.zone_size
        self.cols = graph.shape[1]
        if not 2 * (params.footprint_radius + TRACKING) + MARGIN < self.size:
            raise ParameterError(
                f"zones of {self.size:g} m are too small for AGVs "
                f"{2 * params.footprint_radius:g} m across: make the zone size larger than the "
                f"footprint's diameter plus {2 * TRACKING + MARGIN:g} m"
            )
        if not params.can_spin:
            raise ParameterError(
                "the simulation plans on zones without headings, so its AGVs must be able to "
                "turn on the spot (can_spin: true)"
            )
        self.reach = params.footprint_radius + TRACKING
        """How far an AGV reaches from its path: its footprint plus the tracking error."""
        n = len(setup.starts)
        self.n = n
        self.stations = {
            name: self._vertex(z, f"station {name}") for name, z in setup.stations.items()
        }
        starts = np.array(
            [self._vertex(z, f"AGV {i} start") for i, z in enumerate(setup.starts)], dtype=np.int32
        )
        if len(set(starts.tolist())) < n:
            raise ParameterError("two AGVs start in the same zone: give every AGV its own zone")
        for m in setup.missions:
            for name in (m.origin, m.destination):
                if name not in self.stations:
                    raise ParameterError(f"mission {m.id} names an unknown station {name!r}")
        self.tables = DistanceTables(self.lattice)
        for a, b in sorted({(m.origin, m.destination) for m in setup.missions}):
            if self.tables.row(self.stations[b])[self.stations[a]] >= UNREACHABLE:
                raise ParameterError(
                    f"missions go from station {a!r} to {b!r}, which no way connects on this floor"
                )
        if options.planner == "epibt":
            # no clock (think=inf, 3 sweeps): the same plans on any machine
            self.planner: EpibtPlanner | PaperPlanner = EpibtPlanner(
                self.lattice, n, model="mapf", depth=PLAN_DEPTH, seed=options.seed,
                tables=self.tables, think=math.inf, sweeps=3, acyclic=True,
            )  # fmt: skip
            self.planner.STALL = STALL_STEPS
            self.planner.ESCAPES = ESCAPES
            # waiting costs a real AGV nothing, a move back and forth a stop, a spin and a
            # start: AGVs wait for their way to open instead of shuttling (unlike on LoRR)
            self.planner.RESTLESS = False
        else:
            self.planner = PaperPlanner(
                self.lattice, n, seed=options.seed, tables=self.tables, turning=False
            )
        # the second layer: planned positions, missions
        self.front = starts.copy()
        self.mission: list[Mission | None] = [None] * n
        self.working = np.zeros(n, dtype=np.bool_)  # holds a mission (at the planned level)
        self.phase = np.zeros(n, dtype=np.int64)  # 0: to the origin, 1: to the destination
        self.waiting: deque[Mission] = deque()
        self.can_park = parking_zones(self.lattice, list(self.stations.values()))
        self.park = np.full(n, -1, dtype=np.int64)  # each idle AGV's parking zone (-1: none)
        self.claimed: set[int] = set()
        self.future: deque[Mission] = deque(setup.missions)
        self.next_plan = 0.0
        # the first layer: routes, zone queues, the current maneuver
        self.route: list[deque[int | Dwell]] = [deque() for _ in range(n)]
        self.todo: list[deque[tuple[Maneuver, int, int]]] = [deque() for _ in range(n)]
        self.pending = np.zeros(n, dtype=np.int64)  # zone entries on each route
        self.queue: list[deque[int]] = [deque() for _ in range(self.lattice.n_vertices)]
        self.ids = np.arange(n)
        self.head = np.full(self.lattice.n_vertices, -1, dtype=np.int64)  # queue[v][0], -1
        for i, v in enumerate(starts.tolist()):
            self.queue[v].append(i)
            self.head[v] = i
        self.zone = starts.astype(np.int64).copy()
        self.place = [Place.CENTRE] * n
        self.heading = np.array(setup.headings, dtype=np.int64)
        self.kind = np.full(n, IDLE, dtype=np.int64)
        self.exit = np.full(n, -1, dtype=np.int64)
        self.behind = np.full(n, -1, dtype=np.int64)
        self.release = np.zeros(n)
        self.need = np.zeros(n)
        cx, cy = self.centre(starts)
        self.px, self.py = cx.copy(), cy.copy()
        self.pyaw = np.array([yaw_of(int(h)) for h in self.heading], dtype=np.float64)
        self.plen = np.zeros(n)
        self.pcurv = np.zeros(n)
        self.spin_to = self.pyaw.copy()
        self.limit = np.zeros(n)
        self.sigma = np.zeros(n)
        self.until = np.full(n, np.inf)
        self.dwelling: list[Dwell | None] = [None] * n
        self.stop = np.zeros(n)
        self.cap_start = np.zeros((n, LOOKAHEAD))
        self.cap_limit = np.full((n, LOOKAHEAD), np.inf)
        self.dirty = np.ones(n, dtype=np.bool_)
        # the physical layer and the measurements
        self.state = fleet(cx, cy, self.pyaw, params)
        self.t = 0.0
        self.ticks = 0
        self.metrics = Metrics()
        self.last_progress = np.zeros(n)
        self.aim = np.full(n, -1, dtype=np.int64)  # each AGV's planned target ...
        self.best = np.zeros(n, dtype=np.int64)  # ... the nearest it got to it ...
        self.nearer_at = np.zeros(n)  # ... and when
        self.stuck = np.zeros(n, dtype=np.bool_)
        self.braking = np.zeros(n, dtype=np.bool_)
        self.in_contact = 0
        self.occupancy = np.zeros(graph.n_zones)
        self.recorded: list[NDArray[np.float64]] = []
        self.next_record = 0.0

    # geometry -------------------------------------------------------------------------------

    def _vertex(self, zone: tuple[int, int], what: str) -> int:
        a, b = zone
        rows, cols = self.setup.graph.shape
        if not (0 <= a < rows and 0 <= b < cols) or self.lattice.vertex_of_zone[a * cols + b] < 0:
            raise ParameterError(f"{what} is in zone {tuple(zone)}, which is not a free zone")
        return int(self.lattice.vertex_of_zone[a * cols + b])

    def centre(
        self, vertices: NDArray[np.int32] | int
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Grid-frame centres of vertices."""
        a, b = np.divmod(self.lattice.zone_of_vertex[np.asarray(vertices)], self.cols)
        return (b + 0.5) * self.size, -(a + 0.5) * self.size

    def _direction(self, v: int, u: int) -> int:
        return int(np.flatnonzero(self.lattice.nbr[v] == u)[0])

    def world(
        self, x: NDArray[np.float64], y: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """World coordinates of grid-frame points."""
        return self.setup.graph.geometry.corner.apply(x, y)

    # the second layer ------------------------------------------------------------------------

    def _plan_due(self) -> bool:
        if self.t < self.next_plan:
            return False
        heading_somewhere = self.working | (self.park >= 0) & (self.park != self.front)
        return bool((heading_somewhere & (self.pending <= 1)).any())

    def _parking(self) -> None:
        """Send each idle AGV to the nearest free parking zone: in the open, not a station,
        and with no other AGV parked beside it, so that traffic can pass between parked AGVs
        (an AGV left where it finished blocks the station, or seals an aisle). When every
        such zone is taken, zones beside parked AGVs are used too."""
        nbr = self.lattice.nbr
        for i in range(self.n):
            if self.mission[i] is not None:
                if self.park[i] >= 0:
                    self.claimed.discard(int(self.park[i]))
                    self.park[i] = -1
                continue
            if self.park[i] >= 0:
                continue
            free = self.can_park.copy()
            taken = np.array(sorted(self.claimed), dtype=np.int64)
            free[taken] = False
            spaced = free.copy()
            if taken.size:
                beside = nbr[taken].ravel()
                spaced[beside[beside >= 0]] = False
            choice = spaced if spaced.any() else free
            if not choice.any():
                continue
            here = int(self.front[i])
            if choice[here]:
                spot = here
            else:
                dist = bfs_distances(nbr, here).astype(np.int64)
                dist = np.where(choice, dist, UNREACHABLE)
                spot = int(np.argmin(dist))
                if dist[spot] >= UNREACHABLE:
                    continue
            self.park[i] = spot
            self.claimed.add(spot)

    def _targets(self) -> Goals:
        target = np.where(self.park >= 0, self.park, self.front).astype(np.int32)
        after = np.full(self.n, -1, dtype=np.int32)
        rest = np.zeros(self.n, dtype=np.int64)
        for i, m in enumerate(self.mission):
            if m is None:
                continue
            origin, destination = self.stations[m.origin], self.stations[m.destination]
            if self.phase[i] == 0:
                target[i], after[i] = origin, destination
                rest[i] = int(self.tables.row(destination)[origin])
            else:
                target[i] = destination
        return Goals(target, after, rest)

    def _plan(self) -> None:
        t0 = time.perf_counter()
        self._parking()
        goals = self._targets()
        heading = np.zeros(self.n, dtype=np.int64)
        actions = self.planner.step(self.front, heading, goals)
        nxt = self.front.copy()
        moving = actions != MOVE_WAIT
        nxt[moving] = self.lattice.nbr[self.front[moving], actions[moving]]
        lagging = self.pending >= self.options.max_ahead  # they wait until they catch up
        nxt[lagging] = self.front[lagging]
        nxt = break_cycles(self.front, nxt)
        for i in np.flatnonzero(nxt != self.front).tolist():
            u = int(nxt[i])
            self.route[i].append(u)
            self.pending[i] += 1
            self.queue[u].append(i)
            if self.head[u] < 0:
                self.head[u] = i
            self.dirty[i] = True
        self.front = nxt
        for i, m in enumerate(self.mission):
            if m is not None and self.front[i] == goals.target[i]:
                self.route[i].append(Dwell(self.options.dwell, m.id, bool(self.phase[i] == 1)))
                self.dirty[i] = True
                self.phase[i] += 1
                if self.phase[i] == 2:
                    self.mission[i] = None
                    self.working[i] = False
        to_go = self.tables.rows[self.tables.slots(goals.target), self.front]
        nearer = (goals.target != self.aim) | (to_go < self.best)
        self.aim = goals.target.astype(np.int64)
        self.best = np.where(nearer, to_go, self.best)
        self.nearer_at = np.where(nearer, self.t, self.nearer_at)
        self.metrics.plan_steps += 1
        self.metrics.plan_seconds += time.perf_counter() - t0
        self.next_plan = self.t + PLAN_PERIOD * self.size / self.params.max_speed

    def _dispatch(self) -> None:
        while self.future and self.future[0].release <= self.t:
            self.waiting.append(self.future.popleft())
            self.metrics.missions_released += 1
        free = np.flatnonzero(~self.working)
        unserved: deque[Mission] = deque()  # no free AGV can reach their origin now
        while self.waiting and free.size:
            m = self.waiting.popleft()
            row = self.tables.row(self.stations[m.origin])
            k = int(np.argmin(row[self.front[free]]))  # the nearest free AGV (lowest index on ties)
            best = int(free[k])
            if row[self.front[best]] >= UNREACHABLE:
                unserved.append(m)
                continue
            self.mission[best] = m
            self.working[best] = True
            self.nearer_at[best] = self.t
            self.phase[best] = 0
            free = np.delete(free, k)
        self.waiting.extendleft(reversed(unserved))  # in release order, first in line

    # the first layer -------------------------------------------------------------------------

    def _set(self, i: int, m: Maneuver, zone: int, exit_to: int) -> None:
        """Make ``m`` (in ``zone``, leaving to ``exit_to``) AGV i's current maneuver."""
        cx, cy = self.centre(zone)
        p = primitive(m, (float(cx), float(cy)), self.size)
        self.kind[i] = int(m.kind)
        self.px[i], self.py[i], self.pyaw[i] = p.x, p.y, p.yaw
        self.plen[i], self.pcurv[i] = p.length, p.curvature
        self.spin_to[i] = yaw_of(m.turn_to)
        self.limit[i] = self._limit(p)
        self.exit[i] = exit_to
        self.need[i] = need_at(p, self.reach)
        self.release[i] = release_at(p, self.reach)
        self.sigma[i] = 0.0
        self.heading[i] = m.turn_to if m.kind == Kind.SPIN else m.heading
        self.dirty[i] = True

    def _advance(self, i: int) -> None:
        """AGV i finished its maneuver (or idles): take the next one from its route."""
        kind = int(self.kind[i])
        if kind in (int(Kind.STRAIGHT), int(Kind.LEFT), int(Kind.RIGHT), int(Kind.START)):
            old = int(self.zone[i])
            if self.behind[i] >= 0:  # long gone: release it now
                self._release(i)
            self.zone[i] = self.exit[i]
            self.behind[i] = old
            d = self._direction(old, int(self.exit[i]))
            self.place[i] = Place(opposite(d))
            self.heading[i] = d
        elif kind == int(Kind.STOP):
            self.place[i] = Place.CENTRE
        elif kind == int(Kind.WAIT) and self.dwelling[i] is not None:
            self._dwelt(i)
        if not self.todo[i]:
            self._expand(i)
        if self.todo[i]:
            m, zone, exit_to = self.todo[i].popleft()
            if m.kind == Kind.WAIT:
                entry = self.route[i].popleft()
                assert isinstance(entry, Dwell)
                self.dwelling[i] = entry
                self.until[i] = self.t + entry.seconds
            self._set(i, m, zone, exit_to)
        else:
            self.kind[i] = IDLE
            self.dirty[i] = True

    def _expand(self, i: int) -> None:
        """Turn the front of AGV i's route into maneuvers (a stop where it ends)."""
        zone, place, heading = int(self.zone[i]), self.place[i], int(self.heading[i])
        route = self.route[i]
        if route and isinstance(route[0], int):
            u = int(route[0])
            moves, _ = transition(place, heading, self._direction(zone, u), self.params.can_spin)
            if moves[0].kind in TURNS and not self._holds(i, u):
                # a turning AGV reaches into the zones before and after at once: without the
                # one after, stop at the centre (clear of both) and go on from there
                self.todo[i].append((transition(place, heading, STAY)[0][0], zone, -1))
                return
            route.popleft()
            self.pending[i] -= 1
            for m in moves:
                self.todo[i].append((m, zone, u if m.exit != STAY else -1))
        elif place != Place.CENTRE:  # the route ends, or a station comes: stop at the centre
            moves, _ = transition(place, heading, STAY)
            self.todo[i].append((moves[0], zone, -1))
        elif route:  # at the centre with a station visit next
            assert isinstance(route[0], Dwell)
            self.todo[i].append((Maneuver(Kind.WAIT, heading, STAY, heading), zone, -1))

    def _dwelt(self, i: int) -> None:
        d = self.dwelling[i]
        assert d is not None
        self.dwelling[i] = None
        self.until[i] = np.inf
        if d.delivery:
            m = self.setup.missions[d.mission]
            self.metrics.missions_completed += 1
            self.metrics.mission_seconds.append(self.t - m.release)

    def _release(self, i: int) -> None:
        v = int(self.behind[i])
        q = self.queue[v]
        assert q and q[0] == i, "a zone was released by an AGV that did not hold it"
        q.popleft()
        self.behind[i] = -1
        self.head[v] = q[0] if q else -1
        if q:
            self.dirty[q[0]] = True

    def _holds(self, i: int, v: int) -> bool:
        return bool(self.head[v] == i)

    def _limit(self, p: Primitive) -> float:
        a = self.params
        return speed_limit(p, a.max_speed, a.lateral_acceleration, a.turn_rate)

    def _look(self, i: int) -> None:
        """Where AGV i must have stopped (metres along its maneuver) and the speed limits of
        the maneuvers ahead, from its maneuvers, route and the zones it holds."""
        self.cap_start[i] = 0.0
        self.cap_limit[i] = np.inf
        kind = int(self.kind[i])
        if kind in (IDLE, int(Kind.WAIT), int(Kind.SPIN)):
            self.stop[i] = 0.0
            return
        if self.exit[i] >= 0 and not self._holds(i, int(self.exit[i])):
            self.stop[i] = max(0.0, self.need[i] - MARGIN)
            return
        if kind == int(Kind.STOP):
            self.stop[i] = self.plen[i]
            return
        offset = float(self.plen[i])
        zone = int(self.exit[i])
        d = self._direction(int(self.zone[i]), zone)
        place, heading = Place(opposite(d)), d
        ahead: list[tuple[Maneuver, int, int]] = list(self.todo[i])
        k = 0
        stop = offset
        entries = iter(self.route[i])
        while k < LOOKAHEAD:
            if not ahead:
                entry = next(entries, None)
                if isinstance(entry, int):
                    moves, _ = transition(
                        place, heading, self._direction(zone, entry), self.params.can_spin
                    )
                    ahead = [(m, zone, entry if m.exit != STAY else -1) for m in moves]
                else:  # route end or a station: a stop at this zone's centre
                    ahead = [(transition(place, heading, STAY)[0][0], zone, -1)]
            m, mzone, exit_to = ahead.pop(0)
            cx, cy = self.centre(mzone)
            p = primitive(m, (float(cx), float(cy)), self.size)
            if m.kind in (Kind.SPIN, Kind.WAIT):
                stop = offset
                break
            self.cap_start[i, k] = offset
            self.cap_limit[i, k] = self._limit(p)
            k += 1
            if m.kind == Kind.STOP or (m.kind in TURNS and not self._holds(i, exit_to)):
                stop = offset + self.size / 2  # it will stop at the centre (see _expand)
                break
            if exit_to >= 0 and not self._holds(i, exit_to):
                stop = offset + need_at(p, self.reach) - MARGIN
                break
            offset += p.length
            stop = offset
            if exit_to >= 0:
                place, heading, zone = Place(opposite(m.exit)), m.exit, exit_to
        self.stop[i] = stop

    # the tick ------------------------------------------------------------------------------

    def _reference(self) -> Reference:
        s = self.sigma
        x, y, yaw = along(self.px, self.py, self.pyaw, self.pcurv, s)
        a, dt = BRAKING * self.params.acceleration, self.options.dt
        left = np.maximum(self.stop - s, 0.0)
        v = np.minimum(
            self.limit, np.minimum(np.sqrt(2 * a * left), left / dt + 0.02 * (left > DONE))
        )
        # the limits ahead as seen from where the AGV will be at the end of this tick: the
        # physical speed lags the reference by a tick, and must be down by the turn's border
        soon = s + self.state.v * dt
        ahead = np.maximum(self.cap_start - soon[:, None], 0.0)
        caps = np.sqrt(np.minimum(self.cap_limit, 1e6) ** 2 + 2 * a * ahead).min(axis=1)
        v = np.minimum(v, caps)
        still = (self.kind == IDLE) | (self.kind == int(Kind.WAIT)) | (self.kind == int(Kind.SPIN))
        v = np.where(still, 0.0, v)
        yaw = np.where(self.kind == int(Kind.SPIN), self.spin_to, yaw)
        return Reference(x, y, wrap(yaw), np.where(still, 0.0, self.pcurv), v)

    def _project(self) -> NDArray[np.float64]:
        """Metres along each AGV's maneuver to the point nearest the AGV itself: progress is
        what the AGV did, not what it was told (zones are released on it)."""
        return progress(self.px, self.py, self.pyaw, self.pcurv, self.state.x, self.state.y)

    def tick(self) -> None:
        """Advance the whole stack by one time step."""
        self._dispatch()
        if self._plan_due():
            self._plan()
        for i in np.flatnonzero(self.kind == IDLE).tolist():
            if self.route[i]:
                self._advance(i)
        for i in np.flatnonzero(self.dirty).tolist():
            self._look(i)
        self.dirty[:] = False
        ref = self._reference()
        brake = safety_stops(self.state, ref.v, self.params, self.options.dt, ref.curvature)
        # belt and braces: whatever the profile says, no AGV reaches into a zone it does not hold
        ahead = np.maximum(self.exit, 0)
        brake |= (self.exit >= 0) & (self.head[ahead] != self.ids) & (self.sigma >= self.need)
        before = self.state
        command = track(before, ref, self.params, brake)
        self.state = step(before, command, self.options.dt, self.params)
        self.t = (self.ticks + 1) * self.options.dt
        self.ticks += 1
        moved = self.state.odometer - before.odometer
        travelling = ~np.isin(self.kind, (IDLE, int(Kind.WAIT), int(Kind.SPIN)))
        along = np.clip(self._project(), self.sigma, self.plen)  # never back: progress is kept
        self.sigma = np.where(travelling, along, self.sigma)
        self._measure(brake, moved)
        for i in np.flatnonzero((self.behind >= 0) & (self.sigma >= self.release)).tolist():
            self._release(i)
        spun = (self.kind == int(Kind.SPIN)) & (np.abs(wrap(self.state.yaw - self.spin_to)) < SPUN)
        done = travelling & (self.plen - self.sigma < DONE)
        dwelt = (self.kind == int(Kind.WAIT)) & (self.until <= self.t + 1e-9)
        for i in np.flatnonzero(done | spun | dwelt).tolist():
            self._advance(i)

    def _measure(self, brake: NDArray[np.bool_], moved: NDArray[np.float64]) -> None:
        m = self.metrics
        m.safety_stops += int((brake & ~self.braking).sum())
        self.braking = brake
        touching = contacts(self.state, self.params)
        m.collisions += max(0, touching - self.in_contact)
        self.in_contact = touching
        # Stuck: an AGV with a route that does not move (it waits for a zone for ever), or
        # one with a mission whose plan does not get it nearer its station (a livelock).
        busy = (self.pending > 0) | ~np.isin(self.kind, (IDLE, int(Kind.WAIT)))
        moving = (moved > 1e-4) | (self.kind == int(Kind.SPIN)) | ~busy
        self.last_progress = np.where(moving, self.t, self.last_progress)
        after = self.options.deadlock_after
        stuck = self.t - self.last_progress > after
        stuck |= self.working & (self.t - self.nearer_at > after)
        m.deadlocks += int((stuck & ~self.stuck).sum())
        self.stuck = stuck
        a = np.floor(-self.state.y / self.size).astype(np.int64)
        b = np.floor(self.state.x / self.size).astype(np.int64)
        rows, cols = self.setup.graph.shape
        inside = (a >= 0) & (a < rows) & (b >= 0) & (b < cols)
        np.add.at(self.occupancy, a[inside] * cols + b[inside], self.options.dt)
        self._record()

    def _record(self) -> None:
        every = self.options.record_every
        if every is not None and self.t + 1e-9 >= self.next_record:
            s = self.state
            frame = [np.full(self.n, self.t), np.arange(self.n), s.x, s.y, s.yaw, s.v, s.charge_wh]
            self.recorded.append(np.stack(frame, axis=1))
            self.next_record += every

    def run(self, progress: Progress | None = None) -> Metrics:
        """Run for the options' duration; ``progress(t)`` is called now and then."""
        total = round(self.options.duration / self.options.dt)
        report = max(1, round(1.0 / self.options.dt))
        if self.ticks == 0:
            self._record()  # the start
        while self.ticks < total:
            self.tick()
            if progress is not None and self.ticks % report == 0:
                progress(self.t)
        return self.metrics
