"""Simulated AGVs as VDA 5050 clients on a broker (``agvtwin agv-sim``).

Each :class:`~agvtwin.adapters.vda5050.vehicle.Vehicle` gets an MQTT connection of its own,
with the last will CONNECTIONBROKEN, and on connecting sends ``connection`` ONLINE and its
``factsheet`` (both retained); then its ``state`` on every change and at least once a second,
and ``visualization`` ten times a second. Orders and instant actions arrive in paho's
thread and wait in a queue; one loop applies them and drives the vehicles, so a vehicle is
only ever touched by one thread. A message that is not JSON or breaks the schema, or is of a
later protocol version than the vehicle's, is refused with a ``validationError`` in the
vehicle's state, and logged.

The vehicles speak VDA 5050 2.0, 2.1 or 3.0 (:func:`speak`, :func:`hear`): 2.1 inside, the
2.0 and 3.0 messages on the wire. As 3.0 vehicles they take zone sets, RELEASE and BLOCKED
zones: they ask to enter each RELEASE zone and wait for the master's grant, and never enter a
BLOCKED zone.
"""

from __future__ import annotations

import json
import logging
import math
import queue
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from pydantic import ValidationError

from agvtwin.adapters.vda5050 import v2_0
from agvtwin.adapters.vda5050 import v3_0 as v3
from agvtwin.adapters.vda5050.mqtt import Broker, Client
from agvtwin.adapters.vda5050.orders import INTERFACE, Headers, topic, topic_major
from agvtwin.adapters.vda5050.v2_1 import VERSION
from agvtwin.adapters.vda5050.v2_1.connection import Connection
from agvtwin.adapters.vda5050.v2_1.instant_actions import InstantActions
from agvtwin.adapters.vda5050.v2_1.order import Order
from agvtwin.adapters.vda5050.v2_1.state import Error, Reference
from agvtwin.adapters.vda5050.v3_0 import bridge
from agvtwin.adapters.vda5050.v3_0 import instant_actions as v3_instant_actions
from agvtwin.adapters.vda5050.v3_0 import order as v3_order
from agvtwin.adapters.vda5050.v3_0.responses import Responses
from agvtwin.adapters.vda5050.v3_0.state import ZoneRequest, ZoneSetState
from agvtwin.adapters.vda5050.v3_0.zone_set import ZoneSetMessage
from agvtwin.adapters.vda5050.vehicle import Vehicle, ZoneShape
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
VERSIONS = {"2.0": v2_0.VERSION, "2.1": VERSION, "3.0": v3.VERSION}
"""The protocol versions the simulated AGVs speak (``agv-sim --version``)."""
ZONE_TYPES = ("RELEASE", "BLOCKED")
"""The zone types a 3.0 simulated AGV understands."""


def speak(v: Vehicle, kind: str, header: dict[str, object], state_header_id: int = 0) -> bytes:
    """Vehicle ``v``'s message ``kind`` (``state``, ``visualization``, ``factsheet``) in the
    protocol version its ``header`` gives; a 3.0 visualization names the state it goes with
    (``state_header_id``)."""
    message = getattr(v, kind)(header)
    if header["version"] != v3.VERSION:
        return bytes(message.encode())
    if kind == "state":
        requests = [ZoneRequest(request_id=z, request_type="ACCESS", zone_id=z,
                                zone_set_id=v.enabled or "", request_status=status)
                    for z, status in v.zone_requests().items()]  # fmt: skip
        sets = [ZoneSetState(zone_set_id=k, map_id=v.map_id,
                             zone_set_status="ENABLED" if k == v.enabled else "DISABLED")
                for k in v.zone_sets]  # fmt: skip
        return bridge.vehicle_state_out(message, requests, sets, v.instant_ids).encode()
    if kind == "visualization":
        return bridge.vehicle_visualization_out(message, header, state_header_id).encode()
    if kind == "factsheet":
        return bridge.vehicle_factsheet_out(message, list(v.zone_types)).encode()
    raise ValueError(kind)


def _level(version: str) -> tuple[int, int]:
    """A version's major and minor numbers (ValueError for none)."""
    major, minor = version.split(".")[:2]
    return int(major), int(minor)


