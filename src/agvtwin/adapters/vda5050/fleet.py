"""A fleet on a VDA 5050 broker behind the twin's :class:`~agvtwin.twin.vehicles.VehicleAdapter`:
the master control.

The second control layer (:class:`~agvtwin.control.master.MasterControl`: dispatch, planner, zone
reservations, closures) runs here; the vehicles run their own first layer. Each AGV gets one
order for as long as it can go on with it: the zones it may enter now are the order's base,
the planned rest its horizon, and every change goes out as an order update stitched at the
last base node, one at a time (the next when the AGV's state has acknowledged the last, so
that an update lost on the way cannot leave the AGV unable to stitch the next); station
visits are nodes of their own in the zone (``pick``/``drop`` with their ``duration``,
``startCharging``). Zones are released as the reported positions leave them.

What comes in (``state``, ``connection``, ``factsheet``) is queued by the MQTT thread and
applied in the twin's thread (as it arrives, between steps: :meth:`Vda5050Fleet.take_in`), so
the control is only ever touched by one thread. ``visualization`` (ten a second per AGV) is
only kept, the latest per AGV, and read when someone asks for the poses (the page). A
message that is not JSON or breaks the schema, one from a serial number the fleet does not
have, and a state that contradicts the AGV's order (it stands in a zone it does not hold, or
reports a node it was never sent) are each refused, counted and logged; the rest of the
fleet goes on. An AGV that goes ``CONNECTIONBROKEN`` or ``OFFLINE`` keeps the zones it holds
(closed to the others) and is planned round; when it is heard again it goes on with its
order if it still has it, else it is re-initialised: its order is cancelled if it runs one,
and a new one begins where it stands. An AGV that rejects an order is re-initialised too:
the plan goes on from where it stands.
"""

from __future__ import annotations

import json
import logging
import math
import queue
import threading
import time
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from functools import partial

import numpy as np
from pydantic import ValidationError

from agvtwin.adapters.sim import mission_infos, notice_event
from agvtwin.adapters.vda5050 import v2_0
from agvtwin.adapters.vda5050 import v3_0 as v3
from agvtwin.adapters.vda5050.common import parse_timestamp
from agvtwin.adapters.vda5050.listener import StateMapper
from agvtwin.adapters.vda5050.master import OrderSender, Publisher
from agvtwin.adapters.vda5050.orders import INTERFACE, Headers, OrderTrack, topic, topic_major
from agvtwin.adapters.vda5050.restart import Takeover, action_id, new_order_id, run_stamp
from agvtwin.adapters.vda5050.v2_0 import factsheet as v2_0_factsheet
from agvtwin.adapters.vda5050.v2_0 import state as v2_0_state
from agvtwin.adapters.vda5050.v2_1 import MAJOR, VERSION
from agvtwin.adapters.vda5050.v2_1.connection import Connection
from agvtwin.adapters.vda5050.v2_1.factsheet import Factsheet
from agvtwin.adapters.vda5050.v2_1.instant_actions import InstantActions
from agvtwin.adapters.vda5050.v2_1.order import Action, ActionParameter, Order
from agvtwin.adapters.vda5050.v2_1.state import State
from agvtwin.adapters.vda5050.v2_1.visualization import Visualization
from agvtwin.adapters.vda5050.v3_0 import bridge
from agvtwin.adapters.vda5050.v3_0 import connection as v3_connection
from agvtwin.adapters.vda5050.v3_0 import factsheet as v3_factsheet
from agvtwin.adapters.vda5050.v3_0 import state as v3_state
from agvtwin.adapters.vda5050.v3_0 import visualization as v3_visualization
from agvtwin.adapters.vda5050.v3_0.responses import GrantType, Response, Responses
from agvtwin.adapters.vda5050.v3_0.zone_set import ZoneSetMessage
from agvtwin.adapters.vda5050.zones import SUPPORTED, zone_of_id, zone_set
from agvtwin.control.master import MasterControl
from agvtwin.control.words import Step
from agvtwin.errors import ParameterError
from agvtwin.physical.model import AgvParams
from agvtwin.physical.sensor import RangeScan
from agvtwin.twin.events import (
    AlarmCleared,
    AlarmRaised,
    Event,
    FaultCleared,
    FaultRaised,
    PathPlanned,
    Zone,
)
from agvtwin.twin.vehicles import MissionInfo, Pose

log = logging.getLogger(__name__)

DONE_STATES = ("FINISHED", "FAILED")
STATE_INTERVAL = 30.0
"""Seconds a vehicle may go between states (VDA 5050 2.1 section 6.10: "at the latest every
30 s"), unless its factsheet's ``defaultStateInterval`` says less."""
REJECTIONS_IN_A_ROW = 3
"""Orders a vehicle may reject in a row before the master stops sending it any (its mission,
if not picked up yet, goes to another vehicle; the twin raises a fault)."""
CONTROLLED = ("AUTOMATIC", "SEMIAUTOMATIC")
"""The operating modes in which a vehicle takes the master's orders (2.1 section 6.10.6; 3.0's
STARTUP, INTERVENED and TEACH_IN are read as SERVICE, MANUAL and TEACHIN)."""
CLEAR_AFTER = 10
"""Finished instant actions a 3.0 vehicle may keep in its state before the master clears them."""
HEADER_RESTART = 5
"""Messages in a row whose ``headerId`` is behind the last one, counting up again, after
which the vehicle is taken to have restarted without saying so on ``connection``."""
Value = str | bool | int | float


def silence_limit(interval: float) -> float:
    """Seconds without a state after which a vehicle that sends one every ``interval``
    seconds at the latest is silent: a margin of a quarter of the interval, 2 s at least
    (3 s for a vehicle reporting every second, 37.5 s for the specification's 30 s)."""
    return interval + max(2.0, interval / 4)


def spoken_version(announced: str) -> str:
    """The protocol version the master writes to a vehicle whose headers say ``announced``:
    2.0.0 to a 2.0 vehicle (a strict one rejects every 2.1 order as incompatible), 2.1.0 to
    2.1 and to later 2.x vehicles (a minor version reads the ones before it), 3.0.0 to 3.x.

    Raises:
        ValueError: for another major version (its messages are refused).
    """
    major, _, rest = announced.partition(".")
    minor = rest.partition(".")[0]
    if major not in ("2", "3") or not minor.isdigit():
        raise ValueError(f"VDA 5050 version {announced!r}: the master speaks 2.0, 2.1 and 3.0")
    if major == "3":
        return v3.VERSION
    return v2_0.VERSION if int(minor) == 0 else VERSION


