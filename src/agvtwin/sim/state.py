"""The engine's shared words and state: options, setup, route entries, notices, metrics, the
constants of its bookkeeping, and :class:`EngineState`, the attributes all its layers share.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from agvtwin.errors import ParameterError
from agvtwin.floor.graph import FloorGraph
from agvtwin.maneuver.machine import Kind, Maneuver, Place
from agvtwin.physical.model import AgvParams, FleetState
from agvtwin.physical.sensor import RangeScan, RangeSensor
from agvtwin.planning.lattice import Lattice
from agvtwin.planning.lifelong import (
    DistanceTables,
    EpibtPlanner,
    Goals,
    PaperPlanner,
)
from agvtwin.sim.link import Link, LinkOptions
from agvtwin.sim.missions import Mission
from agvtwin.sim.reservations import Reservations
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
        link: which control layers run in the twin, and the link to the vehicles.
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
    link: LinkOptions = field(default_factory=LinkOptions)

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
        steps = self.link.feedback / self.dt
        if abs(steps - round(steps)) > 1e-6 or round(steps) < 1:
            raise ParameterError(
                f"the pose feedback period ({self.link.feedback:g} s) must be a whole number of "
                f"time steps (dt = {self.dt:g} s)"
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


class EngineState:
    """What every layer of the engine reads and writes, one entry per AGV (or zone vertex).

    :class:`~agvtwin.sim.engine.Simulation` sets it all up; the layers are mixins over it:
    :mod:`~agvtwin.sim.second_layer` (missions, plans, zone queues),
    :mod:`~agvtwin.sim.closures` (zones closed by the twin), :mod:`~agvtwin.sim.first_layer`
    (maneuvers, zone holding, speed profiles).
    """

    setup: Setup
    options: SimOptions
    params: AgvParams
    lattice: Lattice
    size: float
    cols: int
    turn_entry: float
    reach: float
    n: int
    stations: dict[str, int]
    tables: DistanceTables
    blocked: NDArray[np.bool_]
    plan_lattice: Lattice
    planner: EpibtPlanner | PaperPlanner
    # the second layer: planned positions, missions, errands
    front: NDArray[np.int32]
    mission: list[Mission | None]
    working: NDArray[np.bool_]
    phase: NDArray[np.int64]
    waiting: deque[Mission]
    can_park: NDArray[np.bool_]
    park: NDArray[np.int64]
    claimed: set[int]
    hold: NDArray[np.int64]
    _to_mouth: dict[int, NDArray[np.int64]]
    future: deque[Mission]
    by_id: dict[int, Mission]
    next_plan: float
    errand: NDArray[np.int64]
    errand_name: list[str | None]
    errand_planned: NDArray[np.bool_]
    charge_to: NDArray[np.float64]
    charge_for: NDArray[np.float64]
    charging: NDArray[np.bool_]
    reserved: NDArray[np.bool_]
    unfit: dict[int, frozenset[str]]
    absent: NDArray[np.bool_]
    notices: list[Notice]
    scans: list[RangeScan]
    next_scan: float
    # closures: aborts and detours
    cut_at: NDArray[np.int64]
    detour: list[deque[tuple[float, float, float, float]]]
    detouring: NDArray[np.bool_]
    kept: list[list[int]]
    frozen: NDArray[np.bool_]
    # routes and zone queues (the two layers' meeting point)
    route: list[deque[int | Dwell]]
    todo: list[deque[tuple[Maneuver, int, int]]]
    pending: NDArray[np.int64]
    reservations: Reservations
    link: Link
    segments: list[list[list[float]]]  # each AGV's maneuvers ahead, as its trajectory
    sent: list[object]  # the trajectory last sent to each AGV
    queue: list[deque[int]]  # reservations.queue and .head, for reading
    ids: NDArray[np.int64]
    head: NDArray[np.int64]
    # the first layer: the current maneuver of each AGV
    zone: NDArray[np.int64]
    place: list[Place]
    heading: NDArray[np.int64]
    kind: NDArray[np.int64]
    exit: NDArray[np.int64]
    behind: NDArray[np.int64]
    release: NDArray[np.float64]
    need: NDArray[np.float64]
    px: NDArray[np.float64]
    py: NDArray[np.float64]
    pyaw: NDArray[np.float64]
    plen: NDArray[np.float64]
    pcurv: NDArray[np.float64]
    spin_to: NDArray[np.float64]
    limit: NDArray[np.float64]
    sigma: NDArray[np.float64]
    until: NDArray[np.float64]
    dwelling: list[Dwell | None]
    stop: NDArray[np.float64]
    cap_start: NDArray[np.float64]
    cap_limit: NDArray[np.float64]
    dirty: NDArray[np.bool_]
    # the physical layer and the measurements
    state: FleetState
    truth: World | None
    touching_obstacles: int
    t: float
    ticks: int
    metrics: Metrics
    last_progress: NDArray[np.float64]
    aim: NDArray[np.int64]
    best: NDArray[np.int64]
    nearer_at: NDArray[np.float64]
    stuck: NDArray[np.bool_]
    braking: NDArray[np.bool_]
    in_contact: int
    occupancy: NDArray[np.float64]
    recorded: list[NDArray[np.float64]]
    next_record: float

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

    def _zone_of(self, v: int) -> list[int]:
        """Zone ``[row, column]`` of vertex v (as messages name it)."""
        a, b = divmod(int(self.lattice.zone_of_vertex[v]), self.cols)
        return [a, b]

    def _direction(self, v: int, u: int) -> int:
        return int(np.flatnonzero(self.lattice.nbr[v] == u)[0])

    def world(
        self, x: NDArray[np.float64], y: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """World coordinates of grid-frame points."""
        return self.setup.graph.geometry.corner.apply(x, y)

    # what one layer asks of another (each is defined in its layer's mixin) -------------------

    def _make_planner(self) -> EpibtPlanner | PaperPlanner:
        raise NotImplementedError  # second_layer.SecondLayer

    def _targets(self) -> Goals:
        raise NotImplementedError  # second_layer.SecondLayer

    def _holds(self, i: int, v: int) -> bool:
        raise NotImplementedError  # first_layer.FirstLayer

    def _release(self, i: int) -> None:
        raise NotImplementedError  # first_layer.FirstLayer

    def _seen(self, agvs: NDArray[np.int64], zones: NDArray[np.int64]) -> NDArray[np.bool_]:
        raise NotImplementedError  # first_layer.FirstLayer

    def _detour_step(self, i: int) -> None:
        raise NotImplementedError  # closures.Closures

    def _detoured(self, i: int) -> None:
        raise NotImplementedError  # closures.Closures
