"""The running twin: events in, the live model, the latest map, services, history.

Every ``cycle`` seconds the twin lets the fleet run on (:meth:`VehicleAdapter.advance`),
applies what the vehicles reported, fuses their range scans into the latest map, and, every
``recalculation`` seconds, regenerates the zone graph from that map; when zones changed it
closes and opens them in the fleet's second control layer, which replans the AGVs whose paths
the change cut (the paper ties the interval to the floor's size and the density of people and
robots). Services run at their own periods. Each AGV's identity (manufacturer and serial
number) is recorded as it becomes known. Every event that applied is stored in the history
and passed to the subscribers (the GUI); one that cannot apply is rejected and counted, and the
twin goes on as it was.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass

import numpy as np

from agvtwin.errors import ParameterError, UnchangedError
from agvtwin.floor.diff import diff_graphs
from agvtwin.floor.graph import FloorGraph
from agvtwin.floor.model import FloorModel
from agvtwin.physical.model import AgvParams
from agvtwin.physical.sensor import RangeSensor
from agvtwin.twin.events import (
    Event,
    MapUpdated,
    PathPlanned,
    PauseChanged,
    TwinError,
    VehicleIdentified,
    Zone,
    ZoneBlocked,
    ZoneUnblocked,
)
from agvtwin.twin.history import History
from agvtwin.twin.mapping import LatestMap, first_seen, regenerate
from agvtwin.twin.model import AgvTwin, TwinSnapshot, apply, replay
from agvtwin.twin.services import ReserveCharging, Service
from agvtwin.twin.vehicles import VehicleAdapter

log = logging.getLogger(__name__)
Subscriber = Callable[[TwinSnapshot, list[Event]], None]


@dataclass(frozen=True)
class TwinConfig:
    """How the twin runs.

    Attributes:
        cycle: seconds between twin steps (poll the fleet, fuse scans).
        recalculation: seconds between regenerations of the graph from the latest map.
        forget_after: seconds an obstacle stays in the latest map after it was last seen.
    """

    cycle: float = 0.5
    recalculation: float = 2.0
    forget_after: float = 30.0

    def __post_init__(self) -> None:
        for name in ("cycle", "recalculation", "forget_after"):
            if not getattr(self, name) > 0:
                raise ParameterError(f"twin {name} must be > 0 s, got {getattr(self, name)}")


def recalculation_interval(
    free_m2: float, agvs: int, people: int, agv_speed: float, walking_speed: float = 1.0
) -> float:
    """A recalculation interval from the floor's size and the density of robots and people
    (the paper, section IV.C, ties the interval to these): half the time an AGV and a person
    walking towards each other take to close the mean spacing between moving things,
    ``sqrt(free area / (AGVs + people))``, within 0.5 to 10 s (the closing speed is that of
    two AGVs when there are several, else of an AGV and a person).
    """
    if free_m2 <= 0 or agvs + people <= 0:
        raise ParameterError("a recalculation interval needs a floor area and something moving")
    spacing = math.sqrt(free_m2 / (agvs + people))
    other = max(agv_speed if agvs > 1 else 0.0, walking_speed if people else 0.0)
    closing = agv_speed + other
    return min(10.0, max(0.5, spacing / closing / 2))


def _charge_pending(service: ReserveCharging, agv: AgvTwin) -> str | None:
    """Why an operator's charge request for ``agv`` would change nothing (None: it would)."""
    if agv.charger is not None:
        return f"is charging at {agv.charger} already"
    if agv.id in service.sent:
        return f"is on its way to {service.sent[agv.id]} already"
    if agv.id in service.requested:
        when = "once its mission is done" if agv.mission is not None else "when one is free"
        return f"is asked to charge already: it goes to a charger {when}"
    return None