@dataclass
class _Agv:
    """What the master knows of one AGV beyond the control's plan."""

    name: str
    """Its name in the twin."""
    index: int
    serial: str
    """Its serial number (with its manufacturer: the vehicle, in every topic and header)."""
    manufacturer: str | None = None
    """Its manufacturer (None: the first heard with its serial number)."""
    version: str = VERSION
    """The protocol version the master writes to it (see :func:`spoken_version`)."""
    headers: Headers | None = None
    sender: OrderSender | None = None
    orders: int = 0
    lost: bool = True
    """Not reachable, or not yet (re-)initialised: the control treats it as absent."""
    cancelling: bool = False
    stitch: Step | None = None
    sent_horizon: tuple[Step, ...] = ()
    pose: Pose | None = None
    max_nodes: int | None = None
    problem: str | None = None
    instant_ids: int = 0
    paused: bool = False
    path: tuple[Zone, ...] = ()
    way: list[int] | None = None
    heard_at: float | None = None
    """The master's time of its last state (None: none since the master started)."""
    gaps: deque[float] = field(default_factory=lambda: deque(maxlen=50))
    """Seconds between its last states (its rhythm: a vehicle may report less often idle)."""
    state_interval: float = STATE_INTERVAL
    max_speed: float | None = None
    silent: bool = False
    refusing: str | None = None
    """Why the master sends it no more orders (it rejected them), if it does not."""
    rejected_in_row: int = 0
    online: bool | None = None
    unfit: str | None = None
    """Why it cannot serve some stations (its factsheet's actions), if it cannot."""
    header_ids: dict[str, int] = field(default_factory=dict)
    behind: dict[str, tuple[int, int]] = field(default_factory=dict)
    order_ids: set[str] = field(default_factory=set)
    unknown_order: str | None = None
    instant_limit: int | None = None
    """The most instant action states its state holds (3.0's factsheet), if it says."""
    mode: str = "AUTOMATIC"
    """Its operating mode, as last reported."""
    hibernated: bool = False
    """It went HIBERNATING (3.0), which clears its order, and is not heard since."""
    cleared_at: float = -math.inf
    """When it was last sent ``clearInstantActions`` (3.0)."""
    factsheet_asked: bool = False
    """A ``factsheetRequest`` went to it (since it last came ONLINE)."""
    zones: bool = False
    """Given the floor's zones (a 3.0 vehicle whose factsheet lists RELEASE and BLOCKED)."""
    zone_limit: int | None = None
    zone_set: str | None = None
    """The zone set last sent to it (None: none yet)."""
    zone_set_sent_at: float = -math.inf
    enable_sent_at: float | None = None
    """When ``enableZoneSet`` for that set went (None: not yet)."""
    requests: list[v3_state.ZoneRequest] = field(default_factory=list)
    """Its zone requests, as its last state stated them."""
    answers: dict[str, tuple[str, float]] = field(default_factory=dict)
    """Its zone requests answered: request id -> (grant type, when last sent)."""
    inside: set[str] = field(default_factory=set)
    """The RELEASE zones it holds: granted, and its request not yet dropped."""


@dataclass
class FleetFigures:
    """What the master counted."""

    messages: dict[str, int] = field(default_factory=dict)
    refused: int = 0
    unknown: int = 0
    contradicting: int = 0
    orders_sent: int = 0
    rejections: int = 0
    reinitialised: int = 0
    given_up: int = 0
    """Vehicles the master stopped sending orders to (they rejected too many in a row)."""
    silences: int = 0
    out_of_range: int = 0
    """Messages refused for a value the schema or the vehicle's factsheet does not allow."""
    stale: int = 0
    """Messages ignored because their ``headerId`` went back without a reconnection."""
    skipped: int = 0
    r"""States that never arrived: the ``headerId``\ s a vehicle's states skipped (counted from
    the last one it sent; a reconnection starts the count anew)."""
    unknown_orders: int = 0
    """States naming an order the master never sent that vehicle."""
    zone_sets: int = 0
    """Zone sets sent to 3.0 vehicles."""
    zone_grants: int = 0
    """RELEASE zone requests granted."""
    zone_queued: int = 0
    """RELEASE zone requests answered QUEUED (the zone is another vehicle's for now)."""
    zone_rejected: int = 0
    """Zone requests answered REJECTED (for a zone or zone set the master did not send)."""


class OutOfRangeError(ValueError):
    """A value the schema or the vehicle's factsheet does not allow."""


MAX_COORDINATE = 1e6
"""Metres from a map's origin beyond which no position is believed."""


