"""The one boundary between the twin and the vehicles: :class:`VehicleAdapter`.

Like openTCS's ``VehicleCommAdapter``, one protocol stands for any way of reaching AGVs: the
in-process simulator (:mod:`agvtwin.adapters.sim`) now, VDA 5050 over MQTT later. The twin
reads the vehicles only through it (their state as twin events, their range scans) and acts on
them only through it (the second control layer's commands). The twin owns this protocol and
the adapters implement it, so that dependencies point one way (``twin`` < ``adapters``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

from agvtwin.physical.sensor import RangeScan
from agvtwin.twin.events import Event, Zone


@dataclass(frozen=True)
class MissionInfo:
    """A transport mission as the second layer knows it.

    Attributes:
        id: its number; ``origin`` and ``destination`` its stations; ``release`` when it
            became known.
        status: ``waiting`` (for an AGV), ``assigned`` or ``delivered``.
        agv: the AGV that carries or carried it.
        delivered: when it was delivered.
    """

    id: int
    origin: str
    destination: str
    release: float
    status: str = "waiting"
    agv: str | None = None
    delivered: float | None = None


@dataclass(frozen=True)
class Pose:
    """Where an AGV is now, between its state reports (VDA 5050's visualization topic):
    world frame, ``speed`` m/s."""

    agv: str
    x: float
    y: float
    yaw: float
    speed: float


class VehicleAdapter(Protocol):
    """How the twin reaches a fleet."""

    @property
    def names(self) -> Sequence[str]:
        """The AGVs' names, in a fixed order (index ``i`` is AGV ``names[i]``)."""
        ...

    @property
    def now(self) -> float:
        """The fleet's clock, seconds."""
        ...

    def advance(self, until: float) -> None:
        """Let the fleet run until time ``until`` (a real fleet runs on its own clock: take in
        what it reported and send it what changed, without waiting)."""
        ...

    def take_in(self) -> None:
        """Take in what the vehicles reported since the last step, between steps, without
        planning (a fleet on a network, so that the twin is up to date at once; a simulated
        fleet reports only as it advances)."""
        ...

    def poll(self) -> list[Event]:
        """What the vehicles reported since the last poll, as twin events in time order."""
        ...

    def scans(self) -> list[RangeScan]:
        """Range scans taken since the last call."""
        ...

    def close_zones(self, zones: set[Zone]) -> list[str]:
        """Close exactly these zones to AGVs (open the others); returns the AGVs replanned."""
        ...

    def send_to_charger(self, agv: str, charger: str, until_wh: float, seconds: float) -> None:
        """Send an AGV without a mission to charge."""
        ...

    def hold_back(self, agv: str, held: bool) -> None:
        """Give an AGV no new missions (or let it have them again)."""
        ...

    def resolve(self, agv: str) -> None:
        """Replan an AGV that makes no progress with the complete planner."""
        ...

    def pause(self, agv: str, paused: bool) -> None:
        """Stop an AGV where it is, keeping its mission (or let it go on)."""
        ...

    def add_mission(self, origin: str, destination: str) -> int:
        """A new mission between two stations, released now; returns its id."""
        ...

    def missions(self) -> list[MissionInfo]:
        """The missions released so far, in release order."""
        ...

    def poses(self) -> list[Pose]:
        """Every AGV's pose now (for display; not stored as events)."""
        ...

    def waiting(self) -> list[tuple[str, Zone, Zone]]:
        """The paper's waiting strategy now, when its planner runs: each waiting AGV with its
        waiting zone and the collision area it waits for (empty for other planners)."""
        ...

    def identity(self, agv: str) -> tuple[str | None, str]:
        """Who AGV ``agv`` is: its manufacturer (None: not known yet, as for a VDA 5050
        vehicle not heard yet) and serial number, VDA 5050's identity of a vehicle (the
        twin's name for it is a readable default). Once the manufacturer is known the pair
        does not change; the twin records it when it learns it."""
        ...

    def silent_after(self, agv: str) -> float | None:
        """Seconds without a report after which this AGV is silent, by its own rhythm (None:
        the twin's ``faults.silent_after``)."""
        ...
