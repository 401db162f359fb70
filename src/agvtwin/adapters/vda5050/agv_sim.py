"""Simulated AGVs as VDA 5050 clients on a broker (``agvtwin agv-sim``).

Each :class:`~agvtwin.adapters.vda5050.vehicle.Vehicle` gets an MQTT connection of its own,
with the last will CONNECTIONBROKEN, and on connecting sends ``connection`` ONLINE and its
``factsheet`` (both retained); then its ``state`` on every change and at least once a second,
and ``visualization`` ten times a second. Orders and instant actions arrive in paho's
thread and wait in a queue; one loop applies them and drives the vehicles, so a vehicle is
only ever touched by one thread. A message that is not JSON or breaks the schema is refused
with a ``validationError`` in the vehicle's state, and logged.
"""

from __future__ import annotations

import logging
import math
import queue
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from pydantic import ValidationError

from agvtwin.adapters.vda5050.mqtt import Broker, Client
from agvtwin.adapters.vda5050.orders import INTERFACE, Headers, topic
from agvtwin.adapters.vda5050.v2_1 import MAJOR, VERSION
from agvtwin.adapters.vda5050.v2_1.connection import Connection
from agvtwin.adapters.vda5050.v2_1.instant_actions import InstantActions
from agvtwin.adapters.vda5050.v2_1.order import Order
from agvtwin.adapters.vda5050.v2_1.state import Error, Reference
from agvtwin.adapters.vda5050.vehicle import Vehicle
from agvtwin.maneuver.trajectory import yaw_of
from agvtwin.sim.scenario import fleet_identities, load_scenario, resolve

log = logging.getLogger(__name__)

DT = 0.05
"""Seconds of simulated time per step."""
STATE_EVERY = 1.0
"""Seconds between state messages when nothing changes."""
VISUALIZATION_EVERY = 0.1
MAX_MESSAGE = 1_000_000
"""Bytes a message to a simulated AGV may have (its factsheet says so: ``msgLen``)."""


def fleet_from_scenario(
    scenario: Path, count: int | None = None, manufacturer: str | None = None
) -> list[Vehicle]:
    """Vehicles where the scenario's fleet starts (zone centres in map coordinates, headings,
    charges), with its AGVs' physics, the manufacturers and serial numbers it lists (else
    ``agv-1``, ``agv-2``, ... of ``manufacturer``, default ``agvtwin``); their map is the
    scenario's name."""
    spec = load_scenario(scenario)
    _, identities = fleet_identities(spec.fleet, count)
    setup, _, floor = resolve(spec, scenario.parent, agvs=count)
    geometry = floor.graph.geometry
    chargers = []
    for s in spec.stations:
        if s.kind == "charger":
            a, b = setup.stations[s.name]
            cx, cy = geometry.centres(a, b)
            chargers.append((float(cx), float(cy)))
    charges = setup.charges or [1.0] * len(setup.starts)
    vehicles = []
    for k, ((a, b), heading) in enumerate(zip(setup.starts, setup.headings, strict=True)):
        x, y = geometry.centres(a, b)
        theta = math.remainder(float(yaw_of(heading)) + geometry.corner.yaw, 2 * math.pi)
        maker, serial = identities[k]
        vehicles.append(Vehicle(serial, float(x), float(y), theta, spec.name, setup.params,
                                float(charges[k]), chargers,
                                manufacturer=maker or manufacturer or "agvtwin"))  # fmt: skip
    return vehicles


