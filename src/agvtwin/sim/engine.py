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
from dataclasses import dataclass, field, replace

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
from agvtwin.physical.safety import Discs, contacts, obstacle_contacts, safety_stops
from agvtwin.physical.sensor import RangeScan, RangeSensor, scan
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
from agvtwin.sim.world import World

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
DRIVE = 100
"""The ``kind`` of a slow straight drive back to the zone centre (part of a detour)."""
DETOUR_SPEED = 0.3
"""m/s of that drive."""
OVERSHOOT = 0.05
"""Metres past its stop point an AGV braking normally may come before it brakes hard."""
STILL = 0.02
"""m/s under which an AGV counts as standing (a stop maneuver ends there)."""
CUT_MARGIN = 0.1
"""Metres of margin on braking distances when a route is cut before a closed zone."""
TURNS = (Kind.LEFT, Kind.RIGHT)
TURN_SLACK = 0.02
"""m/s over :attr:`Simulation.turn_entry` at which an AGV still begins a turn (else it stops
at the zone centre and spins). A turn that comes into a route late must not be taken too
fast; an AGV that comes to its route's end passes its last border no faster than a turn may
begin, so that a turn added late costs no stop."""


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
        start: the clock at the start (a run that goes on from an earlier one).
    """

    dt: float = 0.1
    duration: float = 3600.0
    dwell: float = 10.0
    deadlock_after: float = 120.0
    record_every: float | None = None
    planner: str = "epibt"
    seed: int = 0
    max_ahead: int = 6
    start: float = 0.0

    def __post_init__(self) -> None:
        if not 0 < self.dt <= MAX_DT:
            raise ParameterError(
                f"the time step must be > 0 and at most {MAX_DT:g} s (the controller and the "
                f"zone reservations are tuned to it), got {self.dt}"
            )
        if not self.duration > 0:
            raise ParameterError(f"the duration must be > 0 s, got {self.duration}")
        if not 0 <= self.start <= self.duration:
            raise ParameterError(f"the start {self.start} s is not within the run's duration")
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
        charges: each AGV's state of charge at the start (share of the battery; None: full).
        world: the true floor with its pallets and people (None: nothing but the map).
        sensor: the AGVs' range sensor (None: they carry none; needs ``world``).
        odometers: each AGV's odometer at the start (None: 0; a run that goes on).
    """

    graph: FloorGraph
    stations: dict[str, tuple[int, int]]
    starts: list[tuple[int, int]]
    headings: list[int]
    params: AgvParams
    missions: list[Mission]
    charges: list[float] | None = None
    world: World | None = None
    sensor: RangeSensor | None = None
    odometers: list[float] | None = None


@dataclass(frozen=True)
class Dwell:
    """A route entry: stop at the zone centre for ``seconds`` (a station visit; on a charger,
    ``mission`` is -1 and the AGV charges until its target or the time is up)."""

    seconds: float
    mission: int
    delivery: bool
    charge: bool = False


@dataclass(frozen=True)
class Notice:
    """Something the fleet did that the twin hears of (the engine's outbox).

    ``what`` is one of ``assigned`` (``value``: the mission), ``delivered`` (the mission),
    ``charging`` (the charger's name), ``charged``, ``replanned`` (the zone that was closed).
    """

    t: float
    agv: int
    what: str
    value: int | str | None = None


