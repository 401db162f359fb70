"""Added-value services on the twin: charging, progress monitor, fault detection, KPIs.

Each is a strategy behind the small :class:`Service` protocol, with one default each (as
openTCS's ``RechargePositionSupplier``): the twin calls ``step`` every ``period`` seconds with
a :class:`TwinView`, through which a service reads the live model and acts (records events,
commands the fleet through the vehicle adapter). The paper's proof of concept is the charging
planner (section IV.E); the others are what a factory needs next.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from agvtwin.errors import AgvtwinError
from agvtwin.floor.graph import FloorGraph, distances_from
from agvtwin.physical.model import AgvParams
from agvtwin.twin.events import (
    AlarmCleared,
    AlarmRaised,
    ChargingStarted,
    ChargingStopped,
    Event,
    FaultCleared,
    FaultRaised,
    MissionAssigned,
    MissionFinished,
    TwinError,
    Zone,
)
from agvtwin.twin.model import AgvTwin, Status, TwinSnapshot, apply
from agvtwin.twin.vehicles import VehicleAdapter

log = logging.getLogger(__name__)


class TwinView(Protocol):
    """What a service sees of the twin and may do through it."""

    @property
    def snapshot(self) -> TwinSnapshot:
        """The live model now."""
        ...

    @property
    def graph(self) -> FloorGraph:
        """The current zone graph (regenerated from the latest map)."""
        ...

    @property
    def adapter(self) -> VehicleAdapter:
        """The fleet."""
        ...

    @property
    def chargers(self) -> Mapping[str, Zone]:
        """The charging stations by name."""
        ...

    @property
    def params(self) -> AgvParams:
        """The AGVs' parameters (their energy model)."""
        ...

    def record(self, events: Iterable[Event]) -> None:
        """Apply, store and publish events."""
        ...

    def block(self, zone: Zone) -> None:
        """Close a zone to AGVs, as an operator does."""
        ...

    def unblock(self, zone: Zone) -> None:
        """Open a zone an operator closed."""
        ...


class Service(Protocol):
    """An added-value service."""

    name: str
    period: float

    def step(self, twin: TwinView) -> None:
        """Look at the twin and act."""
        ...

    def summary(self) -> dict[str, Any]:
        """What the service did and measured, for the run's report."""
        ...

    def observe(self, events: list[Event]) -> None:
        """See every batch of events the twin applied (between steps: none is missed)."""
        ...


def trip_wh(params: AgvParams, metres: float, speed: float) -> float:
    """Energy to drive ``metres`` at a mean ``speed``: per metre plus the idle draw meanwhile."""
    return metres * params.wh_per_m + metres / speed * params.idle_w / 3600.0


@dataclass
class _Battery:
    """The charging service's count for one AGV."""

    t: float
    odometer: float
    wh: float
    error: float = 0.0