class SimulatedFleet:
    """Vehicles on a broker.

    Args:
        broker: the broker.
        vehicles: the vehicles.
        interface: the topics' first level.
        speed: simulated seconds per wall second.
    """

    def __init__(
        self,
        broker: Broker,
        vehicles: Sequence[Vehicle],
        interface: str = INTERFACE,
        speed: float = 1.0,
    ) -> None:
        self.vehicles = {v.serial: v for v in vehicles}
        self.interface, self.speed = interface, speed
        self.inbox: queue.Queue[tuple[str, str, bytes | int]] = queue.Queue()
        """(serial, topic kind, payload, or the size of one too long to read)."""
        self.headers = {v.serial: Headers(VERSION, v.manufacturer, v.serial) for v in vehicles}
        self.clients: dict[str, Client] = {}
        self._stop = threading.Event()
        for v in vehicles:
            broken = Connection(**self.headers[v.serial].next("connection"),
                                connection_state="CONNECTIONBROKEN")  # fmt: skip
            self.clients[v.serial] = Client(
                broker, f"{v.manufacturer}-{v.serial}",
                on_message=self._receiver(v.serial),
                will=(self._topic(v, "connection"), broken.encode()),
                subscriptions=(self._topic(v, "order"), self._topic(v, "instantActions")),
                on_connect=self._announcer(v),
            )  # fmt: skip

    def _topic(self, v: Vehicle, name: str) -> str:
        return topic(self.interface, MAJOR, v.manufacturer, v.serial, name)

    def _send(self, v: Vehicle, name: str) -> None:
        h = self.headers[v.serial].next(name)
        if name == "state":
            message = v.state(h).encode()
        elif name == "visualization":
            message = v.visualization(h).encode()
        elif name == "factsheet":
            message = v.factsheet(h).encode()
        else:
            raise ValueError(name)
        self.clients[v.serial].publish(self._topic(v, name), message, name)

    def _receiver(self, serial: str) -> Callable[[str, bytes], None]:
        """What the vehicle's client does with a message: queue it for the loop."""

        def arrived(topic_name: str, payload: bytes) -> None:
            kind = topic_name.rsplit("/", 1)[-1]
            too_long = len(payload) > MAX_MESSAGE  # refused unread: it would stall the loop
            self.inbox.put((serial, kind, len(payload) if too_long else payload))

        return arrived

    def _announcer(self, v: Vehicle) -> Callable[[], None]:
        """What the vehicle says on every (re)connection: ONLINE and its factsheet (both
        retained: a restarted broker has lost them), then at once its state."""

        def announce() -> None:  # in paho's thread: the loop sends (one thread counts headers)
            self.inbox.put((v.serial, "connected", b""))

        return announce

    def start(self) -> None:
        """Connect every vehicle (each announces itself as it connects)."""
        for v in self.vehicles.values():
            self.clients[v.serial].start()

    def halt(self) -> None:
        """Make :meth:`run` return (from a signal handler, say)."""
        self._stop.set()

    def stop(self) -> None:
        """Say OFFLINE and disconnect (a clean end: no last will)."""
        self._stop.set()
        for v in self.vehicles.values():
            offline = Connection(**self.headers[v.serial].next("connection"),
                                 connection_state="OFFLINE")  # fmt: skip
            self.clients[v.serial].publish(self._topic(v, "connection"), offline.encode(),
                                           "connection")  # fmt: skip
            self.clients[v.serial].stop()

    def run(self, seconds: float | None = None) -> None:
        """Drive the vehicles in step with the wall clock (times ``speed``) until stopped or
        ``seconds`` of simulated time have passed."""
        t, wall0 = 0.0, time.monotonic()
        next_state = dict.fromkeys(self.vehicles, STATE_EVERY)
        next_vis = VISUALIZATION_EVERY
        while not self._stop.is_set() and (seconds is None or t < seconds):
            sent = self._apply_inbox()
            t += DT
            for serial, v in self.vehicles.items():
                if v.step(DT) or serial in sent or t >= next_state[serial]:
                    self._send(v, "state")
                    next_state[serial] = t + STATE_EVERY
            if t >= next_vis:
                for v in self.vehicles.values():
                    self._send(v, "visualization")
                next_vis = t + VISUALIZATION_EVERY
            lag = wall0 + t / self.speed - time.monotonic()
            if lag > 0:
                time.sleep(lag)

    def _apply_inbox(self) -> set[str]:
        """Apply what arrived; the vehicles whose state is to go out at once."""
        sent: set[str] = set()
        while True:
            try:
                serial, kind, payload = self.inbox.get_nowait()
            except queue.Empty:
                return sent
            v = self.vehicles[serial]
            try:
                if isinstance(payload, int):
                    raise ValueError(
                        f"{payload} bytes: at most {MAX_MESSAGE} (the factsheet's msgLen)"
                    )
                if kind == "connected":  # ONLINE, the factsheet, and its state below
                    online = Connection(**self.headers[serial].next("connection"),
                                        connection_state="ONLINE")  # fmt: skip
                    self.clients[serial].publish(self._topic(v, "connection"), online.encode(),
                                                 "connection")  # fmt: skip
                    self._send(v, "factsheet")
                elif kind == "order":
                    v.receive_order(Order.decode(payload))
                elif kind == "instantActions":
                    for name in v.instant(InstantActions.decode(payload)) - {"state"}:
                        self._send(v, name)
            except (ValidationError, ValueError, UnicodeDecodeError) as exc:
                why = str(exc).splitlines()[0][:200]
                log.warning("%s: refused a %s message: %s", serial, kind, why)
                v.errors = [e for e in v.errors if e.error_type != "validationError"]
                ref = Reference(reference_key="topic", reference_value=kind)
                v.errors.append(Error(error_type="validationError", error_level="WARNING",
                                      error_description=f"{kind}: {why}",
                                      error_references=[ref]))  # fmt: skip
            sent.add(serial)