def hear(v: Vehicle, kind: str, payload: bytes, version: str) -> set[str]:
    """Apply a message from the master to vehicle ``v``, which speaks ``version``; what to
    send at once besides its state (``factsheet``).

    Raises:
        ValueError: for a message it cannot read, or of a later version than its own (a
            pydantic ``ValidationError`` for one that breaks the schema).
    """
    announced = json.loads(payload).get("version") if payload[:1] == b"{" else None
    if isinstance(announced, str) and _level(announced) > _level(version):
        raise ValueError(f"{kind} version {announced} is not compatible with the vehicle's "
                         f"{version}")  # fmt: skip
    third = version == v3.VERSION
    if kind == "order":
        v.receive_order(bridge.vehicle_order_in(v3_order.Order.decode(payload)) if third
                        else Order.decode(payload))  # fmt: skip
    elif kind == "instantActions":
        message = (bridge.vehicle_instant_actions_in(v3_instant_actions.InstantActions.decode(
            payload)) if third else InstantActions.decode(payload))  # fmt: skip
        return v.instant(message) - {"state"}
    elif kind == "zoneSet" and third:
        z = ZoneSetMessage.decode(payload).zone_set
        shapes = [ZoneShape(x.zone_id, x.zone_type, tuple((p.x, p.y) for p in x.vertices))
                  for x in z.zones if x.zone_type in v.zone_types]  # fmt: skip
        why = v.store_zone_set(z.zone_set_id, shapes)
        if why is not None:
            raise ValueError(why)
    elif kind == "responses" and third:
        for r in Responses.decode(payload).responses:
            v.answer(r.request_id, r.grant_type)
    else:
        raise ValueError(f"no {kind} messages in VDA 5050 {version}")
    return set()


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
        version: the protocol version they speak (one of :data:`VERSIONS`' values).
    """

    def __init__(
        self,
        broker: Broker,
        vehicles: Sequence[Vehicle],
        interface: str = INTERFACE,
        speed: float = 1.0,
        version: str = VERSION,
    ) -> None:
        self.vehicles = {v.serial: v for v in vehicles}
        self.interface, self.speed, self.version = interface, speed, version
        if version == v3.VERSION:
            for v in vehicles:
                v.zone_types = ZONE_TYPES
        self.inbox: queue.Queue[tuple[str, str, bytes | int]] = queue.Queue()
        """(serial, topic kind, payload, or the size of one too long to read)."""
        self.headers = {v.serial: Headers(version, v.manufacturer, v.serial) for v in vehicles}
        self.clients: dict[str, Client] = {}
        self._stop = threading.Event()
        for v in vehicles:
            broken = self._connection(v, "CONNECTIONBROKEN")
            heard = ("order", "instantActions", "zoneSet", "responses") if (
                version == v3.VERSION) else ("order", "instantActions")  # fmt: skip
            self.clients[v.serial] = Client(
                broker, f"{v.manufacturer}-{v.serial}",
                on_message=self._receiver(v.serial),
                will=(self._topic(v, "connection"), broken),
                subscriptions=tuple(self._topic(v, k) for k in heard),
                on_connect=self._announcer(v),
            )  # fmt: skip

    def _topic(self, v: Vehicle, name: str) -> str:
        return topic(self.interface, topic_major(self.version), v.manufacturer, v.serial, name)

    def _connection(self, v: Vehicle, state: str) -> bytes:
        """The vehicle's next ``connection`` message, in its version."""
        c = Connection(**self.headers[v.serial].next("connection"),
                       connection_state=state)  # fmt: skip
        return (bridge.vehicle_connection_out(c) if self.version == v3.VERSION else c).encode()

    def _send(self, v: Vehicle, name: str) -> None:
        headers = self.headers[v.serial]
        message = speak(v, name, headers.next(name), headers.counts.get("state", 0))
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
            offline = self._connection(v, "OFFLINE")
            self.clients[v.serial].publish(self._topic(v, "connection"), offline, "connection")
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
                    online = self._connection(v, "ONLINE")
                    self.clients[serial].publish(self._topic(v, "connection"), online,
                                                 "connection")  # fmt: skip
                    self._send(v, "factsheet")
                else:
                    for name in hear(v, kind, payload, self.version):
                        self._send(v, name)
            except (ValidationError, ValueError, UnicodeDecodeError, AttributeError) as exc:
                why = str(exc).splitlines()[0][:200]
                log.warning("%s: refused a %s message: %s", serial, kind, why)
                v.errors = [e for e in v.errors if e.error_type != "validationError"]
                ref = Reference(reference_key="topic", reference_value=kind)
                v.errors.append(Error(error_type="validationError", error_level="WARNING",
                                      error_description=f"{kind}: {why}",
                                      error_references=[ref]))  # fmt: skip
            sent.add(serial)
