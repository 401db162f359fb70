"""The master's ear: VDA 5050 ``state`` and ``connection`` messages from the fleet, turned into
twin events (:mod:`agvtwin.twin.events`) as they arrive.

A state becomes a :class:`~agvtwin.twin.events.StateReported`: the AGV's serial number is its
name in the twin, its position and heading (map coordinates), speed, charge (the battery's
percentage of the AGVs' capacity), the distance it covered (summed from its positions: VDA
5050 reports no odometer), the zone it is in, and how many nodes ahead are released to it. A
FATAL error raises a fault, its end clears it; ``connection`` changes the twin's connection.
The twin's clock is the time of arrival since the listener started (one network thread:
events come in order); the delay from the state's own timestamp to its arrival is measured.
Messages that are not JSON or break the schema are counted, logged and dropped.
"""

from __future__ import annotations

import json
import logging
import math
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime

from pydantic import ValidationError

from agvtwin.adapters.vda5050.common import parse_timestamp
from agvtwin.adapters.vda5050.mqtt import Broker, Client
from agvtwin.adapters.vda5050.orders import INTERFACE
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

DELAYS_KEPT = 100_000
"""Delays kept for the figures (at 200 states a second: the last eight minutes)."""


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

    def state(self, t: float, s: State) -> list[Event]:
        """The events of a state message received at twin time ``t``."""
        name = s.serial_number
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

    def connection(self, t: float, c: Connection) -> list[Event]:
        """The event of a connection message (only for AGVs the twin knows)."""
        if c.serial_number not in self.seen:
            return []
        return [ConnectionChanged(t, c.serial_number, c.connection_state == "ONLINE")]


class StateListener:
    """Subscribes to a fleet's states and connections and hands their twin events to
    ``deliver`` as they arrive (in the client's network thread).

    Args:
        broker: the broker.
        mapper: how messages become events.
        deliver: called with each message's events.
        interface: the topics' first level.
    """

    def __init__(
        self,
        broker: Broker,
        mapper: StateMapper,
        deliver: Callable[[list[Event]], None],
        interface: str = INTERFACE,
    ) -> None:
        self.mapper, self.deliver = mapper, deliver
        self.start_time = time.monotonic()
        self.delays: deque[float] = deque(maxlen=DELAYS_KEPT)
        """Seconds from each state's timestamp to its events' delivery (the latest ones)."""
        self.counts = {"state": 0, "connection": 0, "refused": 0}
        self._lock = threading.Lock()
        self.client = Client(broker, f"agvtwin-master-{id(self)}", self._message,
                             subscriptions=(f"{interface}/v2/+/+/state",
                                            f"{interface}/v2/+/+/connection"))  # fmt: skip

    def start(self) -> None:
        """Connect and listen."""
        self.client.start()

    def figures(self, reset: bool = False) -> tuple[list[float], int]:
        """The delays recorded (seconds) and the states taken in so far; ``reset`` starts
        the record afresh."""
        with self._lock:
            out = list(self.delays), self.counts["state"]
            if reset:
                self.delays.clear()
            return out

    def stop(self) -> None:
        """Stop listening."""
        self.client.stop()

    def _message(self, topic: str, payload: bytes) -> None:
        kind = topic.rsplit("/", 1)[-1]
        t = time.monotonic() - self.start_time
        try:
            if kind == "state":
                s = State.decode(payload)
                sent = parse_timestamp(s.timestamp)  # a state whose time cannot be read: refused
                self.deliver(self.mapper.state(t, s))
                delay = datetime.now(UTC) - sent
                with self._lock:
                    self.delays.append(delay.total_seconds())
                    self.counts["state"] += 1
            elif kind == "connection":
                self.deliver(self.mapper.connection(t, Connection.decode(payload)))
                with self._lock:
                    self.counts["connection"] += 1
        except (ValidationError, json.JSONDecodeError, UnicodeDecodeError, ValueError) as exc:
            with self._lock:
                self.counts["refused"] += 1
            log.warning("refused a %s message on %s: %s", kind, topic, str(exc).splitlines()[0])
