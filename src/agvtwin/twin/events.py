"""The events that change the digital twin (paper, section III), one frozen dataclass each.

The twin's state changes only through these (DESIGN.md: ``apply(snapshot, event) ->
snapshot``), so that every change can be stored and the twin rebuilt as it was at any time.
Each event carries the time ``t`` (seconds on the twin's clock) at which it happened.
:func:`to_record` and :func:`from_record` turn events into plain dictionaries (for the
history database) and back; a number that was not finite is stored as ``null`` (strict JSON,
:mod:`agvtwin.strict_json`) and reads back as NaN, so that the event keeps its types.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any

from agvtwin.errors import AgvtwinError

Zone = tuple[int, int]


class TwinError(AgvtwinError):
    """An event that cannot apply to the twin (unknown AGV, time going backwards, bad record).

    The twin rejects it and stays as it was: bad input never corrupts the twin.
    """


@dataclass(frozen=True)
class StateReported:
    """A vehicle reported its state (the first report of an unknown AGV adds it);
    ``released`` is how many zones of its way ahead it may drive into now (VDA 5050's
    released base nodes)."""

    t: float
    agv: str
    x: float
    y: float
    yaw: float
    speed: float
    charge_wh: float
    odometer_m: float
    zone: Zone | None = None
    released: int = 0


@dataclass(frozen=True)
class MissionAssigned:
    """The second control layer gave an AGV a mission."""

    t: float
    agv: str
    mission: int


@dataclass(frozen=True)
class MissionWithdrawn:
    """The second control layer took a mission back from an AGV (it will be given again)."""

    t: float
    agv: str
    mission: int


@dataclass(frozen=True)
class MissionFinished:
    """An AGV delivered its mission."""

    t: float
    agv: str
    mission: int


@dataclass(frozen=True)
class PathPlanned:
    """The planner gave an AGV a zone path (its current zone first)."""

    t: float
    agv: str
    path: tuple[Zone, ...]


@dataclass(frozen=True)
class MapUpdated:
    """A graph regenerated from the latest map replaced the old one: ``changed`` are the zones
    whose state changed, ``closed`` all zones the latest map closes (free in the floor model,
    not free now), ``replanned`` the AGVs whose paths the change cut."""

    t: float
    version: int
    changed: tuple[Zone, ...] = ()
    closed: tuple[Zone, ...] = ()
    replanned: tuple[str, ...] = ()


@dataclass(frozen=True)
class ZoneBlocked:
    """An operator (or a service) closed a zone to AGVs."""

    t: float
    zone: Zone


@dataclass(frozen=True)
class ZoneUnblocked:
    """A closed zone is open again."""

    t: float
    zone: Zone


@dataclass(frozen=True)
class ChargingStarted:
    """An AGV began to charge at a charger."""

    t: float
    agv: str
    charger: str


@dataclass(frozen=True)
class ChargingStopped:
    """An AGV left its charger."""

    t: float
    agv: str


@dataclass(frozen=True)
class FaultRaised:
    """A vehicle, or a service, reported a fault of an AGV."""

    t: float
    agv: str
    reason: str


@dataclass(frozen=True)
class FaultCleared:
    """An AGV's fault is over."""

    t: float
    agv: str


@dataclass(frozen=True)
class AlarmRaised:
    """A service raised an alarm about an AGV (e.g. no progress for too long)."""

    t: float
    agv: str
    reason: str


@dataclass(frozen=True)
class AlarmCleared:
    """An AGV's alarm is over."""

    t: float
    agv: str


@dataclass(frozen=True)
class ConnectionChanged:
    """An AGV's connection to the twin came up or went down."""

    t: float
    agv: str
    connected: bool


@dataclass(frozen=True)
class PauseChanged:
    """An operator paused an AGV (it stands where it is, keeping its mission) or let it go
    on (VDA 5050's startPause and stopPause)."""

    t: float
    agv: str
    paused: bool


@dataclass(frozen=True)
class VehicleIdentified:
    """The twin learned who an AGV is: VDA 5050 knows a vehicle by its manufacturer and
    serial number, the twin by its name (a readable default; see
    :func:`agvtwin.sim.scenario.vehicle_names`). ``manufacturer`` is None while no message
    has named it (a VDA 5050 vehicle is bound to the first manufacturer heard with its
    serial number)."""

    t: float
    agv: str
    manufacturer: str | None
    serial_number: str


Event = (
    StateReported
    | MissionAssigned
    | MissionFinished
    | MissionWithdrawn
    | PathPlanned
    | MapUpdated
    | ZoneBlocked
    | ZoneUnblocked
    | ChargingStarted
    | ChargingStopped
    | FaultRaised
    | FaultCleared
    | AlarmRaised
    | AlarmCleared
    | ConnectionChanged
    | PauseChanged
    | VehicleIdentified
)
EVENT_TYPES: dict[str, type[Any]] = {
    cls.__name__: cls
    for cls in (
        StateReported, MissionAssigned, MissionFinished, MissionWithdrawn, PathPlanned,
        MapUpdated, ZoneBlocked, ZoneUnblocked, ChargingStarted, ChargingStopped, FaultRaised,
        FaultCleared, AlarmRaised, AlarmCleared, ConnectionChanged, PauseChanged,
        VehicleIdentified,
    )
}  # fmt: skip
_ZONES = {"zone"}
_ZONE_LISTS = {"path", "changed", "closed"}


def to_record(event: Event) -> dict[str, Any]:
    """The event as a plain dictionary with its ``type`` (JSON-ready: zones become lists)."""
    record: dict[str, Any] = {"type": type(event).__name__, **asdict(event)}
    for key in _ZONES & record.keys():
        if record[key] is not None:
            record[key] = list(record[key])
    for key in _ZONE_LISTS & record.keys():
        record[key] = [list(z) for z in record[key]]
    return record


def from_record(record: dict[str, Any]) -> Event:
    """The event a :func:`to_record` dictionary describes.

    Raises:
        TwinError: for an unknown type, missing or extra fields, or badly shaped zones.
    """
    kind = record.get("type")
    cls = EVENT_TYPES.get(str(kind))
    if cls is None:
        raise TwinError(f"unknown event type {kind!r}; known: {', '.join(EVENT_TYPES)}")
    names = {f.name for f in fields(cls)}
    numbers = {f.name for f in fields(cls) if f.type == "float"}
    given = set(record) - {"type"}
    if given - names:
        raise TwinError(f"{kind}: unexpected field(s) {', '.join(sorted(given - names))}")
    values: dict[str, Any] = {
        k: math.nan if record[k] is None and k in numbers else record[k] for k in given
    }
    try:
        for key in _ZONES & values.keys():
            if values[key] is not None:
                values[key] = _zone(values[key])
        for key in _ZONE_LISTS & values.keys():
            values[key] = tuple(_zone(z) for z in values[key])
        for key, value in values.items():
            if isinstance(value, list):  # other sequences (names) are tuples too
                values[key] = tuple(value)
        event: Event = cls(**values)
    except (TypeError, ValueError) as exc:
        raise TwinError(f"{kind}: {exc}") from exc
    return event


def _zone(value: Any) -> Zone:
    a, b = value
    return (int(a), int(b))