class Twin:
    """The digital twin of one floor and its fleet.

    Args:
        floor: the floor model the fleet runs on.
        adapter: the fleet.
        chargers: charging stations by name.
        params: the AGVs' parameters.
        services: the added-value services.
        sensor: the AGVs' range sensor (None: no map updates from scans).
        history: where events are stored; a history with events is continued from (its
            events are given to every service's ``observe`` first, so that they count from
            the run's start).
        config: timing.
    """

    def __init__(
        self,
        floor: FloorModel,
        adapter: VehicleAdapter,
        chargers: Mapping[str, Zone],
        params: AgvParams,
        services: Iterable[Service] = (),
        sensor: RangeSensor | None = None,
        history: History | None = None,
        config: TwinConfig = TwinConfig(),
    ) -> None:
        self.floor, self._adapter, self._chargers, self._params = floor, adapter, chargers, params
        self.services = list(services)
        self.sensor, self.history, self.config = sensor, history, config
        stored = [] if history is None else list(history.events())
        self._snapshot = replay(stored)
        self.resumed = self._snapshot.events > 0
        for service in self.services:  # they start afresh: tell them what the history holds
            service.observe(stored)
        self._graph = floor.graph.blocked(
            [floor.graph.index(a, b) for a, b in self._snapshot.closed]
        )
        self.latest = LatestMap(floor, config.forget_after) if sensor is not None else None
        self.subscribers: list[Subscriber] = []
        self.rejected = 0
        self.latencies: list[float] = []
        """Seconds from an obstacle first seen to the regenerated graph that closes its zone."""
        self.replan_latencies: list[float] = []
        """Seconds from an obstacle first seen to each affected AGV's way round it."""
        self._awaiting: dict[str, tuple[set[Zone], float]] = {}
        self.map_updates = 0
        self._closed: set[Zone] = set()
        self._faults_closed: set[Zone] = set()
        self._regenerated = (-1, 0.0)  # the latest map's changes then, and its next expiry
        now = adapter.now
        self._next_recalc = now + config.recalculation
        self._next_service = [now] * len(self.services)
        self._apply_closures()

    # what services and the GUI see -----------------------------------------------------------

    @property
    def snapshot(self) -> TwinSnapshot:
        """The live model now."""
        return self._snapshot

    @property
    def graph(self) -> FloorGraph:
        """The zone graph of the latest map."""
        return self._graph

    @property
    def adapter(self) -> VehicleAdapter:
        """The fleet."""
        return self._adapter

    @property
    def chargers(self) -> Mapping[str, Zone]:
        """Charging stations by name."""
        return self._chargers

    @property
    def params(self) -> AgvParams:
        """The AGVs' parameters."""
        return self._params

    def use_params(self, params: AgvParams) -> None:
        """The AGVs' parameters from now on (a real fleet's factsheets tell them)."""
        self._params = params

    def subscribe(self, subscriber: Subscriber) -> None:
        """Call ``subscriber(snapshot, events)`` after every batch of events."""
        self.subscribers.append(subscriber)

    # changes ------------------------------------------------------------------------------------

    def record(self, events: Iterable[Event]) -> None:
        """Apply events in order, store those that applied, tell the subscribers."""
        done: list[Event] = []
        snapshot = self._snapshot
        for event in events:
            try:
                snapshot = apply(snapshot, event)
            except TwinError as exc:
                self.rejected += 1
                log.warning("event rejected: %s", exc)
                continue
            done.append(event)
        if not done:
            return
        self._snapshot = snapshot
        for service in self.services:
            service.observe(done)
        for e in done:
            if isinstance(e, PathPlanned) and e.agv in self._awaiting:
                zones, seen = self._awaiting[e.agv]
                if not zones & set(e.path[1:]):  # a way round: replanned
                    self.replan_latencies.append(e.t - seen)
                    del self._awaiting[e.agv]
        if self.history is not None:
            self.history.append(done)
        for subscriber in self.subscribers:
            subscriber(snapshot, done)

    def block(self, zone: Zone, *, strict: bool = False) -> None:
        """An operator closes a zone: the fleet plans round it from now on.

        A zone an operator blocked already stays so and nothing is stored (a scenario's
        script, which a resumed twin runs again from its start, goes on); ``strict`` (an
        operator's request, which is answered) raises instead.

        Raises:
            ParameterError: the zone is not free floor.
            UnchangedError: with ``strict``, the zone is blocked already.
        """
        self._check_zone(zone)
        if zone in self._snapshot.blocked:
            self._unchanged(strict, f"zone {tuple(zone)} is blocked already")
            return
        self.record([ZoneBlocked(self._adapter.now, zone)])
        self._apply_closures()

    def unblock(self, zone: Zone, *, strict: bool = False) -> None:
        """An operator opens a zone that an operator blocked; one that is not blocked is left
        as it is, as in :meth:`block`.

        Raises:
            ParameterError: the zone is not free floor.
            UnchangedError: with ``strict``, the zone is not blocked.
        """
        self._check_zone(zone)
        if zone not in self._snapshot.blocked:
            state = f"zone {tuple(zone)} is not blocked"
            if zone in self._snapshot.closed:
                state += " (the latest map closes it: an obstacle the AGVs see)"
            self._unchanged(strict, state)
            return
        self.record([ZoneUnblocked(self._adapter.now, zone)])
        self._apply_closures()

    def pause(self, agv: str, paused: bool) -> None:
        """An operator stops an AGV where it is, keeping its mission (or lets it go on).

        Raises:
            ParameterError: an unknown AGV.
            UnchangedError: it is paused already (or, to go on, not paused); nothing is stored.
        """
        self._check_agv(agv)
        if self._snapshot.agvs[agv].paused == paused:
            raise UnchangedError(f"{agv} is paused already" if paused else f"{agv} is not paused")
        self._adapter.pause(agv, paused)
        self.record([PauseChanged(self._adapter.now, agv, paused)])

    def add_mission(self, origin: str, destination: str) -> int:
        """An operator adds a mission between two stations (not chargers); returns its id."""
        for name in (origin, destination):
            if name in self._chargers:
                raise ParameterError(
                    f"{name} is a charging station: missions go between the other stations"
                )
        return self._adapter.add_mission(origin, destination)

    def charge(self, agv: str) -> None:
        """An operator sends an AGV to charge: at once if it is free, else after its
        mission (the charging service picks the charger).

        Raises:
            ParameterError: an unknown AGV, or no charging service.
            UnchangedError: it is charging, on its way to a charger, or asked to already.
        """
        self._check_agv(agv)
        charging = [s for s in self.services if isinstance(s, ReserveCharging)]
        if not charging:
            raise ParameterError("this twin runs no charging service")
        for service in charging:  # all checked before any is asked
            pending = _charge_pending(service, self._snapshot.agvs[agv])
            if pending is not None:
                raise UnchangedError(f"{agv} {pending}")
        for service in charging:
            service.request(agv)

    def _unchanged(self, strict: bool, state: str) -> None:
        if strict:
            raise UnchangedError(state)
        log.info("operator action skipped: %s", state)

    def _check_agv(self, agv: str) -> None:
        if agv not in self._snapshot.agvs:
            known = ", ".join(sorted(self._snapshot.agvs))
            raise ParameterError(f"unknown AGV {agv!r}; the fleet is {known}")

    def _check_zone(self, zone: Zone) -> None:
        rows, cols = self.floor.graph.shape
        a, b = zone
        if not (0 <= a < rows and 0 <= b < cols and self.floor.graph.free[a, b]):
            raise ParameterError(f"zone {tuple(zone)} is not a free zone of the floor")

    # the clock -----------------------------------------------------------------------------------

    def step(self) -> None:
        """One twin cycle (see the module docstring)."""
        adapter = self._adapter
        adapter.advance(adapter.now + self.config.cycle)
        self.record(adapter.poll())
        self.record(self._identities())
        if self.latest is not None and self.sensor is not None:
            body = self._params.footprint_radius
            start = body + 2 * self.floor.grid.resolution
            for s in adapter.scans():
                self.latest.fuse(s.t, s.x, s.y, s.yaw, s.ranges, self.sensor, start, body)
        now = adapter.now
        if now + 1e-9 >= self._next_recalc:
            self._regenerate(now)
            self._next_recalc += self.config.recalculation
        for k, service in enumerate(self.services):
            if now + 1e-9 >= self._next_service[k]:
                service.step(self)
                self._next_service[k] = now + service.period
        if self._fault_zones() != self._faults_closed:  # a fault raised or cleared, or moved
            self._apply_closures()

    def take_in(self) -> None:
        """Between steps: apply what the vehicles reported since the last (a real fleet's
        states as they arrive), without stepping the services."""
        self._adapter.take_in()
        self.record(self._adapter.poll())
        self.record(self._identities())

    def run(self, until: float, progress: Callable[[float], None] | None = None) -> None:
        """Step until the fleet's clock reaches ``until``."""
        while self._adapter.now < until - 1e-9:
            self.step()
            if progress is not None:
                progress(self._adapter.now)

    def _regenerate(self, now: float) -> None:
        """The graph from the latest map; when zones changed, close and open them."""
        if self.latest is None:
            return
        if self.latest.changes == self._regenerated[0] and now < self._regenerated[1]:
            return  # no pixel changed since the last regeneration: neither can a zone
        new = regenerate(self.latest, now)
        self._regenerated = (self.latest.changes, self.latest.next_expiry(now))
        diff = diff_graphs(self._graph, new)
        if diff.empty:
            return
        base = self.floor.graph
        changed = tuple(base.zone(int(z)) for z in np.union1d(diff.blocked, diff.unblocked))
        closed = self._map_closed(new)
        newly = {base.zone(int(z)) for z in diff.blocked.tolist()}
        seen = min((first_seen(self.latest, z, now) for z in newly), default=now)
        seen = seen if math.isfinite(seen) else now
        self.latencies.append(now - seen)
        # the AGVs whose way crossed a zone closed now: they must get a way round it
        affected = {a.id for a in self._snapshot.agvs.values() if newly & set(a.path[1:])}
        self._graph = new
        # waiting for a way round a zone that is open again: no longer needed
        self._awaiting = {k: v for k, v in self._awaiting.items() if v[0] & set(closed)}
        cut = self._apply_closures(set(closed))
        replanned = tuple(sorted(affected | set(cut)))
        for name in replanned:
            self._awaiting[name] = (newly, seen)
        self.map_updates += 1
        version = self._snapshot.map_version + 1
        self.record([MapUpdated(now, version, changed, closed, replanned)])
        self.record(self._adapter.poll())  # the new ways, planned at once

    def _identities(self) -> list[Event]:
        """Who each AGV is, where the fleet knows more than the twin: a VDA 5050 vehicle's
        manufacturer is known once it speaks (an AGV whose manufacturer the twin knows is
        asked no more: its identity does not change)."""
        t = max(self._adapter.now, self._snapshot.t)
        out: list[Event] = []
        for agv in self._snapshot.agvs.values():
            if agv.manufacturer is None:
                manufacturer, serial = self._adapter.identity(agv.id)
                if (manufacturer, serial) != (agv.manufacturer, agv.serial_number):
                    out.append(VehicleIdentified(t, agv.id, manufacturer, serial))
        return out

    def _map_closed(self, graph: FloorGraph) -> tuple[Zone, ...]:
        """The zones free in the floor model that ``graph`` closes, in zone order."""
        base = self.floor.graph
        shut = np.flatnonzero(base.free.ravel() & ~graph.free.ravel())
        return tuple(base.zone(int(z)) for z in shut)

    def _fault_zones(self) -> set[Zone]:
        return {
            a.zone
            for a in self._snapshot.agvs.values()
            if a.fault is not None and a.zone is not None
        }

    def _apply_closures(self, map_closed: set[Zone] | None = None) -> list[str]:
        """Tell the fleet the zones closed now: by the map, by operators, round faulty AGVs."""
        if map_closed is None:
            map_closed = set(self._map_closed(self._graph))
        self._faults_closed = self._fault_zones()
        closed = map_closed | set(self._snapshot.blocked) | self._faults_closed
        if closed == self._closed:
            return []
        self._closed = closed
        return self._adapter.close_zones(closed)

    def summary(self) -> dict[str, object]:
        """What the twin did: events, map updates, replanning, and each service's figures."""
        return {
            "events": self._snapshot.events,
            "events_rejected": self.rejected,
            "map_updates": self.map_updates,
            "replans": len(self.replan_latencies) + len(self._awaiting),
            "replanned_in_time": sum(x <= self.config.recalculation for x in self.replan_latencies),
            "not_yet_replanned": sorted(self._awaiting),
            "max_map_latency_seconds": max(self.latencies, default=0.0),
            "max_replan_latency_seconds": max(self.replan_latencies, default=0.0),
            "recalculation_seconds": self.config.recalculation,
            "resumed": self.resumed,
            **{s.name: s.summary() for s in self.services},
        }