@dataclass
class ReserveCharging:
    """The paper's charging planner, made dependable.

    It counts distance and time per AGV and estimates its state of charge from them with the
    AGVs' energy model (starting from the charge the AGV reported when it first did, and
    again after each charge; the decision uses the lower of the estimate and the latest
    reported charge). An AGV whose
    charge nears ``reserve`` of the battery plus the energy to reach the nearest charger and
    to finish a mission gets no new mission; once it has none, it is sent, through the
    second control layer, to the nearest free charger, and charges to ``target`` or for at
    most ``max_seconds``. Chargers are shared: one AGV each; the others queue, lowest charge
    first.

    Attributes:
        reserve: share of the battery never to be used.
        target: share to charge to.
        max_seconds: longest stay on a charger.
        mission_m: metres a mission may still take once an AGV is held back.
        speed: mean speed (m/s) for the time part of the energy estimates.
    """

    reserve: float = 0.15
    target: float = 0.6
    max_seconds: float = 1800.0
    mission_m: float = 200.0
    speed: float = 0.5
    period: float = 2.0
    name: str = "charging"
    batteries: dict[str, _Battery] = field(default_factory=dict)
    held: set[str] = field(default_factory=set)
    sent: dict[str, str] = field(default_factory=dict)  # AGV -> charger
    started: set[str] = field(default_factory=set)
    finished: set[str] = field(default_factory=set)
    recount: set[str] = field(default_factory=set)
    charges: int = 0
    waited: list[float] = field(default_factory=list)
    since: dict[str, float] = field(default_factory=dict)
    requested: set[str] = field(default_factory=set)
    """AGVs an operator asked to charge: no new missions, a charger once their mission is
    done, and a full battery (see :meth:`request`)."""
    _distances: tuple[int, dict[str, np.ndarray[Any, Any]]] | None = None

    def estimate(self, agv: AgvTwin, params: AgvParams) -> float:
        """The AGV's estimated charge (Wh), counted on from its last report."""
        b = self.batteries.get(agv.id)
        if b is None or agv.id in self.recount:  # first seen, or just charged: start again
            self.recount.discard(agv.id)
            b = self.batteries[agv.id] = _Battery(agv.seen, agv.odometer_m, agv.charge_wh)
            return b.wh
        dt = agv.seen - b.t
        used = params.wh_per_m * (agv.odometer_m - b.odometer) + params.idle_w * dt / 3600.0
        gained = params.charging_w * dt / 3600.0 if agv.charger is not None else 0.0
        b.wh = min(params.battery_wh, max(0.0, b.wh - used + gained))
        b.t, b.odometer = agv.seen, agv.odometer_m
        b.error = max(b.error, abs(b.wh - agv.charge_wh))
        return b.wh

    def request(self, agv: str) -> bool:
        """An operator asks for ``agv`` to charge whatever its charge: it gets no new mission,
        goes to the nearest free charger once it has none, and charges to full (or for
        ``max_seconds``). False (and nothing changes) when it is on its way to a charger or
        charging already."""
        if agv in self.sent:
            return False
        self.requested.add(agv)
        return True

    def step(self, twin: TwinView) -> None:
        """Hold back, send and release AGVs (see the class docstring)."""
        snap, params, now = twin.snapshot, twin.params, twin.snapshot.t
        needy: list[tuple[float, str]] = []
        for name in sorted(self.finished):  # charged: back to work
            self.finished.discard(name)
            if self.sent.pop(name, None) is not None:
                self.held.discard(name)
                twin.adapter.hold_back(name, False)
        for agv in snap.agvs.values():
            wh = min(self.estimate(agv, params), agv.charge_wh)
            if agv.id in self.sent:
                continue
            if agv.zone is None:
                continue
            metres = self._to_charger(twin, agv.zone)
            need = self.reserve * params.battery_wh + trip_wh(params, metres, self.speed)
            need += trip_wh(params, self.mission_m, self.speed)
            if wh < need or agv.id in self.requested:
                if agv.id not in self.held:
                    twin.adapter.hold_back(agv.id, True)
                    self.held.add(agv.id)
                    self.since[agv.id] = now
                if agv.mission is None and agv.status not in (Status.FAULT, Status.PAUSED):
                    needy.append((wh, agv.id))
        taken = set(self.sent.values())
        for _, name in sorted(needy):
            free = [c for c in twin.chargers if c not in taken]
            if not free:
                break  # the rest wait in line, lowest charge first
            zone = snap.agvs[name].zone
            assert zone is not None  # needy AGVs have one
            charger = min(free, key=lambda c: self._metres(twin, c, zone))
            until = 1.0 if name in self.requested else self.target  # an operator's: to full
            try:
                twin.adapter.send_to_charger(
                    name, charger, until * params.battery_wh, self.max_seconds
                )
            except AgvtwinError as exc:  # e.g. the fleet gave it work the twin has not heard of
                log.warning("charging: cannot send %s to %s yet: %s", name, charger, exc)
                continue
            self.sent[name] = charger
            self.requested.discard(name)
            taken.add(charger)
            self.waited.append(now - self.since.get(name, now))

    def observe(self, events: list[Event]) -> None:
        """Charges begun and ended, as they happen."""
        for e in events:
            if isinstance(e, ChargingStarted) and e.agv in self.sent:
                self.started.add(e.agv)
                self.charges += 1
            elif isinstance(e, ChargingStopped):
                self.recount.add(e.agv)  # the charger put in what it did: count on from there
                if e.agv in self.started:
                    self.started.discard(e.agv)
                    self.finished.add(e.agv)

    def _metres(self, twin: TwinView, charger: str, zone: Zone) -> float:
        rows = self._rows(twin)
        graph = twin.graph
        d = float(rows[charger][graph.index(*zone)])
        return d * graph.geometry.zone_size if math.isfinite(d) else math.inf

    def _to_charger(self, twin: TwinView, zone: Zone) -> float:
        """Metres from a zone to the nearest charger (0 when none can be reached)."""
        best = min((self._metres(twin, c, zone) for c in twin.chargers), default=math.inf)
        return best if math.isfinite(best) else 0.0

    def _rows(self, twin: TwinView) -> dict[str, np.ndarray[Any, Any]]:
        version = twin.snapshot.map_version
        if self._distances is None or self._distances[0] != version:
            graph = twin.graph
            rows = {}
            for name, (a, b) in twin.chargers.items():
                free = graph.free.copy()
                free[a, b] = True  # an AGV on it must not hide the way there
                rows[name] = distances_from(graph.with_free(free), graph.index(a, b))
            self._distances = (version, rows)
        return self._distances[1]

    def summary(self) -> dict[str, Any]:
        """Charges started, AGVs charging or waiting now, waits in line, estimate error."""
        return {
            "charges": self.charges,
            "waiting_for_charger": len(self.held - set(self.sent)),
            "mean_wait_seconds": float(np.mean(self.waited)) if self.waited else 0.0,
            "max_estimate_error_wh": max((b.error for b in self.batteries.values()), default=0.0),
        }


