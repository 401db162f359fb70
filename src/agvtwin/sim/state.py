"""The engine's words: options, setup, the constants of its bookkeeping (the second layer's
words are :mod:`agvtwin.control.words`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from agvtwin.control.runtime import PLANNERS, ControlOptions
from agvtwin.control.words import Dwell, Metrics, Mission, Notice
from agvtwin.errors import ParameterError
from agvtwin.floor.graph import FloorGraph
from agvtwin.maneuver.machine import Kind
from agvtwin.physical.model import AgvParams
from agvtwin.physical.sensor import RangeSensor
from agvtwin.sim.link import LinkOptions
from agvtwin.sim.world import World

__all__ = ["Dwell", "Metrics", "Notice", "Progress", "Setup", "SimOptions"]

SIM_PLANNERS = PLANNERS
"""Planners the simulation can drive (those of the second layer)."""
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

    @property
    def control(self) -> ControlOptions:
        """What of these options the second layer plans with."""
        return ControlOptions(self.planner, self.seed, self.dwell, self.max_ahead, self.start)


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


Progress = Callable[[float], None]
