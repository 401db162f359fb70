"""The live model of floor and fleet, and the pure reducer that changes it.

A :class:`TwinSnapshot` is immutable: :func:`apply` returns the next snapshot for one event
and leaves the old one as it was, so services and the GUI can hold a snapshot while the twin
moves on, and :func:`replay` rebuilds the twin as it was at any time from its stored events.
An event that cannot apply raises :class:`~agvtwin.twin.events.TwinError` and changes nothing.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from enum import StrEnum
from types import MappingProxyType

from agvtwin.twin.events import (
    AlarmCleared,
    AlarmRaised,
    ChargingStarted,
    ChargingStopped,
    ConnectionChanged,
    Event,
    FaultCleared,
    FaultRaised,
    MapUpdated,
    MissionAssigned,
    MissionFinished,
    MissionWithdrawn,
    PathPlanned,
    PauseChanged,
    StateReported,
    TwinError,
    VehicleIdentified,
    Zone,
    ZoneBlocked,
    ZoneUnblocked,
)


class Status(StrEnum):
    """What an AGV is doing, as the twin sees it."""

    IDLE = "idle"
    BUSY = "busy"
    CHARGING = "charging"
    FAULT = "fault"
    PAUSED = "paused"


@dataclass(frozen=True)
class AgvTwin:
    """The twin of one AGV.

    Attributes:
        id: the AGV's name.
        manufacturer, serial_number: who it is (VDA 5050 knows a vehicle by the pair; None:
            not known yet).
        x, y, yaw: its pose (world frame), ``speed`` m/s.
        zone: the zone it is in, if known; ``released`` how many zones ahead it may enter.
        charge_wh: energy in its battery; ``odometer_m`` distance covered so far.
        operating_s: time it has been reporting since it first did.
        mission: the mission it carries, if any; ``path`` its planned zone path.
        charger: the charger it is on, if charging.
        fault: why it is faulty, if it is; ``alarm`` what a monitor warns of, if anything.
        delivered: missions it has delivered.
        connected: whether the twin hears from it.
        paused: whether an operator paused it.
        since: when it first reported; ``seen`` when it last did.
    """

    id: str
    manufacturer: str | None = None
    serial_number: str | None = None
    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0
    speed: float = 0.0
    zone: Zone | None = None
    released: int = 0
    charge_wh: float = 0.0
    odometer_m: float = 0.0
    operating_s: float = 0.0
    mission: int | None = None
    path: tuple[Zone, ...] = ()
    charger: str | None = None
    fault: str | None = None
    alarm: str | None = None
    delivered: int = 0
    connected: bool = True
    paused: bool = False
    since: float = 0.0
    seen: float = 0.0

    @property
    def status(self) -> Status:
        """Fault first, then paused, then charging, then busy (a mission), else idle."""
        if self.fault is not None:
            return Status.FAULT
        if self.paused:
            return Status.PAUSED
        if self.charger is not None:
            return Status.CHARGING
        return Status.BUSY if self.mission is not None else Status.IDLE


@dataclass(frozen=True)
class TwinSnapshot:
    """The whole twin at time ``t``.

    Attributes:
        t: the time of the last event applied.
        map_version: the floor graph's version (0: the one the twin started with).
        blocked: zones an operator closed to AGVs.
        closed: zones the latest map closes (obstacles seen by the AGVs).
        agvs: the AGVs by name (read-only).
        events: how many events made this snapshot.
    """

    t: float = 0.0
    map_version: int = 0
    blocked: frozenset[Zone] = frozenset()
    closed: frozenset[Zone] = frozenset()
    agvs: Mapping[str, AgvTwin] = field(default_factory=lambda: MappingProxyType({}))
    events: int = 0


def apply(snapshot: TwinSnapshot, event: Event) -> TwinSnapshot:
    """The twin after ``event``.

    Raises:
        TwinError: when the event goes back in time or names an AGV the twin does not know
            (only a state report may introduce one).
    """
    if event.t < snapshot.t:
        raise TwinError(
            f"{type(event).__name__} at t={event.t:g} s comes after t={snapshot.t:g} s: "
            "events must arrive in time order"
        )
    nxt = replace(snapshot, t=event.t, events=snapshot.events + 1)
    if isinstance(event, MapUpdated):
        if event.version <= snapshot.map_version:
            raise TwinError(f"map version {event.version} is not newer than {snapshot.map_version}")
        return replace(nxt, map_version=event.version, closed=frozenset(event.closed))
    if isinstance(event, ZoneBlocked):
        return replace(nxt, blocked=snapshot.blocked | {event.zone})
    if isinstance(event, ZoneUnblocked):
        return replace(nxt, blocked=snapshot.blocked - {event.zone})
    if isinstance(event, StateReported):
        old = snapshot.agvs.get(event.agv)
        base = old if old is not None else AgvTwin(event.agv, since=event.t)
        reported = replace(
            base, x=event.x, y=event.y, yaw=event.yaw, speed=event.speed, zone=event.zone,
            charge_wh=event.charge_wh, odometer_m=event.odometer_m, released=event.released,
            operating_s=event.t - base.since, seen=event.t, connected=True,
        )  # fmt: skip
        return _with(nxt, reported)
    known = snapshot.agvs.get(event.agv)
    if known is None:
        raise TwinError(f"{type(event).__name__} for unknown AGV {event.agv!r}")
    agv = known
    if isinstance(event, MissionAssigned):
        return _with(nxt, replace(agv, mission=event.mission))
    if isinstance(event, MissionFinished):
        # a mission may be given to an AGV while it still delivers the one before
        done = replace(agv, delivered=agv.delivered + 1)
        if agv.mission == event.mission:
            done = replace(done, mission=None, path=())
        return _with(nxt, done)
    if isinstance(event, MissionWithdrawn):
        if agv.mission != event.mission:
            return nxt  # it carries another by now: nothing to take back
        return _with(nxt, replace(agv, mission=None, path=()))
    if isinstance(event, PathPlanned):
        return _with(nxt, replace(agv, path=event.path))
    if isinstance(event, ChargingStarted):
        taken = [a.id for a in snapshot.agvs.values() if a.charger == event.charger]
        if taken and taken != [event.agv]:
            raise TwinError(f"charger {event.charger!r} is taken by AGV {taken[0]!r}")
        return _with(nxt, replace(agv, charger=event.charger))
    if isinstance(event, ChargingStopped):
        return _with(nxt, replace(agv, charger=None))
    if isinstance(event, FaultRaised):
        return _with(nxt, replace(agv, fault=event.reason))
    if isinstance(event, FaultCleared):
        return _with(nxt, replace(agv, fault=None))
    if isinstance(event, AlarmRaised):
        return _with(nxt, replace(agv, alarm=event.reason))
    if isinstance(event, AlarmCleared):
        return _with(nxt, replace(agv, alarm=None))
    if isinstance(event, ConnectionChanged):
        return _with(nxt, replace(agv, connected=event.connected))
    if isinstance(event, PauseChanged):
        return _with(nxt, replace(agv, paused=event.paused))
    if isinstance(event, VehicleIdentified):
        who = replace(agv, manufacturer=event.manufacturer, serial_number=event.serial_number)
        return _with(nxt, who)
    raise TwinError(f"the twin does not know the event {type(event).__name__}")


def replay(events: Iterable[Event], until: float | None = None) -> TwinSnapshot:
    """The twin built from ``events`` in order, up to and including time ``until``."""
    snapshot = TwinSnapshot()
    for event in events:
        if until is not None and event.t > until:
            break
        snapshot = apply(snapshot, event)
    return snapshot


def _with(snapshot: TwinSnapshot, agv: AgvTwin) -> TwinSnapshot:
    agvs = dict(snapshot.agvs)
    agvs[agv.id] = agv
    return replace(snapshot, agvs=MappingProxyType(agvs))