@dataclass
class ProgressMonitor:
    """Deadlock and livelock monitor: an alarm for any AGV with a mission that has not got
    nearer its target (fewer zones left on its way) for ``after`` seconds, and a fix: the
    fleet replans it with the complete planner. Moving without getting nearer (a livelock)
    counts as no progress, as standing does."""

    after: float = 120.0
    period: float = 1.0
    name: str = "monitor"
    best: dict[str, tuple[Zone | None, int, float]] = field(default_factory=dict)
    alarms: int = 0
    resolved: int = 0
    mine: set[str] = field(default_factory=set)
    """The AGVs whose alarm this monitor raised (it clears those, not another's)."""

    def step(self, twin: TwinView) -> None:
        """Raise, resolve and clear alarms."""
        snap = twin.snapshot
        now = snap.t
        events: list[Event] = []
        for agv in snap.agvs.values():
            target = agv.path[-1] if agv.path else None
            left = len(agv.path)
            old = self.best.get(agv.id)
            if (
                old is None or old[0] != target or left < old[1]
                or agv.mission is None or agv.paused  # a paused AGV waits on purpose
            ):  # fmt: skip
                self.best[agv.id] = (target, left, now)
                if agv.alarm is not None and agv.id in self.mine:
                    events.append(AlarmCleared(now, agv.id))
                    self.mine.discard(agv.id)
                    self.resolved += 1
                continue
            if now - old[2] > self.after and agv.alarm is None:
                events.append(AlarmRaised(now, agv.id, f"no progress for {now - old[2]:.0f} s"))
                self.mine.add(agv.id)
                self.alarms += 1
                twin.adapter.resolve(agv.id)
        twin.record(events)

    def summary(self) -> dict[str, Any]:
        """Alarms raised and cleared."""
        return {"alarms": self.alarms, "cleared": self.resolved}

    def observe(self, events: list[Event]) -> None:
        """Nothing: the monitor looks at snapshots."""


def deviation(agv: AgvTwin, graph: FloorGraph) -> float:
    """Metres the AGV's reported position lies outside the zones it is in and goes to next
    (the first two of its path; 0 inside them or without a path)."""
    g = graph.geometry
    if not agv.path:
        return 0.0
    lx, ly = (float(v) for v in g.corner.invert(float(agv.x), float(agv.y)))  # zone-aligned
    size, off = g.zone_size, math.inf
    for a, b in agv.path[:2]:
        zx, zy = (b + 0.5) * size, -(a + 0.5) * size  # the zone's centre on those axes
        dx = max(abs(lx - zx) - size / 2, 0.0)
        dy = max(abs(ly - zy) - size / 2, 0.0)
        off = min(off, math.hypot(dx, dy))
    return off