class Vda5050Fleet:
    """The fleet on a broker, as the twin reaches it.

    Args:
        master: the master control, the second layer (the scenario's floor, stations, missions).
        names: the AGVs' names in the twin, in the control's order.
        map_id: the map the nodes lie on (the vehicles' ``mapId``).
        publisher: where messages go (set later with :meth:`connect` for MQTT).
        interface: the topics' first level.
        on_params: told the fleet's parameters when factsheets change them.
        clock: the wall clock (seconds; a test may run its own).
        wall: the time of day (seconds since the epoch: what state timestamps say).
        stations: the parameters each station's ``pick`` and ``drop`` carry (the scenario's).
        vehicles: each AGV's manufacturer and serial number, in the control's order (default:
            its name as serial number, and the first manufacturer heard with it).
    """

    def __init__(
        self,
        master: MasterControl,
        names: Sequence[str],
        map_id: str,
        publisher: Publisher | None = None,
        interface: str = INTERFACE,
        on_params: Callable[[AgvParams], None] | None = None,
        clock: Callable[[], float] = time.monotonic,
        wall: Callable[[], float] = time.time,
        stations: Mapping[str, Mapping[str, Value]] | None = None,
        vehicles: Sequence[tuple[str | None, str]] | None = None,
    ) -> None:
        if len(names) != master.n:
            raise ParameterError(f"{len(names)} names for a fleet of {master.n} AGVs")
        self.master, self.map_id, self.interface = master, map_id, interface
        self.publisher = publisher
        self.on_params = on_params
        self._names = list(names)
        pairs = list(vehicles) if vehicles is not None else [(None, n) for n in names]
        if len(pairs) != len(names) or len(set(pairs)) != len(pairs):
            raise ParameterError("each AGV needs its own manufacturer and serial number")
        self.agvs = {
            name: _Agv(name, i, serial, maker)
            for i, (name, (maker, serial)) in enumerate(zip(names, pairs, strict=True))
        }
        self._by_serial: dict[str, list[_Agv]] = {}
        for a in self.agvs.values():
            self._by_serial.setdefault(a.serial, []).append(a)
        self.mapper = StateMapper(master.geometry, master.params.battery_wh)
        self.figures = FleetFigures()
        self.inbox: queue.Queue[tuple[str, bytes]] = queue.Queue()
        self.arrived = threading.Event()
        """Set when a message arrives (the caller may then :meth:`take_in` at once)."""
        self.lags: deque[float] = deque(maxlen=100_000)
        """Seconds from each state's timestamp to the twin taking it in (the latest)."""
        self._stamps: list[float] = []
        self._shown: dict[str, tuple[str, str, bytes]] = {}  # latest visualization per AGV, unread
        self._wall = wall
        self._clock = clock
        self._start = clock() - master.t
        self._now = master.t
        self._outbox: list[Event] = []
        self._carried: dict[int, tuple[str, float | None]] = {}
        self._factsheets: dict[str, Factsheet] = {}
        self._unknown: set[str] = set()
        self._due: set[int] = set()
        self._stations = {k: dict(v) for k, v in (stations or {}).items()}
        self._closed: frozenset[Zone] = frozenset()
        """The free zones the twin has closed."""
        self._blocked: frozenset[Zone] = frozenset()
        """Those the 3.0 vehicles' zone set has BLOCKED (those no vehicle holds)."""
        self._zone_sets = 0
        self.run = run_stamp(wall())
        """This run's stamp: in every order id and zone set id, so that no two runs' orders or
        zone sets are confused."""
        self.takeover: Takeover | None = None
        """What this master takes over from an earlier run on the same history (see
        :meth:`take_over`), if anything."""
        for i in range(master.n):  # nobody is there until heard
            master.lost(i)

    # the VehicleAdapter protocol -------------------------------------------------------------

    @property
    def names(self) -> Sequence[str]:
        """The AGVs' names in the twin."""
        return self._names

    def identity(self, agv: str) -> tuple[str | None, str]:
        """AGV ``agv``'s manufacturer (None: none heard yet) and serial number."""
        a = self._agv(agv)
        return a.manufacturer, a.serial

    @property
    def now(self) -> float:
        """Seconds since the master started, read from the wall clock (a real fleet runs in
        real time) when a step begins: one step's events, and what the twin's services do
        after it, all carry the same time, so they stay in time order."""
        return self._now

    def advance(self, until: float) -> None:
        """Apply what arrived, plan, and send what changed (the vehicles run in real time:
        the caller paces the steps; ``until`` is not waited for)."""
        self.take_in()
        self._silences()
        master = self.master
        master.step(self.now)
        for i in master.stop_charging:
            self._instant(self._names[i], "stopCharging")
        master.stop_charging.clear()
        self._notices()
        self._orders(master.take_changed())
        self._paths()
        self._refresh_zones()
        for a in self.agvs.values():  # a zone come free is granted now, not at the next state
            if any(r.request_status == "REQUESTED" for r in a.requests):
                self._answer_zones(a)

    def take_in(self) -> None:
        """Apply the messages that arrived (states, connections, factsheets), at the wall
        clock's time now (the control's clock too: what it notices, a delivery say, is an
        event of this moment, in time order with the states)."""
        self.arrived.clear()
        self._now = max(self._now, self._clock() - self._start)
        self.master.t = self._now
        self._drain()
        self._notices()

    def silent_after(self, agv: str) -> float:
        """Seconds without a state after which AGV ``agv`` is silent: judged by its own
        rhythm (:func:`silence_limit` of its factsheet's ``defaultStateInterval``, else of
        the specification's 30 s, and never below the longest gap seen between its states)."""
        a = self._agv(agv)
        return silence_limit(max([a.state_interval, *a.gaps]))

    def _silences(self) -> None:
        """Plan round each vehicle silent past its limit (judged by the clock: a broker down
        silences them all); its mission, if not picked up, goes back to the line."""
        for a in self.agvs.values():
            if a.lost or a.heard_at is None or a.silent:
                continue
            quiet = self.now - a.heard_at
            if quiet > self.silent_after(a.name):
                log.warning("%s is silent (no state for %.0f s): planned round until heard",
                            a.name, quiet)  # fmt: skip
                a.silent, a.lost = True, True
                self.figures.silences += 1
                self.master.lost(a.index)
                self._notices()
                self._orders(self.master.take_changed())

    def poll(self) -> list[Event]:
        """The events since the last poll, in time order; the states among them count in
        :attr:`lags` (they reach the twin now)."""
        out, self._outbox = self._outbox, []
        out.sort(key=lambda e: e.t)
        if self._stamps:
            now = self._wall()
            self.lags.extend(now - stamp for stamp in self._stamps)
            self._stamps.clear()
        return out

    def scans(self) -> list[RangeScan]:
        """No range scans travel over VDA 5050."""
        return []

    def close_zones(self, zones: set[Zone]) -> list[str]:
        """Close exactly these zones in the plan; the AGVs replanned."""
        master = self.master
        closed = np.zeros(master.lattice.n_vertices, dtype=np.bool_)
        for a, b in zones:
            v = master.lattice.vertex_of_zone[a * master.cols + b]
            if v >= 0:
                closed[v] = True
        replanned = [self._names[i] for i in master.close_zones(closed)]
        self._orders(master.take_changed())
        self._paths()
        self._closed = frozenset(z for z in zones if self._vertex_of(f"zone-{z[0]}-{z[1]}") >= 0)
        self._refresh_zones()  # the 3.0 vehicles' BLOCKED zones
        return replanned

    def send_to_charger(self, agv: str, charger: str, until_wh: float, seconds: float) -> None:
        """Send an AGV to charge (the plan takes it there; it charges on arrival)."""
        self.master.control.send_to_charger(self._agv(agv).index, charger, until_wh, seconds)

    def hold_back(self, agv: str, held: bool) -> None:
        """No new missions for this AGV (or again)."""
        self.master.control.hold_back(self._agv(agv).index, held)

    def resolve(self, agv: str) -> None:
        """An escape for this AGV at the next plan step."""
        self.master.control.unstick(self._agv(agv).index)

    def pause(self, agv: str, paused: bool) -> None:
        """``startPause`` or ``stopPause``."""
        a = self._agv(agv)
        a.paused = paused
        self._instant(agv, "startPause" if paused else "stopPause")

    def add_mission(self, origin: str, destination: str) -> int:
        """A new mission, released now."""
        return self.master.control.add_mission(origin, destination).id

    def missions(self) -> list[MissionInfo]:
        """The missions released so far."""
        return mission_infos(self.master.control.by_id, self._carried, self.master.t)

    def poses(self) -> list[Pose]:
        """Every AGV's pose as last reported (where it was planned to stand if never)."""
        for name in list(self._shown):
            manufacturer, major, payload = self._shown.pop(name)
            self._take(self.agvs[name], "visualization", manufacturer, payload, major)
        out = []
        for name, a in self.agvs.items():
            if a.pose is None:
                x, y = self.master.centre(int(self.master.zone[a.index]))
                wx, wy = self.master.geometry.corner.apply(x, y)
                out.append(Pose(name, float(wx), float(wy), 0.0, 0.0))
            else:
                out.append(a.pose)
        return out

    def waiting(self) -> list[tuple[str, Zone, Zone]]:
        """The paper planner's waiting AGVs, waiting zones and collision areas."""
        master = self.master
        waits = getattr(master.control.planner, "waits", {})
        zone, cols = master.lattice.zone_of_vertex, master.cols
        return [
            (self._names[i], divmod(int(zone[w]), cols), divmod(int(zone[c]), cols))
            for i, (w, c) in sorted(waits.items())
        ]

    def summary(self) -> dict[str, object]:
        """What the master counted (messages in, refused, orders out, re-initialisations),
        and how late the last thousand states reached the twin (median, p99, ms)."""
        out: dict[str, object] = asdict(self.figures)
        recent = np.array(list(self.lags)[-1000:]) * 1000.0
        out["state_lag_ms"] = None if not recent.size else {
            "median": round(float(np.median(recent)), 1),
            "p99": round(float(np.percentile(recent, 99)), 1),
        }  # fmt: skip
        return out

    # what arrives --------------------------------------------------------------------------------

    def receive(self, topic_name: str, payload: bytes) -> None:
        """A message from the broker (the MQTT thread): queued for the twin, or (the poses of
        ``visualization``) kept until asked for."""
        if topic_name.endswith("/visualization"):
            levels = topic_name.split("/")
            a = self._find(levels[-3], levels[-2]) if len(levels) >= 5 else None
            if a is not None:
                self._shown[a.name] = (levels[-3], levels[-4], payload)
                return
        self.inbox.put((topic_name, payload))
        self.arrived.set()

    def subscriptions(self) -> tuple[str, ...]:
        """The topic filters the master listens to (2.x and 3.0 vehicles)."""
        return tuple(f"{self.interface}/{major}/+/+/{k}" for major in (MAJOR, v3.MAJOR)
                     for k in ("state", "connection", "factsheet", "visualization"))  # fmt: skip

    def _drain(self) -> None:
        while True:
            try:
                topic_name, payload = self.inbox.get_nowait()
            except queue.Empty:
                return
            self._apply(topic_name, payload)

    def _apply(self, topic_name: str, payload: bytes) -> None:
        levels = topic_name.split("/")
        kind = levels[-1]
        serial = levels[-2] if len(levels) >= 5 else ""
        a = self._find(levels[-3], serial) if serial else None
        if a is None:
            self.figures.messages[kind] = self.figures.messages.get(kind, 0) + 1
            self.figures.unknown += 1
            if serial not in self._unknown:
                self._unknown.add(serial)
                log.warning("a %s message from %r of %r, which is not in the fleet (%s): "
                            "ignored", kind, serial, levels[-3] if len(levels) >= 5 else "",
                            ", ".join(a.serial for a in self.agvs.values()))  # fmt: skip
            return
        self._take(a, kind, levels[-3], payload, levels[-4])

    def _find(self, manufacturer: str, serial: str) -> _Agv | None:
        """The AGV a topic's manufacturer and serial number name: that pair's, else one with
        this serial number whose manufacturer is not known yet, else any with this serial
        number (its messages are refused: another manufacturer's), else None."""
        candidates = self._by_serial.get(serial, [])
        for a in candidates:
            if a.manufacturer == manufacturer:
                return a
        unbound = [a for a in candidates if a.manufacturer is None]
        return next(iter(unbound or candidates), None)

    def _take(self, a: _Agv, kind: str, manufacturer: str, payload: bytes, major: str) -> None:
        """Decode, check and use one message from AGV ``a`` (refused: counted and logged); a
        3.0 vehicle's (``major`` v3) is read as 2.1 (:mod:`~.v3_0.bridge`)."""
        figures = self.figures
        figures.messages[kind] = figures.messages.get(kind, 0) + 1
        third = major == v3.MAJOR
        try:
            if a.manufacturer is not None and manufacturer != a.manufacturer:
                raise ValueError(
                    f"from manufacturer {manufacturer!r}, but {a.name} is {a.manufacturer!r}'s "
                    "(a vehicle is its manufacturer and serial number)"
                )
            if kind == "state":
                s3 = v3_state.State.decode(payload) if third else None
                s = bridge.state_in(s3) if s3 is not None else (
                    v2_0_state.State if _says_2_0(payload) else State).decode(payload)  # fmt: skip
                self._identify(a, manufacturer, s.version, s.manufacturer, s.serial_number, major)
                if self._fresh(a, kind, s.header_id):
                    self._state(a, manufacturer, s)
                    self._ask_factsheet(a)
                    if s3 is not None:
                        self._clear_instant_actions(a, s3)
                    if s3 is not None:  # absent too: a vehicle taken over drives its base
                        self._zone_requests(a, s3)
            elif kind == "connection":
                c3 = v3_connection.Connection.decode(payload) if third else None
                c = bridge.connection_in(c3) if c3 is not None else Connection.decode(payload)
                if c3 is not None and c3.connection_state == "HIBERNATING":
                    a.hibernated = True  # its order is cleared (3.0, 6.6.7): a new one on waking
                self._identify(a, manufacturer, c.version, c.manufacturer, c.serial_number, major)
                a.header_ids.clear()  # a reconnection: its counters may begin anew
                a.behind.clear()
                self._fresh(a, kind, c.header_id)
                self._connection(a, c)
            elif kind == "factsheet":
                f3 = v3_factsheet.Factsheet.decode(payload) if third else None
                model = v2_0_factsheet.Factsheet if _says_2_0(payload) else Factsheet
                f = bridge.factsheet_in(f3) if f3 is not None else model.decode(payload)
                self._identify(a, manufacturer, f.version, f.manufacturer, f.serial_number, major)
                if f.header_id is None or self._fresh(a, kind, f.header_id):
                    zones = bridge.supported_zones(f3) if f3 is not None else []
                    a.zones = all(z in zones for z in SUPPORTED)
                    a.zone_limit = bridge.zone_limit(f3) if f3 is not None else None
                    a.instant_limit = bridge.instant_limit(f3) if f3 is not None else None
                    self._factsheet(a, f)
                    self._send_zones(a)
            elif kind == "visualization":
                v = bridge.visualization_in(v3_visualization.Visualization.decode(payload)) if (
                    third) else Visualization.decode(payload)  # fmt: skip
                self._identify(a, manufacturer, v.version, v.manufacturer, v.serial_number, major)
                fresh = v.header_id is None or self._fresh(a, kind, v.header_id)
                if fresh and v.agv_position is not None:
                    vel = v.velocity
                    p = v.agv_position
                    speed = self._motion(a, p.x, p.y, vel.vx if vel else None,
                                         vel.vy if vel else None)  # fmt: skip
                    a.pose = Pose(a.name, p.x, p.y, p.theta, speed)
        except (ValidationError, json.JSONDecodeError, UnicodeDecodeError, ValueError) as exc:
            figures.refused += 1
            if isinstance(exc, OutOfRangeError):
                figures.out_of_range += 1
            log.warning("%s: refused a %s message: %s", a.name, kind, _why(exc))

    def _fresh(self, a: _Agv, kind: str, header_id: int) -> bool:
        """Whether a message with this ``headerId`` is newer than the last of its kind from
        AGV ``a`` (one that goes back without a reconnection, a duplicate or a replay, is
        ignored and counted; :data:`HEADER_RESTART` of them counting up again are taken as a
        vehicle that restarted without saying so)."""
        last = a.header_ids.get(kind)
        if last is None or header_id > last:
            if kind == "state" and last is not None:
                self.figures.skipped += header_id - last - 1
            a.header_ids[kind] = header_id
            a.behind.pop(kind, None)
            return True
        run, previous = a.behind.get(kind, (0, -1))
        run = run + 1 if header_id > previous else 1
        if run >= HEADER_RESTART:
            log.warning("%s: its %s headerIds began anew at %d without a reconnection: taken "
                        "as a restart", a.name, kind, header_id - run + 1)  # fmt: skip
            a.header_ids[kind] = header_id
            a.behind.pop(kind, None)
            return True
        a.behind[kind] = (run, header_id)
        self.figures.stale += 1
        if run == 1:
            log.warning("%s: a %s with headerId %d, not after the last (%d): ignored", a.name,
                        kind, header_id, last)  # fmt: skip
        return False

    def _motion(self, a: _Agv, x: float, y: float, vx: float | None, vy: float | None) -> float:
        """The speed of a reported motion (raises :class:`OutOfRangeError` for a position no floor
        has or a speed beyond the vehicle's top speed, with a margin for measurement)."""
        if not (abs(x) < MAX_COORDINATE and abs(y) < MAX_COORDINATE):
            raise OutOfRangeError(f"a position of ({x:.3g}, {y:.3g}) m lies on no floor")
        speed = math.hypot(vx or 0.0, vy or 0.0)
        top = a.max_speed if a.max_speed is not None else self.master.base_params.max_speed
        if not speed <= 1.25 * top + 0.1:
            raise OutOfRangeError(
                f"a speed of {speed:.3g} m/s, beyond its top speed of {top:g} m/s"
            )
        return speed

    def _identify(
        self,
        a: _Agv,
        manufacturer: str,
        announced: str | None,
        says_manufacturer: str | None,
        says_serial: str | None,
        major: str,
    ) -> None:
        """Check a message's header against its topic (raises ValueError: a message that
        speaks for another vehicle, or in another major version, is refused), then take the
        vehicle's version from it."""
        if announced is not None and topic_major(announced) != major:
            raise ValueError(f"version {announced} on a {major} topic")
        for field_, said, topic_level in (("manufacturer", says_manufacturer, manufacturer),
                                          ("serialNumber", says_serial, a.serial)):  # fmt: skip
            if said is not None and said != topic_level:
                raise ValueError(f"its header's {field_} is {said!r}, its topic's {topic_level!r}")
        if announced is not None:  # optional in a visualization
            self._speaks(a, announced)
        if a.manufacturer is None:  # the first manufacturer heard with this serial: the vehicle's
            a.manufacturer = manufacturer

    def _speaks(self, a: _Agv, announced: str) -> None:
        """AGV ``a`` speaks the version its header announces: from now on the master writes
        to it in that version (raises ValueError for one it does not speak)."""
        version = spoken_version(announced)
        if version != a.version:
            log.info("%s speaks VDA 5050 %s: the master writes %s to it", a.name, announced,
                     version)  # fmt: skip
            a.version = version
            if a.headers is not None:
                a.headers.version = version
            if a.sender is not None and a.manufacturer is not None:
                a.sender.topic = self._topic(a, "order")  # 2.x and 3.0 topics differ

    def _connection(self, a: _Agv, c: Connection) -> None:
        self._outbox.extend(self.mapper.connection(self.now, a.name, c))
        if c.connection_state == "ONLINE" and a.online is False:
            self._forgive(a, "it reconnected")
            a.factsheet_asked = False  # a vehicle back may have changed: ask again if needed
            a.answers.clear()  # its request ids may begin anew
        a.online = c.connection_state == "ONLINE"
        if c.connection_state == "ONLINE" and a.headers is None and a.manufacturer is not None:
            # online, and no state heard yet (e.g. sent before the master subscribed: the
            # connection topic is retained, states are not): ask for one now rather than wait
            # up to the 30 s the specification allows between states
            a.headers = Headers(a.version, a.manufacturer, a.serial)
            self._instant(a.name, "stateRequest")
        if c.connection_state != "ONLINE" and not a.lost:
            log.warning("%s is %s: planned round until it is heard again", a.name,
                        c.connection_state)  # fmt: skip
            a.lost = True
            self.master.lost(a.index)
            self._orders(self.master.take_changed())

    def _factsheet(self, a: _Agv, f: Factsheet) -> None:
        self._factsheets[a.name] = f
        limits = f.protocol_limits.max_array_lens
        a.max_nodes = limits.order_nodes if limits is not None else None
        if a.sender is not None:
            a.sender.max_nodes = a.max_nodes
        timing = f.protocol_limits.timing
        interval = timing.default_state_interval if timing is not None else None
        a.state_interval = min(interval, STATE_INTERVAL) if interval else STATE_INTERVAL
        a.max_speed = f.physical_parameters.speed_max
        self._fit(a, f)
        self._forgive(a, "it sent a new factsheet")
        self._fleet_params()

    def _fit(self, a: _Agv, f: Factsheet) -> None:
        """Keep AGV ``a`` from the stations whose ``pick`` or ``drop`` it cannot do as its
        factsheet says (no such action, or a parameter it requires that the station does
        not give); an alarm says which and why."""
        unfit: dict[str, str] = {}
        for station, given in self._stations.items():
            for kind in ("pick", "drop"):
                why = _unable(f, kind, given)
                if why is not None:
                    unfit[station] = f"{why} (station {station!r})"
                    break
        self.master.control.keep_from(a.index, frozenset(unfit))
        why = None
        if unfit:
            first = next(iter(unfit.values()))
            more = f", and {len(unfit) - 1} more stations" if len(unfit) > 1 else ""
            why = f"cannot serve {len(unfit)} of {len(self._stations)} stations: {first}{more}"
        if why != a.unfit:
            if why is not None:
                log.error("%s %s; add the parameters to the stations in the scenario", a.name,
                          why)  # fmt: skip
                self._outbox.append(AlarmRaised(self.now, a.name, why))
            elif a.unfit is not None:
                self._outbox.append(AlarmCleared(self.now, a.name))
            a.unfit = why

    def _forgive(self, a: _Agv, why: str) -> None:
        """Orders for AGV ``a`` again, if it was given up on (something changed: ``why``)."""
        a.rejected_in_row = 0
        if a.refusing is None:
            return
        log.info("%s: orders again (%s)", a.name, why)
        a.refusing = None
        self._outbox.append(FaultCleared(self.now, a.name))

    def _fleet_params(self) -> None:
        """The planner's speed and footprint from the factsheets: the slowest AGV's top speed,
        the largest footprint (the control plans one type of AGV)."""
        sheets = list(self._factsheets.values())
        master = self.master
        base = master.base_params
        speed = min([f.physical_parameters.speed_max for f in sheets] + [base.max_speed])
        radius = max([_radius(f) for f in sheets] + [0.0]) or base.footprint_radius
        params = replace(master.params, max_speed=speed, footprint_radius=radius)
        if params == master.params:
            return
        if 2 * radius + 0.04 >= master.size:
            log.error("an AGV %.2f m across does not fit the zones of %g m: planning with %.2f m",
                      2 * radius, master.size, 2 * master.params.footprint_radius)  # fmt: skip
            params = replace(params, footprint_radius=master.params.footprint_radius)
        master.params = params
        master.reach = params.footprint_radius + (master.reach - base.footprint_radius)
        if self.on_params is not None:
            self.on_params(params)

    def _state(self, a: _Agv, manufacturer: str, s: State) -> None:
        sent = parse_timestamp(s.timestamp)  # a state whose time cannot be read: refused
        master, i = self.master, a.index
        if a.headers is None:
            a.headers = Headers(a.version, manufacturer, a.serial)
        pos = s.agv_position
        if pos is None:
            raise ValueError("a state without a position: the master needs one")
        charge = s.battery_state.battery_charge
        if not 0.0 <= charge <= 100.0:
            raise OutOfRangeError(f"a batteryCharge of {charge:.3g} %, not a share of 0 to 100")
        v = s.velocity  # the pose until a visualization (optional in VDA 5050) says more
        speed = self._motion(a, pos.x, pos.y, v.vx if v else None, v.vy if v else None)
        earlier = self.takeover is not None and self.takeover.previous(a.name, s.order_id)
        if s.order_id and s.order_id not in a.order_ids and not earlier:
            self.figures.unknown_orders += 1
            if s.order_id != a.unknown_order:
                log.warning("%s reports order %r, which the master never sent it", a.name,
                            s.order_id)  # fmt: skip
            a.unknown_order = s.order_id
        x, y = master.grid(pos.x, pos.y)
        a.pose = Pose(a.name, pos.x, pos.y, pos.theta, speed)
        if a.heard_at is not None:
            a.gaps.append(self.now - a.heard_at)
        a.heard_at, a.silent = self.now, False
        if a.refusing is not None:  # shown where it is, sent nothing
            self._outbox.extend(self.mapper.state(self.now, a.name, s))
            return
        if s.operating_mode not in CONTROLLED:  # driven by hand, serviced: not the master's
            if a.mode != s.operating_mode:
                log.warning("%s is in %s mode: planned round, no orders, until it is back in "
                            "AUTOMATIC", a.name, s.operating_mode)  # fmt: skip
            a.mode = s.operating_mode
            if not a.lost:
                a.lost = True
                master.lost(i)
                self._orders(master.take_changed())
            self._outbox.extend(self.mapper.state(self.now, a.name, s))
            return
        a.mode = s.operating_mode
        if a.lost:
            if not self._take_over(a, s, x, y):  # it still drives an earlier master's base
                self._outbox.extend(self.mapper.state(self.now, a.name, s))
                return
            self._rejoin(a, s, x, y)
            if a.lost:
                return
        sender = a.sender
        if sender is not None:
            sender.heard(s, self.now)
            sender.tick(self.now)
            if sender.rejected is not None:
                self.figures.rejections += 1
                a.rejected_in_row += 1
                log.warning("%s rejected order %s: %s; planning it anew", a.name,
                            sender.track.order_id, sender.rejected)  # fmt: skip
                if a.rejected_in_row >= REJECTIONS_IN_A_ROW:
                    self._give_up(a, sender.rejected)
                self._restart(a)
                return
            if sender.accepted:
                a.rejected_in_row = 0
        done = self._done(a, s)
        problem = master.heard(i, x, y, done, s.battery_state.battery_charge / 100
                                * master.params.battery_wh)  # fmt: skip
        if problem is not None:
            self.figures.contradicting += 1
            if problem != a.problem:
                log.warning("%s: a state that contradicts its order, not used: %s "
                            "(x=%.2f, y=%.2f on map %s)", a.name, problem, pos.x, pos.y,
                            pos.map_id)  # fmt: skip
            a.problem = problem
            return
        a.problem = None
        self._outbox.extend(self.mapper.state(self.now, a.name, s))
        self._stamps.append(sent.timestamp())

    def _done(self, a: _Agv, s: State) -> int:
        """The index of the last step AGV ``a`` has done, from its state (-1: none yet)."""
        if a.sender is None or s.order_id != a.sender.track.order_id or not s.last_node_id:
            return -1
        done = s.last_node_sequence_id // 2
        running = {x.action_id for x in s.action_states if x.action_status not in DONE_STATES}
        for step in self.master.base[a.index]:
            visit = step.index == done and step.dwell is not None
            if visit and any(act.action_id in running for act in self._actions(a, step)):
                return done - 1  # arrived, the visit goes on
        return done

    def _rejoin(self, a: _Agv, s: State, x: float, y: float) -> None:
        """A state from an AGV the control has as absent: go on, or begin afresh."""
        keep = a.sender is not None and s.order_id == a.sender.track.order_id and not a.hibernated
        if not keep and s.node_states:  # it still runs an order of ours from before
            if not a.cancelling:
                a.cancelling = True
                self._instant(a.name, "cancelOrder")
            return
        a.cancelling, a.hibernated = False, False
        problem = self.master.rejoin(a.index, x, y, keep)
        if problem is not None:
            if problem != a.problem:
                log.warning("%s cannot be planned: %s", a.name, problem)
            a.problem = problem
            return
        if not keep:
            a.sender, a.stitch, a.sent_horizon = None, None, ()
            if a.orders:
                self.figures.reinitialised += 1
                log.info("%s re-initialised in zone %s", a.name,
                         self._zone(int(self.master.zone[a.index])))  # fmt: skip
        a.lost, a.problem = False, None
        if a.paused:
            self._instant(a.name, "startPause")

    def take_over(self, takeover: Takeover) -> None:
        """Go on from an earlier run of the master on this history
        (:mod:`~agvtwin.adapters.vda5050.restart`): until heard, each AGV holds the zones it
        held (closed to the others), its missions wait for it, an operator's pause stays,
        and the distance it covered goes on from what the history says."""
        self.takeover = takeover
        for name, zones in takeover.held.items():
            if name in self.agvs:
                self._hold(self.agvs[name], zones, exact=False)
        for m, (name, t) in takeover.finished.items():
            self._carried[m] = (name, t)
        for name, missions in takeover.carried.items():
            self._carried.update({m: (name, None) for m in missions})
        for name in takeover.paused & set(self.agvs):
            self.agvs[name].paused = True
        for name, e in takeover.last.items():
            self.mapper.go_on(name, e.x, e.y, e.odometer_m)

    def _take_over(self, a: _Agv, s: State, x: float, y: float) -> bool:
        """A state from an AGV not heard since the master started again on its history
        (:mod:`~agvtwin.adapters.vda5050.restart`): False while it drives the base of an
        earlier run's order (the zones of that base stay closed to the others); then its
        missions are settled (delivered, carried on, or given again) and it goes on to be
        re-initialised (True; its order's horizon is cancelled)."""
        takeover, master, i = self.takeover, self.master, a.index
        if takeover is None:
            return True
        settled = takeover.settle(a.name, s)
        if settled is None:
            self._hold(a, takeover.zones_of(s))
            master.seen_at(i, x, y)
            return False
        had = takeover.carried.get(a.name, [])
        carried = [] if settled.carried is None else [settled.carried]
        for m in (*settled.delivered, *carried):
            if not master.control.take_out(m) and m not in had:
                log.error("%s reports mission %d done, which was given again already", a.name,
                          m)  # fmt: skip
        for m in settled.delivered:
            master.control.delivered(i, m)
        if settled.carried is not None:
            master.control.carry_on(i, settled.carried)
        for m in settled.again:
            master.control.give_again(i, m)
        if s.battery_state.charging:  # the charging errand was the earlier master's
            self._instant(a.name, "stopCharging")
        if had or settled.delivered:
            log.info("%s taken over: delivered %s, carries %s, given again %s", a.name,
                     list(settled.delivered), settled.carried, list(settled.again))  # fmt: skip
        self._notices()
        return True

    def _hold(self, a: _Agv, zones: Sequence[Zone], exact: bool = True) -> None:
        """Absent AGV ``a`` holds these zones too (an earlier master released them to it;
        not ``exact``: the history's count of them, which may reach beyond)."""
        cols, to_vertex = self.master.cols, self.master.lattice.vertex_of_zone
        vertices = [int(to_vertex[r * cols + c]) for r, c in zones]
        taken = self.master.hold_zones(a.index, [v for v in vertices if v >= 0])
        if taken and exact:
            log.warning("%s may still drive into %s, which another AGV holds", a.name,
                        ", ".join(str(self._zone(v)) for v in taken))  # fmt: skip

    def _give_up(self, a: _Agv, why: str) -> None:
        """No more orders for AGV ``a`` (it rejected :data:`REJECTIONS_IN_A_ROW` in a row)
        until it reconnects or sends a new factsheet: a fault in the twin, and its mission,
        if not picked up yet, goes to another vehicle (one it carries stays with it)."""
        a.refusing = why
        self.figures.given_up += 1
        log.error("%s rejected %d orders in a row, the last with %s: no more orders to it "
                  "until it reconnects or sends a new factsheet", a.name, a.rejected_in_row,
                  why)  # fmt: skip
        self._outbox.append(FaultRaised(self.now, a.name, f"rejects its orders: {why}"))

    def _restart(self, a: _Agv) -> None:
        a.lost = True
        a.sender = None
        self.master.lost(a.index)

    # what is sent ---------------------------------------------------------------------------------

    def _orders(self, changed: Sequence[int]) -> None:
        """Send an order or update to each AGV whose plan changed (one in flight at a time)."""
        self._due.update(changed)
        for i in sorted(self._due):
            a = self.agvs[self._names[i]]
            if a.lost or a.headers is None:
                continue
            if a.sender is not None and not a.sender.acknowledged:
                a.sender.tick(self.now)
                continue
            self._due.discard(i)
            self._send(a)

    def _send(self, a: _Agv) -> None:
        master, i = self.master, a.index
        base = list(master.base[i])
        horizon = master.horizon(i)
        if a.sender is None or a.stitch is None:
            assert a.headers is not None and a.manufacturer is not None
            a.orders += 1
            order_id = new_order_id(a.name, self.run, a.orders)
            a.order_ids.add(order_id)
            start = Step(0, int(master.zone[i]))  # where it stands, before its base
            track = OrderTrack(order_id, self._zone(start.vertex))
            a.sender = OrderSender(
                self.publisher or _NOWHERE, self._topic(a, "order"), a.headers, track,
                self.map_id, self._centre, a.max_nodes, encode=partial(self._encode, a),
            )  # fmt: skip
            a.stitch, new = start, base
            deviation = master.size / math.sqrt(2)
        else:
            new = [s for s in base if s.index > a.stitch.index]
            if not new and tuple(horizon) == a.sent_horizon:
                return
            deviation = None
        steps = [a.stitch, *new, *horizon]
        if a.max_nodes is not None and len(new) + 1 > a.max_nodes:
            new = new[: a.max_nodes - 1]  # the rest of the base next time
            steps = [a.stitch, *new]
            self._due.add(i)
        a.sender.send([self._zone(s.vertex) for s in steps], len(new), self.now,
                      [self._actions(a, s) for s in steps], deviation)  # fmt: skip
        self.figures.orders_sent += 1
        if new:
            a.stitch = new[-1]
        a.sent_horizon = tuple(horizon)

    def _actions(self, a: _Agv, step: Step) -> list[Action]:
        kind = step.action
        if kind is None or a.sender is None:
            return []
        assert step.dwell is not None
        order = a.sender.track.order_id
        if kind == "charge":
            return [Action(action_type="startCharging", action_id=action_id(order, step.index,
                           kind, None), blocking_type="HARD")]  # fmt: skip
        mission = self.master.control.by_id[step.dwell.mission]
        station = mission.destination if kind == "drop" else mission.origin
        values: dict[str, Value] = {**self._stations.get(station, {}),
                                    "duration": step.dwell.seconds}  # fmt: skip
        sheet = self._factsheets.get(a.name)
        listed = sheet.protocol_features.agv_actions if sheet is not None else None
        spec = next((x for x in listed or [] if x.action_type == kind), None)
        if spec is not None and spec.action_parameters is not None:  # what it says it takes
            keys = {p.key for p in spec.action_parameters}
            values = {k: v for k, v in values.items() if k in keys}
        return [Action(action_type=kind, action_id=action_id(order, step.index, kind, mission.id),
                       blocking_type="HARD",
                       action_parameters=[ActionParameter(key=k, value=v)
                                          for k, v in values.items()])]  # fmt: skip

    def _instant(self, agv: str, kind: str, parameters: Mapping[str, Value] | None = None) -> None:
        a = self._agv(agv)
        if a.headers is None or a.manufacturer is None:
            return  # never heard: nothing to tell it yet
        a.instant_ids += 1
        given = [ActionParameter(key=k, value=v) for k, v in (parameters or {}).items()]
        message = InstantActions(**a.headers.next("instantActions"), actions=[Action(
            action_type=kind, action_id=f"{a.serial}-{kind}-{self.run}-{a.instant_ids}",
            blocking_type="NONE",
            action_parameters=given or None,
        )])  # fmt: skip
        payload = bridge.instant_actions_out(message).encode() if self._third(a) else (
            message.encode())  # fmt: skip
        (self.publisher or _NOWHERE).publish(self._topic(a, "instantActions"), payload,
                                             "instantActions")  # fmt: skip

    def _clear_instant_actions(self, a: _Agv, s: v3_state.State) -> None:
        """Have a 3.0 vehicle forget its finished instant actions once a few are kept (it
        keeps them all until ``clearInstantActions``, which the specification recommends the
        fleet control sends as soon as it practically can: 3.0 section 7.8), at most every
        10 s."""
        done = sum(x.action_status in DONE_STATES for x in s.instant_action_states)
        limit = CLEAR_AFTER if a.instant_limit is None else min(CLEAR_AFTER, a.instant_limit // 2)
        if done >= max(1, limit) and self.now - a.cleared_at >= 10.0:
            a.cleared_at = self.now
            self._instant(a.name, "clearInstantActions")

    def _ask_factsheet(self, a: _Agv) -> None:
        """Ask a vehicle heard without a factsheet for one, once (it may publish its factsheet
        only when asked: 2.1 and 3.0 section 6.10), so that its limits, actions and zones
        are known."""
        if a.name in self._factsheets or a.factsheet_asked or a.headers is None:
            return
        a.factsheet_asked = True
        self._instant(a.name, "factsheetRequest")

    def _third(self, a: _Agv) -> bool:
        """Whether AGV ``a`` speaks VDA 5050 3.0."""
        return a.version == v3.VERSION

    def _topic(self, a: _Agv, name: str) -> str:
        """The topic of AGV ``a``'s messages ``name``, in the major version it speaks."""
        assert a.manufacturer is not None
        return topic(self.interface, topic_major(a.version), a.manufacturer, a.serial, name)

    def _encode(self, a: _Agv, order: Order) -> bytes:
        """An order on the wire, in AGV ``a``'s version."""
        return bridge.order_out(order).encode() if self._third(a) else order.encode()

    # zones (VDA 5050 3.0) ---------------------------------------------------------------------

    def _refresh_zones(self) -> None:
        """A new zone set for the 3.0 vehicles that take zones when the zones to be BLOCKED
        change: those the twin closed, but not one a vehicle holds (it stands in it, or its
        released base runs through it: a vehicle may not enter a BLOCKED zone nor stay in
        one, 6.4, and a base cannot be taken back), which is BLOCKED once let go of."""
        if not any(a.zones for a in self.agvs.values()):
            return
        master = self.master
        held: set[Zone] = set()
        for zones in master.held:
            held.update(self._zone(v) for v in zones)
        blocked = frozenset(self._closed - held)
        if blocked != self._blocked:
            self._blocked = blocked
            self._zone_sets += 1
        for a in self.agvs.values():
            self._send_zones(a)

    def _send_zones(self, a: _Agv) -> None:
        """Give a 3.0 vehicle that takes zones the floor's current zone set (a set never
        changes: a change of the BLOCKED zones makes a new one, :meth:`_refresh_zones`); it
        is enabled once the vehicle reports it stored (:meth:`_zone_requests`)."""
        if not a.zones or a.headers is None or a.manufacturer is None:
            return
        set_id = f"{self.map_id}-{self.run}-{self._zone_sets}"
        if a.zone_set == set_id:
            return
        master = self.master
        free = [(int(z) // master.cols, int(z) % master.cols)
                for z in master.lattice.zone_of_vertex.tolist()]  # fmt: skip
        zones = zone_set(master.geometry, free, set(self._blocked), self.map_id, set_id)
        if a.zone_limit is not None and len(zones.zones) > a.zone_limit:
            log.warning("%s takes at most %d zones per set, the floor has %d: it gets orders "
                        "alone, without zones", a.name, a.zone_limit, len(zones.zones))  # fmt: skip
            a.zones = False
            return
        message = ZoneSetMessage(**a.headers.next("zoneSet"), zone_set=zones)
        (self.publisher or _NOWHERE).publish(self._topic(a, "zoneSet"), message.encode(),
                                             "zoneSet")  # fmt: skip
        a.zone_set, a.zone_set_sent_at, a.enable_sent_at = set_id, self.now, None
        self.figures.zone_sets += 1

    def _zone_sets_heard(self, a: _Agv, s: v3_state.State) -> None:
        """Enable the zone set sent once the vehicle's state lists it (the set and the
        enabling travel on two topics, whose order MQTT does not keep), or a second after
        sending if its states list no zone sets (``zoneSets`` is optional); send it again if
        it is not listed 5 s on, and the enabling if the set is still not ENABLED then."""
        if not a.zones or a.zone_set is None:
            return
        now, listed = self.now, {z.zone_set_id: z.zone_set_status for z in s.zone_sets or []}
        status = listed.get(a.zone_set)
        if status == "ENABLED":
            return
        if a.enable_sent_at is None:
            if status is not None or (s.zone_sets is None and now - a.zone_set_sent_at >= 1.0):
                a.enable_sent_at = now
                self._instant(a.name, "enableZoneSet", {"zoneSetId": a.zone_set})
            elif s.zone_sets is not None and now - a.zone_set_sent_at > 5.0:
                a.zone_set = None  # lost on the way: the same set again
                self._send_zones(a)
        elif status is not None and now - a.enable_sent_at > 5.0:
            a.enable_sent_at = None  # the enabling was lost: again with the next state

    def _zone_requests(self, a: _Agv, s: v3_state.State) -> None:
        """Take in a 3.0 vehicle's zone requests (its state's) and answer them."""
        self._send_zones(a)  # the first, once the vehicle is heard
        self._zone_sets_heard(a, s)
        a.requests = list(s.zone_requests or [])
        live = {r.request_id for r in a.requests}
        a.answers = {k: v for k, v in a.answers.items() if k in live}
        self._answer_zones(a)

    def _answer_zones(self, a: _Agv) -> None:
        """Answer a 3.0 vehicle's open zone requests (after each of its states and each step,
        so that a zone that comes free is granted at once): GRANTED when the zone reservations
        give it the zone and no other vehicle holds it (a vehicle holds a zone from its grant
        until its request is gone from its state), else QUEUED; REJECTED for a zone or zone
        set the master did not send. A grant stands for its request (a grant is withdrawn only
        by REVOKED, 6.4.3, which the master never sends), and goes again after a second
        unheard."""
        master, now = self.master, self.now
        prefix = f"{self.map_id}-"  # the zone sets of this master and its earlier runs
        out: list[Response] = []
        for r in a.requests:
            if r.request_status != "REQUESTED":
                continue
            said, at = a.answers.get(r.request_id, ("", -math.inf))
            grant: GrantType
            if said == "GRANTED":
                grant = "GRANTED"
            else:
                v = self._vertex_of(r.zone_id)
                if r.request_type != "ACCESS" or not r.zone_set_id.startswith(prefix) or v < 0:
                    grant = "REJECTED"
                elif master.control.reservations.holds(a.index, v) and not any(
                    r.zone_id in b.inside for b in self.agvs.values() if b is not a
                ):
                    grant = "GRANTED"
                else:
                    grant = "QUEUED"
            if said == grant and (grant != "GRANTED" or now - at < 1.0):
                continue
            counter = {"GRANTED": "zone_grants", "QUEUED": "zone_queued",
                       "REJECTED": "zone_rejected"}[grant]  # fmt: skip
            setattr(self.figures, counter, getattr(self.figures, counter) + 1)
            a.answers[r.request_id] = (grant, now)
            out.append(Response(request_id=r.request_id, grant_type=grant))
        a.inside = {r.zone_id for r in a.requests if r.request_status != "REQUESTED"
                    or a.answers.get(r.request_id, ("",))[0] == "GRANTED"}  # fmt: skip
        if out and a.headers is not None:
            message = Responses(**a.headers.next("responses"), responses=out)
            (self.publisher or _NOWHERE).publish(self._topic(a, "responses"), message.encode(),
                                                 "responses")  # fmt: skip

    def _vertex_of(self, zone_id: str) -> int:
        """The vertex of the floor zone a zone id names (-1: none of the floor's free zones)."""
        master = self.master
        zone = zone_of_id(zone_id)
        rows = master.lattice.vertex_of_zone.size // master.cols
        if zone is None or zone[0] >= rows or zone[1] >= master.cols:
            return -1
        return int(master.lattice.vertex_of_zone[zone[0] * master.cols + zone[1]])

    def _notices(self) -> None:
        master = self.master
        for n in master.control.notices:
            event = notice_event(n, self._names[n.agv], self._carried)
            if event is not None:
                self._outbox.append(event)
        master.control.notices.clear()

    def _paths(self) -> None:
        """A :class:`PathPlanned` for each AGV whose way changed."""
        master, cols, t = self.master, self.master.cols, self.now
        for i, way in enumerate(master.control.ways()):
            a = self.agvs[self._names[i]]
            if way is a.way:
                continue  # the same way as last time (the control keeps it while unchanged)
            a.way = way
            zones = master.lattice.zone_of_vertex[np.array(way)]
            path = tuple((int(z) // cols, int(z) % cols) for z in zones)
            if path != a.path and a.name in self.mapper.seen:  # the twin knows it: a state
                a.path = path
                self._outbox.append(PathPlanned(t, a.name, path))

    # helpers -------------------------------------------------------------------------------------

    def _agv(self, name: str) -> _Agv:
        if name not in self.agvs:
            raise ParameterError(f"unknown AGV {name!r}; the fleet is {', '.join(self._names)}")
        return self.agvs[name]

    def _zone(self, v: int) -> Zone:
        a, b = divmod(int(self.master.lattice.zone_of_vertex[v]), self.master.cols)
        return (a, b)

    def _centre(self, zone: Zone) -> tuple[float, float]:
        x, y = self.master.geometry.centres(zone[0], zone[1])
        return float(x), float(y)


def _says_2_0(payload: bytes) -> bool:
    """Whether a message's header says version 2.0 (its state and factsheet are read as 2.0
    says: e.g. an action may be PAUSED, which 2.1 has not)."""
    try:
        message = json.loads(payload)
    except (json.JSONDecodeError, UnicodeDecodeError):
        return False  # refused when decoded
    return isinstance(message, dict) and str(message.get("version", "")).startswith("2.0")


def _why(exc: Exception) -> str:
    """One line on what is wrong with a message (pydantic's first error, and how many)."""
    if not isinstance(exc, ValidationError):
        return str(exc).splitlines()[0]
    errors = exc.errors()
    first = errors[0]
    where = ".".join(str(p) for p in first["loc"]) or "the message"
    more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
    return f"{where}: {first['msg']}{more}"


def _unable(f: Factsheet, kind: str, given: Mapping[str, Value]) -> str | None:
    """Why a vehicle with factsheet ``f`` cannot do action ``kind`` on a node with the
    parameters ``given`` (None: it can, or its factsheet lists no actions to go by). A
    parameter is required unless the factsheet says ``isOptional``; the master gives
    ``duration`` itself."""
    listed = f.protocol_features.agv_actions
    if not listed:
        return None
    spec = next((x for x in listed if x.action_type == kind), None)
    if spec is None or "NODE" not in spec.action_scopes:
        return f"its factsheet lists no {kind!r} action on nodes"
    for p in spec.action_parameters or []:
        if p.is_optional is not True and p.key not in given and p.key != "duration":
            return f"its {kind} requires the parameter {p.key!r}, which is not given"
    return None


def _radius(f: Factsheet) -> float:
    """An AGV's footprint radius: its envelope's farthest point, else half its diagonal."""
    points = [p for e in f.agv_geometry.envelopes2d or [] for p in e.polygon_points]
    if points:
        return max(math.hypot(p.x, p.y) for p in points)
    phys = f.physical_parameters
    return math.hypot(phys.width, phys.length) / 2


class _Nowhere:
    def publish(self, topic: str, payload: bytes, name: str) -> None:
        log.debug("not connected: %s dropped", topic)


_NOWHERE = _Nowhere()
