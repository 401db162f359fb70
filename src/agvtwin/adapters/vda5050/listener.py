"""The master's ear: VDA 5050 ``state`` and ``connection`` messages from the fleet, turned into
twin events (:mod:`agvtwin.twin.events`); the fleet (:mod:`~agvtwin.adapters.vda5050.fleet`)
decodes and checks them, and hands them here as the twin takes them in.

A state becomes a :class:`~agvtwin.twin.events.StateReported` of the AGV (by its name in the
twin, which the fleet gives): its position and heading (map coordinates), speed, charge (the
battery's percentage of the AGVs' capacity), the distance it covered (summed from its
positions: VDA 5050 reports no odometer), the zone it is in, and how many nodes ahead are
released to it. A FATAL error raises a fault, its end clears it; ``connection`` changes the
twin's connection.
The events carry the time the twin takes them in (the fleet's clock).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

from agvtwin.adapters.vda5050.v2_1.connection import Connection
from agvtwin.adapters.vda5050.v2_1.state import State
from agvtwin.floor.domain import ZoneGeometry
from agvtwin.twin.events import (
    ConnectionChanged,
    Event,
    FaultCleared,
    FaultRaised,
    StateReported,
    Zone,
)

log = logging.getLogger(__name__)


@dataclass
class _Seen:
    x: float
    y: float
    odometer: float = 0.0
    fatal: bool = False


def zone_of(geometry: ZoneGeometry, x: float, y: float) -> Zone | None:
    """The zone of the floor's grid a map point lies in (None: off the grid)."""
    rows, cols = geometry.locate(x, y)
    a, b = int(rows), int(cols)
    return (a, b) if 0 <= a < geometry.rows and 0 <= b < geometry.cols else None


@dataclass
class StateMapper:
    """Turns one fleet's messages into twin events (pure but for what it remembers of each
    AGV: its last position, distance covered and fatal errors)."""

    geometry: ZoneGeometry
    battery_wh: float
    seen: dict[str, _Seen] = field(default_factory=dict)

    def state(self, t: float, name: str, s: State) -> list[Event]:
        """The events of AGV ``name``'s state message received at twin time ``t``."""
        pos = s.agv_position
        before = self.seen.get(name)
        x, y, theta = (pos.x, pos.y, pos.theta) if pos is not None else (
            (before.x, before.y, 0.0) if before is not None else (0.0, 0.0, 0.0))  # fmt: skip
        if before is None:
            before = self.seen[name] = _Seen(x, y)
        before.odometer += math.hypot(x - before.x, y - before.y)
        before.x, before.y = x, y
        v = s.velocity
        speed = math.hypot(v.vx or 0.0, v.vy or 0.0) if v is not None else 0.0
        released = sum(1 for n in s.node_states if n.released)
        out: list[Event] = [StateReported(
            t, name, x, y, theta, speed, s.battery_state.battery_charge / 100 * self.battery_wh,
            before.odometer, zone_of(self.geometry, x, y), released,
        )]  # fmt: skip
        fatal = [e for e in s.errors if e.error_level == "FATAL"]
        if fatal and not before.fatal:
            out.append(FaultRaised(t, name, f"{fatal[0].error_type}: {fatal[0].error_description}"))
        elif not fatal and before.fatal:
            out.append(FaultCleared(t, name))
        before.fatal = bool(fatal)
        return out

    def go_on(self, name: str, x: float, y: float, odometer: float) -> None:
        """AGV ``name`` was last seen at ``(x, y)`` having covered ``odometer`` metres (a
        master started again on its history: the distance goes on from there)."""
        self.seen[name] = _Seen(x, y, odometer)

    def connection(self, t: float, name: str, c: Connection) -> list[Event]:
        """The event of AGV ``name``'s connection message (once the twin knows it)."""
        if name not in self.seen:
            return []
        return [ConnectionChanged(t, name, c.connection_state == "ONLINE")]