@dataclass
class FaultDetector:
    """Marks an AGV faulty when it is silent (no state for ``silent_after`` seconds, or the
    limit its adapter gives it by its own rhythm), stuck (standing for ``stuck_after``
    seconds with a mission while the next zone of its way is released to it: it may drive
    on, and does not), or off its way by more than ``tolerance`` metres. The twin plans the
    others round a faulty AGV (its zone is closed). A silent AGV is well again when it
    reports; a stuck one gets its zone opened after ``retry_after`` seconds to try again; a
    deviating one when it is back on its way. Silence is judged against the fleet's clock,
    not the last event: when nobody reports (a broker down), every AGV falls silent. Faults
    raised by others (a vehicle's own fatal error, the master giving up on it) are theirs to
    clear.
    """

    silent_after: float = 3.0
    stuck_after: float = 90.0
    tolerance: float = 0.5
    retry_after: float = 30.0
    period: float = 1.0
    name: str = "faults"
    still_since: dict[str, tuple[float, float]] = field(default_factory=dict)
    raised: dict[str, float] = field(default_factory=dict)
    faults: dict[str, int] = field(default_factory=dict)

    def step(self, twin: TwinView) -> None:
        """Raise and clear faults."""
        snap = twin.snapshot
        now = max(snap.t, twin.adapter.now)  # the clock goes on when no event comes
        events: list[Event] = []
        for agv in snap.agvs.values():
            limit = twin.adapter.silent_after(agv.id)
            reason = self._reason(
                agv, now, twin.graph, self.silent_after if limit is None else limit
            )
            if agv.fault is None and reason is not None:
                events.append(FaultRaised(now, agv.id, reason))
                self.raised[agv.id] = now
                kind = reason.split(":")[0]
                self.faults[kind] = self.faults.get(kind, 0) + 1
            elif agv.fault is not None and self._well(agv, now, reason):
                events.append(FaultCleared(now, agv.id))
                self.still_since.pop(agv.id, None)
        twin.record(events)

    def _reason(self, agv: AgvTwin, now: float, graph: FloorGraph, limit: float) -> str | None:
        quiet = now - agv.seen
        if quiet > limit:
            return f"silent: no state for {quiet:.0f} s"
        off = deviation(agv, graph)
        if off > self.tolerance:
            return f"deviation: {off:.2f} m off its way"
        since = self.still_since.get(agv.id)
        moved = since is not None and agv.odometer_m > since[1] + 0.01
        # the clock runs only while its way is released: an AGV that waited its turn (for a
        # station, a dead end, a zone another holds) has not stood with its way open
        waiting = agv.released <= 0
        if since is None or moved or agv.mission is None or agv.paused or waiting:
            self.still_since[agv.id] = (now, agv.odometer_m)
            return None
        if now - since[0] > self.stuck_after:
            return f"stuck: standing for {now - since[0]:.0f} s with its way released"
        return None

    def _well(self, agv: AgvTwin, now: float, reason: str | None) -> bool:
        kind = (agv.fault or "").split(":")[0]
        if kind in ("silent", "deviation"):
            return reason is None or not reason.startswith(kind)
        if kind == "stuck":  # try again
            return now - self.raised.get(agv.id, now) >= self.retry_after
        return False  # not this detector's fault

    def summary(self) -> dict[str, Any]:
        """Faults raised, by kind."""
        return {"faults": dict(self.faults)}

    def observe(self, events: list[Event]) -> None:
        """Faults raised before this detector started (a resumed twin): when they were."""
        for e in events:
            if isinstance(e, FaultRaised):
                self.raised.setdefault(e.agv, e.t)