@dataclass
class Metrics:
    """What a run measured (see :meth:`Simulation.metrics`)."""

    missions_released: int = 0
    missions_completed: int = 0
    mission_seconds: list[float] = field(default_factory=list)
    collisions: int = 0
    obstacle_contacts: int = 0
    safety_stops: int = 0
    deadlocks: int = 0
    plan_steps: int = 0
    plan_seconds: float = 0.0
    charging_events: int = 0
    replans: int = 0
    map_changes: int = 0
    min_soc: float = 1.0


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
        turn = primitive(transition(Place.W, 0, 3)[0][0], (0.0, 0.0), self.size)
        radius = 1.0 / abs(turn.curvature)
        self.turn_entry = min(
            math.sqrt(params.lateral_acceleration * radius), params.turn_rate * radius
        )
        """The fastest an AGV may begin a 90-degree turn: the physical limits, without the
        headroom the turn's own profile keeps (it slows down to that within the turn)."""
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
        self.blocked = np.zeros(self.lattice.n_vertices, dtype=np.bool_)
        """Zones closed to AGVs (by the twin, from a new map, or by an operator)."""
        self.plan_lattice = self.lattice
        """What the second layer plans on: the floor without the edges into closed zones."""
        self.planner = self._make_planner()
        # the second layer: planned positions, missions
        self.front = starts.copy()
        self.mission: list[Mission | None] = [None] * n
        self.working = np.zeros(n, dtype=np.bool_)  # holds a mission (at the planned level)
        self.phase = np.zeros(n, dtype=np.int64)  # 0: to the origin, 1: to the destination
        self.waiting: deque[Mission] = deque()
        self.can_park = parking_zones(self.lattice, list(self.stations.values()))
        self.park = np.full(n, -1, dtype=np.int64)  # each idle AGV's parking zone (-1: none)
        self.claimed: set[int] = set()
        self.future: deque[Mission] = deque(sorted(setup.missions, key=lambda m: m.release))
        self.by_id = {m.id: m for m in setup.missions}
        self.next_plan = options.start
        self.errand = np.full(n, -1, dtype=np.int64)  # the charger each AGV is sent to, -1
        self.errand_name: list[str | None] = [None] * n
        self.errand_planned = np.zeros(n, dtype=np.bool_)  # its visit is on the route
        self.charge_to = np.zeros(n)  # Wh at which it leaves the charger
        self.charge_for = np.zeros(n)  # seconds it stays at most
        self.charging = np.zeros(n, dtype=np.bool_)  # standing on a charger, charging
        self.reserved = np.zeros(n, dtype=np.bool_)  # to get no new mission (e.g. low battery)
        self.notices: list[Notice] = []
        self.scans: list[RangeScan] = []
        self.next_scan = options.start
        self.cut_at = np.full(n, -1, dtype=np.int64)  # each AGV's blocked exit when aborting
        self.detour: list[deque[tuple[float, float, float, float]]] = [deque() for _ in range(n)]
        self.detouring = np.zeros(n, dtype=np.bool_)
        self.kept: list[list[int]] = [[] for _ in range(n)]  # zones held while aborting
        self.frozen = np.zeros(n, dtype=np.bool_)  # a simulated fault: the drive does not move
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
        charges = 1.0 if setup.charges is None else np.asarray(setup.charges, dtype=np.float64)
        self.state = fleet(cx, cy, self.pyaw, params, charges)
        if setup.odometers is not None:
            self.state = replace(self.state, odometer=np.array(setup.odometers, dtype=np.float64))
        self.truth = setup.world
        if self.truth is not None:
            self.truth.attach(self.lattice, self.size, self.cols)
        self.touching_obstacles = 0
        self.t = options.start
        self.ticks = 0
        self.metrics = Metrics()
        self.last_progress = np.full(n, options.start)
        self.aim = np.full(n, -1, dtype=np.int64)  # each AGV's planned target ...
        self.best = np.zeros(n, dtype=np.int64)  # ... the nearest it got to it ...
        self.nearer_at = np.full(n, options.start)  # ... and when
        self.stuck = np.zeros(n, dtype=np.bool_)
        self.braking = np.zeros(n, dtype=np.bool_)
        self.in_contact = 0
        self.occupancy = np.zeros(graph.n_zones)
        self.recorded: list[NDArray[np.float64]] = []
        self.next_record = options.start

    def _make_planner(self) -> EpibtPlanner | PaperPlanner:
        """A planner on :attr:`plan_lattice` (made anew when zones close or open)."""
        options, n = self.options, self.n
        if options.planner == "epibt":
            # no clock (think=inf, 3 sweeps): the same plans on any machine
            planner = EpibtPlanner(
                self.plan_lattice, n, model="mapf", depth=PLAN_DEPTH, seed=options.seed,
                tables=self.tables, think=math.inf, sweeps=3, acyclic=True,
            )  # fmt: skip
            planner.STALL = STALL_STEPS
            planner.ESCAPES = ESCAPES
            # waiting costs a real AGV nothing, a move back and forth a stop, a spin and a
            # start: AGVs wait for their way to open instead of shuttling (unlike on LoRR)
            planner.RESTLESS = False
            return planner
        return PaperPlanner(
            self.plan_lattice, n, seed=options.seed, tables=self.tables, turning=False
        )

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
        heading_somewhere |= (self.errand >= 0) & ~self.errand_planned
        return bool((heading_somewhere & (self.pending <= 1)).any())

    def _parking(self) -> None:
        """Send each idle AGV to the nearest free parking zone: in the open, not a station,
        and with no other AGV parked beside it, so that traffic can pass between parked AGVs
        (an AGV left where it finished blocks the station, or seals an aisle). When every
        such zone is taken, zones beside parked AGVs are used too."""
        nbr = self.plan_lattice.nbr
        for i in range(self.n):
            if self.mission[i] is not None or self.errand[i] >= 0:
                if self.park[i] >= 0:
                    self.claimed.discard(int(self.park[i]))
                    self.park[i] = -1
                continue
            if self.park[i] >= 0:
                continue
            free = self.can_park & ~self.blocked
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
        errands = self.errand >= 0
        target[errands] = self.errand[errands]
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
        arrived = (self.errand >= 0) & ~self.errand_planned & (self.front == self.errand)
        for i in np.flatnonzero(arrived).tolist():
            self.route[i].append(Dwell(float(self.charge_for[i]), -1, False, charge=True))
            self.errand_planned[i] = True
            self.dirty[i] = True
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
        free = np.flatnonzero(~self.working & (self.errand < 0) & ~self.reserved)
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
            self.notices.append(Notice(self.t, best, "assigned", m.id))
            free = np.delete(free, k)
        self.waiting.extendleft(reversed(unserved))  # in release order, first in line

    # what the twin may do -------------------------------------------------------------------

    def send_to_charger(self, i: int, station: str, until_wh: float, seconds: float) -> None:
        """Send AGV i (without a mission) to charge at ``station`` until ``until_wh`` or for
        at most ``seconds``; the second layer plans its way there.

        Raises:
            ParameterError: for an unknown station, or an AGV that has work.
        """
        if station not in self.stations:
            raise ParameterError(f"unknown charging station {station!r}")
        if self.mission[i] is not None or self.errand[i] >= 0:
            raise ParameterError(f"AGV {i} has a mission or errand; send it to charge after it")
        self.errand[i] = self.stations[station]
        self.errand_name[i] = station
        self.errand_planned[i] = False
        self.charge_to[i], self.charge_for[i] = until_wh, seconds
        if self.park[i] >= 0:
            self.claimed.discard(int(self.park[i]))
            self.park[i] = -1

    def hold_back(self, i: int, held: bool) -> None:
        """Give AGV i no new missions (``held``), or let it have them again."""
        self.reserved[i] = held

    def close_zones(self, closed: NDArray[np.bool_]) -> list[int]:
        """Close exactly the zone vertices ``closed`` to AGVs (and open the others).

        The second layer plans round closed zones from now on (an AGV that stands in one
        stays until it opens). An AGV whose route crosses a
        newly closed zone is replanned: its route is cut back before that zone (the station
        visits after it are undone), and one that is heading into it goes back to the centre
        of the zone it is in first. Returns the AGVs replanned.
        """
        closed = np.asarray(closed, dtype=np.bool_)
        if np.array_equal(closed, self.blocked):
            return []
        newly = closed & ~self.blocked
        self.blocked = closed.copy()
        # as in eq. (1), a closed zone's row and column of H are zero: no way in or out (an
        # AGV standing in one waits until it opens; distances stay symmetric)
        nbr = self.lattice.nbr.copy()
        nbr[(nbr >= 0) & closed[np.maximum(nbr, 0)]] = -1
        nbr[closed] = -1
        self.plan_lattice = Lattice(self.lattice.vertex_of_zone, self.lattice.zone_of_vertex, nbr)
        self.tables = DistanceTables(self.plan_lattice)
        self.planner = self._make_planner()
        self.metrics.map_changes += 1
        for i in np.flatnonzero(self.park >= 0).tolist():
            if closed[self.park[i]]:
                self.claimed.discard(int(self.park[i]))
                self.park[i] = -1
        hit = [i for i in range(self.n) if self._cut(i, newly)]
        hit = list(dict.fromkeys(hit + self._cascade(hit)))
        self.metrics.replans += len(hit)
        for i in hit:
            self.notices.append(Notice(self.t, i, "replanned"))
        self.dirty[:] = True
        return hit

    def _chain(self, i: int) -> list[tuple[int, float, str, int]]:
        """The zones AGV i's footprint is to reach into, in order, each as ``(zone, metres the
        AGV drives before it first reaches into it, where it is planned: "exit" (the current
        maneuver's), "todo" or "route", its index there)``."""
        out: list[tuple[int, float, str, int]] = []
        kind, sigma = int(self.kind[i]), float(self.sigma[i])
        offset = max(float(self.plen[i]) - sigma, 0.0) if kind != IDLE else 0.0
        zone, place, heading = int(self.zone[i]), self.place[i], int(self.heading[i])
        if self.cut_at[i] >= 0:  # aborting: its route begins at its zone's centre, after the
            offset, place = 1e6, Place.CENTRE  # way back (far beyond any braking distance)
        elif self.exit[i] >= 0:
            out.append((int(self.exit[i]), float(self.need[i]) - sigma, "exit", 0))
            d = self._direction(zone, int(self.exit[i]))
            zone, place, heading = int(self.exit[i]), Place(opposite(d)), d
        elif kind == int(Kind.STOP):
            place = Place.CENTRE
        planned = [(m, z, e, "todo", k) for k, (m, z, e) in enumerate(self.todo[i])]
        for m, mzone, ex, where, k in planned:
            cx, cy = self.centre(mzone)
            p = primitive(m, (float(cx), float(cy)), self.size)
            if ex >= 0:
                out.append((ex, offset + need_at(p, self.reach), where, k))
                zone, place, heading = ex, Place(opposite(m.exit)), m.exit
            elif m.kind == Kind.STOP:
                place = Place.CENTRE
            elif m.kind == Kind.SPIN:
                heading = m.turn_to
            offset += p.length
        for k, entry in enumerate(self.route[i]):
            if not isinstance(entry, int):
                offset += self.size  # a station visit: it stands there first
                continue
            moves, _ = transition(
                place, heading, self._direction(zone, entry), self.params.can_spin
            )
            cx, cy = self.centre(zone)
            for m in moves:
                p = primitive(m, (float(cx), float(cy)), self.size)
                if m.exit != STAY:
                    out.append((entry, offset + need_at(p, self.reach), "route", k))
                offset += p.length
            d = self._direction(zone, entry)
            zone, place, heading = entry, Place(opposite(d)), d
        return out

    def _cut(self, i: int, closed: NDArray[np.bool_]) -> bool:
        """Cut AGV i's plan back before the first zone of ``closed`` on it (see
        :meth:`close_zones`); False when none is on it.

        An AGV that can stop before that zone at its planned braking keeps everything before
        it. One that cannot (or is in the maneuver that enters it) brakes as hard as it can,
        keeps the zones it may still reach while it does (they stay held until it is back),
        and then goes back to the centre of the zone it is in.
        """
        chain = self._chain(i)
        hit = next((c for c in chain if closed[c[0]]), None)
        if hit is None:
            return False
        v = float(self.state.v[i])
        planned = v * v / (2 * BRAKING * self.params.acceleration)
        if hit[2] != "exit" and hit[1] > planned + CUT_MARGIN:
            self._drop_from(i, hit[2], hit[3])
            kept = [c[0] for c in chain[: chain.index(hit)]]
            self.front[i] = kept[-1] if kept else self.zone[i]
            return True
        hard = v * v / (2 * self.params.brake_deceleration) + CUT_MARGIN
        reach = [c for c in chain if c[1] <= hard]
        rest = next((c for c in chain if c[1] > hard), None)
        if rest is not None:
            self._drop_from(i, rest[2], rest[3])
        self.kept[i] = [c[0] for c in reach]  # released when it is back at its zone's centre
        self.todo[i].clear()
        route = self.route[i]
        while route:  # what is left of it lies within reach: dequeued at the end, not now
            entry = route.pop()
            if isinstance(entry, Dwell):
                self._undo_visit(i, entry)
            else:
                self.pending[i] -= 1
        self.cut_at[i] = hit[0]
        self.front[i] = self.zone[i]
        return True

    def _drop_from(self, i: int, where: str, k: int) -> None:
        """Drop AGV i's plan from its current maneuver's exit, its k-th todo maneuver or its
        k-th route entry on."""
        if where == "exit":
            self._drop_from(i, "todo", 0)
            self._unqueue(i, int(self.exit[i]))
        elif where == "todo":
            todo = self.todo[i]
            while len(todo) > k:
                _, _, e = todo.pop()
                if e >= 0:
                    self._unqueue(i, e)
            self._drop_route(i, 0)
        elif where == "route":
            self._drop_route(i, k)

    def _cascade(self, cut: list[int]) -> list[int]:
        """AGVs planned into the zone where a cut AGV now stays, after it: cut them before it
        too (or they would wait for it for ever, and two AGVs would be planned into one zone),
        and so on for them. Returns the AGVs cut this way."""
        more: list[int] = []
        todo = list(cut)
        while todo:
            i = todo.pop()
            stay = int(self.front[i])
            q = list(self.queue[stay])
            if i not in q:
                continue
            after = [j for j in q[q.index(i) + 1 :] if j != i]
            only = np.zeros(self.lattice.n_vertices, dtype=np.bool_)
            only[stay] = True
            for j in dict.fromkeys(after):
                if self._cut(j, only):
                    more.append(j)
                    todo.append(j)
        return more

    def _drop_route(self, i: int, k: int) -> None:
        """Drop AGV i's route entries from the k-th on, undoing their station visits."""
        route = self.route[i]
        while len(route) > k:
            entry = route.pop()
            if isinstance(entry, Dwell):
                self._undo_visit(i, entry)
            else:
                self._unqueue(i, entry)
                self.pending[i] -= 1

    def _undo_visit(self, i: int, d: Dwell) -> None:
        if d.charge:
            self.errand_planned[i] = False
        elif d.delivery:  # the delivery is to be planned again
            newer = self.mission[i]
            if newer is not None and newer.id != d.mission:  # given meanwhile: back in line
                self.waiting.appendleft(newer)
            self.mission[i] = self.by_id[d.mission]
            self.working[i] = True
            self.phase[i] = 1
            self.notices.append(Notice(self.t, i, "assigned", d.mission))
        else:
            self.phase[i] = 0

    def _unqueue(self, i: int, v: int, first: bool = False) -> None:
        """Take AGV i's last (or ``first``) place in zone v's queue."""
        q = self.queue[v]
        places = range(len(q)) if first else range(len(q) - 1, -1, -1)
        for k in places:
            if q[k] == i:
                del q[k]
                break
        head = q[0] if q else -1
        if head != self.head[v]:
            self.head[v] = head
            if head >= 0:
                self.dirty[head] = True

    def _start_detour(self, i: int) -> None:
        """AGV i stands short of a zone that was closed: spin to face its own zone's centre,
        drive there slowly, and spin to the nearest of the four headings."""
        cx, cy = self.centre(int(self.zone[i]))
        x, y, yaw = float(self.state.x[i]), float(self.state.y[i]), float(self.state.yaw[i])
        d = math.hypot(float(cx) - x, float(cy) - y)
        steps = self.detour[i]
        if d > 2 * DONE:
            face = math.atan2(float(cy) - y, float(cx) - x)
            steps.append((face, x, y, 0.0))
            steps.append((face, x, y, d))
            yaw = face
        heading = round(-yaw / (math.pi / 2)) % 4  # headings count clockwise: 0 E, 1 S, ...
        steps.append((yaw_of(heading), float(cx), float(cy), 0.0))
        self.heading[i] = heading
        self.detouring[i] = True
        self._detour_step(i)

    def _detour_step(self, i: int) -> None:
        yaw, x, y, length = self.detour[i].popleft()
        self.kind[i] = DRIVE if length > 0 else int(Kind.SPIN)
        self.px[i], self.py[i], self.pyaw[i] = x, y, (yaw if length > 0 else self.state.yaw[i])
        self.plen[i], self.pcurv[i] = length, 0.0
        self.spin_to[i] = yaw
        self.limit[i] = DETOUR_SPEED
        self.exit[i] = -1
        self.need[i] = self.release[i] = np.inf
        self.sigma[i] = 0.0
        self.dirty[i] = True

    def _detoured(self, i: int) -> None:
        """AGV i is back at its zone's centre: let go of the zones it kept while it braked
        (its oldest places in their queues: a new route may have queued it there again) and
        of the one behind."""
        self.place[i] = Place.CENTRE
        if self.behind[i] >= 0:  # first: its place there heads that queue
            self._release(i)
        for v in self.kept[i]:
            if v != self.zone[i] and i in self.queue[v]:
                self._unqueue(i, v, first=True)
        self.kept[i] = []
        self.cut_at[i] = -1
        self.detouring[i] = False
        self.kind[i] = IDLE

    def path_of(self, i: int) -> list[int]:
        """AGV i's way as the twin shows it: the zones it is in and holds, its planned route,
        then the shortest way on from there to its current target (vertex ids)."""
        way = [int(self.zone[i])]
        if self.exit[i] >= 0 and self.cut_at[i] < 0:
            way.append(int(self.exit[i]))
        way += [e for _, _, e in self.todo[i] if e >= 0]
        way += [e for e in self.route[i] if isinstance(e, int)]
        target = int(self._targets().target[i])
        row = self.tables.row(target)
        v, nbr = way[-1], self.plan_lattice.nbr
        while row[v] > 0 and row[v] < UNREACHABLE and len(way) < 4 * self.lattice.n_vertices:
            v = next(int(u) for u in nbr[v] if u >= 0 and row[u] == row[v] - 1)
            way.append(v)
        return way

    def released(self, i: int) -> int:
        """How many zones of AGV i's way ahead it holds (may drive into now)."""
        way = self.path_of(i)[1:]
        count = 0
        for v in way:
            if not self._holds(i, v):
                break
            count += 1
        return count

    def unstick(self, i: int) -> None:
        """Have the next plan step start an escape (a complete plan, LaCAM, in a region) for
        AGV i, as if it had been stuck for long (EPIBT only; the paper's planner has none)."""
        if isinstance(self.planner, EpibtPlanner):
            self.planner.still[i] = max(int(self.planner.still[i]), self.planner.STALL)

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
        if self.kind[i] == int(Kind.SPIN):  # it faces where it spun to: so must its reference
            self.pyaw[i] = self.spin_to[i]
        if self.detouring[i]:
            if self.detour[i]:
                self._detour_step(i)
                return
            self._detoured(i)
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
                if entry.charge:
                    self.charging[i] = True
                    self.metrics.charging_events += 1
                    self.notices.append(Notice(self.t, i, "charging", self.errand_name[i]))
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
            if moves[0].kind in TURNS and not (self._holds(i, u) and self._slow_for(i, 0.0)):
                # a turning AGV reaches into the zones before and after at once: without the
                # one after, stop at the centre (clear of both) and go on from there; so too
                # when the turn came into the route too late to slow down for it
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
            m = self.by_id[d.mission]
            self.metrics.missions_completed += 1
            self.metrics.mission_seconds.append(self.t - m.release)
            self.notices.append(Notice(self.t, i, "delivered", m.id))
        if d.charge:
            self.charging[i] = False
            self.errand[i] = -1
            self.errand_planned[i] = False
            self.errand_name[i] = None
            self.notices.append(Notice(self.t, i, "charged"))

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
        return bool(self.head[v] == i and not self.blocked[v])

    def _slow_for(self, i: int, ahead: float) -> bool:
        """Whether AGV i can slow down to a turn's speed ``ahead`` metres on (90-degree turns
        all have one limit)."""
        a = BRAKING * self.params.acceleration
        v = float(self.state.v[i])
        return v * v - 2 * a * max(ahead, 0.0) <= (self.turn_entry + TURN_SLACK) ** 2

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
        if kind == DRIVE or self.cut_at[i] >= 0:  # a detour's drive, or standing to start one
            self.stop[i] = self.plen[i] if kind == DRIVE else 0.0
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
            if m.kind in TURNS and not self._slow_for(i, offset - float(self.sigma[i])):
                stop = offset + self.size / 2  # too fast for it: a stop at the centre (_expand)
                break
            self.cap_start[i, k] = offset
            self.cap_limit[i, k] = self._limit(p)
            if m.kind == Kind.STOP:  # the route may yet go on with a turn from here
                self.cap_limit[i, k] = min(self.cap_limit[i, k], self.turn_entry)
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
        dt = self.options.dt
        obstacles = None
        if self.truth is not None:
            s = self.state
            self.truth.tick(self.t, dt, s.x, s.y, self.params.footprint_radius, self.head)
            obstacles = self.truth.discs()
        ref = self._reference()
        brake = safety_stops(self.state, ref.v, self.params, dt, ref.curvature, obstacles)
        # belt and braces: whatever the profile says, no AGV reaches into a zone it does not hold
        ahead = np.maximum(self.exit, 0)
        held = (self.head[ahead] == self.ids) & ~self.blocked[ahead]
        brake |= (self.exit >= 0) & ~held & (self.sigma >= self.need)
        aborting = (self.cut_at >= 0) & ~self.detouring
        brake |= aborting | self.frozen
        # a stop point the AGV can no longer keep at its normal deceleration: brake hard
        v = self.state.v
        late = v * v / (2 * self.params.acceleration) > self.stop - self.sigma + OVERSHOOT
        brake |= late & (v > STILL)
        before = self.state
        command = track(before, ref, self.params, brake, self.charging)
        self.state = step(before, command, dt, self.params)
        self.t = self.options.start + (self.ticks + 1) * self.options.dt
        self.ticks += 1
        moved = self.state.odometer - before.odometer
        travelling = ~np.isin(self.kind, (IDLE, int(Kind.WAIT), int(Kind.SPIN)))
        along = np.clip(self._project(), self.sigma, self.plen)  # never back: progress is kept
        self.sigma = np.where(travelling, along, self.sigma)
        self._measure(brake, moved, obstacles)
        self._scan()
        for i in np.flatnonzero((self.behind >= 0) & (self.sigma >= self.release)).tolist():
            self._release(i)
        for i in np.flatnonzero(aborting & (self.state.v < 1e-3)).tolist():
            self._start_detour(i)
        spun = (self.kind == int(Kind.SPIN)) & (np.abs(wrap(self.state.yaw - self.spin_to)) < SPUN)
        done = travelling & (self.plen - self.sigma < DONE) & ~aborting
        done &= (self.kind != int(Kind.STOP)) | (self.state.v < STILL)  # a stop ends standing
        full = self.charging & (self.state.charge_wh >= self.charge_to)
        dwelt = (self.kind == int(Kind.WAIT)) & ((self.until <= self.t + 1e-9) | full)
        for i in np.flatnonzero(done | spun | dwelt).tolist():
            self._advance(i)

    def _scan(self) -> None:
        """Every sensor period, each AGV scans the true floor (the twin fuses the scans)."""
        sensor, world = self.setup.sensor, self.truth
        if sensor is None or world is None or self.t + 1e-9 < self.next_scan:
            return
        s, r = self.state, self.params.footprint_radius
        rows, cols = world.pixel(s.x, s.y)
        ranges = scan(world.occupied(s.x, s.y, r), rows, cols, s.yaw, world.resolution, sensor,
                      start=r + 2 * world.resolution)  # fmt: skip
        self.scans.append(RangeScan(self.t, s.x.copy(), s.y.copy(), s.yaw.copy(), ranges))
        self.next_scan += sensor.period

    def _measure(
        self, brake: NDArray[np.bool_], moved: NDArray[np.float64], obstacles: Discs | None
    ) -> None:
        m = self.metrics
        m.safety_stops += int((brake & ~self.braking).sum())
        self.braking = brake
        touching = contacts(self.state, self.params)
        m.collisions += max(0, touching - self.in_contact)
        self.in_contact = touching
        if obstacles is not None:
            touching = obstacle_contacts(self.state, self.params, obstacles)
            m.obstacle_contacts += max(0, touching - self.touching_obstacles)
            self.touching_obstacles = touching
        m.min_soc = min(m.min_soc, float(self.state.charge_wh.min()) / self.params.battery_wh)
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
        total = round((self.options.duration - self.options.start) / self.options.dt)
        report = max(1, round(1.0 / self.options.dt))
        if self.ticks == 0:
            self._record()  # the start
        while self.ticks < total:
            self.tick()
            if progress is not None and self.ticks % report == 0:
                progress(self.t)
        return self.metrics