@dataclass
class Kpis:
    """Key figures of the whole run: throughput, mission times, utilisation per AGV,
    congestion per zone, and where the AGVs spent their time (the heat map).

    Missions are counted from the events: a mission's time runs from its first assignment to
    its delivery (one withdrawn and given again counts from the first). The shares are
    sampled every ``period`` seconds from the live model: an AGV is utilised while it has a
    mission or charges; a zone is congested while an AGV with a mission stands in it. The
    events that reach :meth:`observe` before the first :meth:`step` (a resumed twin's
    history) are replayed and sampled as the live twin was, so that every figure of a
    resumed run covers the whole run, from its first event, and not the part since the
    resume alone."""

    period: float = 1.0
    name: str = "kpis"
    started: dict[int, float] = field(default_factory=dict)
    """When each mission not yet delivered was first assigned."""
    durations: list[float] = field(default_factory=list)
    delivered: dict[str, int] = field(default_factory=dict)
    busy: dict[str, float] = field(default_factory=dict)
    seen: dict[str, float] = field(default_factory=dict)
    waiting: dict[Zone, float] = field(default_factory=dict)
    present: dict[Zone, float] = field(default_factory=dict)
    """AGV-seconds spent in each zone (the heat map)."""
    first: float | None = None
    last: float = 0.0
    _past: TwinSnapshot | None = None
    """The events observed before the first step, replayed (None: none, or live)."""
    _due: float | None = None
    """The next sample time of that replay."""
    _live: bool = False

    def step(self, twin: TwinView) -> None:
        """Take one sample of the live model."""
        self._live, self._past = True, None
        self._sample(twin.snapshot, twin.snapshot.t)

    def observe(self, events: list[Event]) -> None:
        """Count missions assigned and delivered; before the first step, replay and sample."""
        for e in events:
            if isinstance(e, MissionAssigned):
                self.started.setdefault(e.mission, e.t)
            elif isinstance(e, MissionFinished):
                self.delivered[e.agv] = self.delivered.get(e.agv, 0) + 1
                begun = self.started.pop(e.mission, None)
                if begun is not None:
                    self.durations.append(e.t - begun)
        if not self._live:
            self._replay(events)

    def _replay(self, events: list[Event]) -> None:
        """Sample the model the events make at every ``period`` from the first event on, as
        :meth:`step` would have (a sample at time t sees the events up to t)."""
        snapshot = self._past if self._past is not None else TwinSnapshot()
        for e in events:
            if self._due is None:
                self._due = e.t
            while self._due < e.t:
                self._sample(snapshot, self._due)
                self._due += self.period
            try:
                snapshot = apply(snapshot, e)
            except TwinError:  # cannot be: the twin applied it to the same model
                log.warning("kpis: event %s left out of the replay", type(e).__name__)
        self._past = snapshot

    def _sample(self, snapshot: TwinSnapshot, now: float) -> None:
        dt = 0.0 if self.first is None else now - self.last
        if self.first is None:
            self.first = now
        self.last = now
        for agv in snapshot.agvs.values():
            self.seen[agv.id] = self.seen.get(agv.id, 0.0) + dt
            if agv.status in (Status.BUSY, Status.CHARGING):
                self.busy[agv.id] = self.busy.get(agv.id, 0.0) + dt
            if agv.zone is not None:
                self.present[agv.zone] = self.present.get(agv.zone, 0.0) + dt
            if agv.mission is not None and agv.speed < 0.01 and agv.zone is not None:
                self.waiting[agv.zone] = self.waiting.get(agv.zone, 0.0) + dt

    def summary(self) -> dict[str, Any]:
        """The figures from ``from_seconds`` to ``to_seconds`` (the whole run so far):
        utilisation as shares, the ten most congested zones."""
        start = self.first if self.first is not None else self.last
        hours = max(self.last - start, 1e-9) / 3600.0
        top = sorted(self.waiting.items(), key=lambda kv: -kv[1])[:10]
        return {
            "from_seconds": start,
            "to_seconds": self.last,
            "missions_delivered": sum(self.delivered.values()),
            "throughput_per_hour": sum(self.delivered.values()) / hours,
            "mean_mission_seconds": float(np.mean(self.durations)) if self.durations else None,
            "utilisation": {
                k: round(self.busy.get(k, 0.0) / v, 3) for k, v in self.seen.items() if v > 0
            },
            "congested_zones": [{"zone": list(z), "waiting_seconds": round(s, 1)} for z, s in top],
        }


@dataclass
class OperatorScript:
    """An operator's actions at set times: ``(t, "block" | "unblock", zone)``, in time order
    (a scenario's ``twin.operator``; the GUI will do the same live)."""

    actions: list[tuple[float, str, Zone]]
    period: float = 0.5
    name: str = "operator"
    done: int = 0

    def step(self, twin: TwinView) -> None:
        """Carry out the actions that are due."""
        while self.done < len(self.actions) and self.actions[self.done][0] <= twin.snapshot.t:
            _, what, zone = self.actions[self.done]
            if what == "block":
                twin.block(zone)
            else:
                twin.unblock(zone)
            self.done += 1

    def observe(self, events: list[Event]) -> None:
        """Nothing to watch."""

    def summary(self) -> dict[str, Any]:
        """How many actions were carried out."""
        return {"actions": self.done}


def default_services() -> list[Service]:
    """One of each: charging, progress monitor, fault detection, KPIs."""
    return [ReserveCharging(), ProgressMonitor(), FaultDetector(), Kpis()]
