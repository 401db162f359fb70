"""A simulated VDA 5050 vehicle: it takes orders and instant actions as the specification says,
drives the released part of its order on the AGV physics' limits, and reports its state.

No MQTT here (:mod:`agvtwin.adapters.vda5050.agv_sim` connects vehicles to a broker): a
:class:`Vehicle` is told what arrived and asked what to send, so that its rules can be tested
alone. It accepts an order as Figure 8 of the specification draws it (new order, update,
stitching at the last base node, deprecated and repeated updates) and rejects the rest with
the errors section 6.6.4 names (``validationError``, ``orderError``, ``orderUpdateError``).
It drives straight from node to node, slowing down to stop where its path turns or its base
ends, and turns on the spot (a differential drive); it passes through nodes on a straight line
without stopping. It charges only on a charger.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from itertools import pairwise
from typing import Literal

from agvtwin.adapters.vda5050.common import parse_timestamp
from agvtwin.adapters.vda5050.v2_1.factsheet import (
    ActionParameterSpec,
    AgvAction,
    AgvGeometry,
    Envelope2d,
    Factsheet,
    LoadSpecification,
    MaxArrayLens,
    MaxStringLens,
    PhysicalParameters,
    Point,
    ProtocolFeatures,
    ProtocolLimits,
    Timing,
    TypeSpecification,
)
from agvtwin.adapters.vda5050.v2_1.instant_actions import InstantActions
from agvtwin.adapters.vda5050.v2_1.order import Action, Edge, Node, Order
from agvtwin.adapters.vda5050.v2_1.state import (
    ActionState,
    BatteryState,
    EdgeState,
    Error,
    NodeState,
    Reference,
    SafetyState,
    State,
)
from agvtwin.adapters.vda5050.v2_1.visualization import AgvPosition, Velocity, Visualization
from agvtwin.maneuver.trajectory import wrap as wrap_array
from agvtwin.physical.model import AgvParams

ARRIVED = 0.005
"""Metres from a node at which the vehicle has traversed it (when its order gives no
deviation range)."""
CREEP = 0.05
"""m/s it still drives at just before a node it stops on (a step never passes the node)."""
ALIGNED = 0.01
"""Radians of heading error under which the vehicle drives instead of turning."""
MAX_NODES = 50
"""The most nodes an order may hold (the factsheet says so to the master)."""


def wrap(angle: float) -> float:
    """An angle in [-pi, pi)."""
    return float(wrap_array(angle))


ORDER_WARNINGS = ("validationError", "orderError", "orderUpdateError")
"""The warnings an accepted order ends (section 6.6.4)."""
INSTANT = ("startPause", "stopPause", "cancelOrder", "startCharging", "stopCharging",
           "initPosition", "stateRequest", "factsheetRequest", "clearInstantActions")  # fmt: skip
CELL = 1.0
"""Metres per cell of the index that finds the zones a point lies in."""
NODE = ("pick", "drop", "startCharging", "stopCharging")
"""Actions it does on nodes: load handling takes the action's ``duration`` parameter in
seconds (0 without one); it drives on when they are done (blocking HARD)."""


@dataclass
class Vehicle:
    """One simulated AGV.

    Args:
        serial: its serial number; ``manufacturer`` and ``version`` go into every header.
        x, y, theta: its pose on map ``map_id`` (metres, radians).
        params: its physics.
        charge: its state of charge (0 to 1).
        chargers: where it can charge (map coordinates).
    """

    serial: str
    x: float
    y: float
    theta: float
    map_id: str
    params: AgvParams = field(default_factory=AgvParams)
    charge: float = 1.0
    chargers: Sequence[tuple[float, float]] = ()
    manufacturer: str = "agvtwin"
    max_nodes: int = MAX_NODES
    """The most nodes an order may hold (its factsheet says so)."""
    v: float = 0.0
    omega: float = 0.0
    odometer: float = 0.0
    order_id: str = ""
    order_update_id: int = 0
    last_node_id: str = ""
    last_node_sequence_id: int = 0
    nodes: list[Node] = field(default_factory=list)
    """The order's nodes not yet traversed (base and horizon)."""
    edges: list[Edge] = field(default_factory=list)
    """The order's edges not yet left."""
    actions: dict[str, ActionState] = field(default_factory=dict)
    errors: list[Error] = field(default_factory=list)
    paused: bool = False
    charging: bool = False
    busy_until: float = 0.0
    """Seconds of load handling left."""
    handling: list[str] = field(default_factory=list)
    """The node actions running now (ids)."""
    cancelling: str | None = None
    """The ``cancelOrder`` running until it stands on the next node (its id)."""
    face: float | None = None
    """The heading the node it stands on asks for (its ``theta``), until it has turned."""
    zone_types: tuple[str, ...] = ()
    """The zone types it understands (VDA 5050 3.0: RELEASE, BLOCKED; none in 2.x)."""
    zone_sets: dict[str, list[ZoneShape]] = field(default_factory=dict)
    """The zone sets it has (VDA 5050 3.0): id -> zones; one is enabled at a time."""
    enabled: str | None = None
    requests: dict[str, str] = field(default_factory=dict)
    """Its RELEASE zone requests: zone id -> REQUESTED or GRANTED (it enters when granted)."""
    instant_ids: set[str] = field(default_factory=set)
    """The ids of the instant actions among its actions (3.0 reports them apart)."""
    _grid: dict[tuple[int, int], list[ZoneShape]] = field(default_factory=dict, repr=False)
    """The enabled set's zones by the cells of :data:`CELL` metres their bounds touch."""

    # what arrives ---------------------------------------------------------------------------

    def receive_order(self, order: Order) -> None:
        """Take an order or an update, or reject it (Figure 8 of the specification)."""
        malformed = _malformed(order)
        if malformed is not None:
            self._reject("validationError", malformed, order)
            return
        problem = self._unusable(order)
        if problem is not None:
            self._reject("orderError", problem, order)
            return
        if order.order_id != self.order_id:  # a new order
            if self._busy():
                self._reject("orderUpdateError",
                             "a new order while the current one still runs: cancel it first",
                             order)  # fmt: skip
                return
            first = order.nodes[0]
            if not self._near(first):
                self._reject("orderError", f"the order begins at {first.node_id}, too far from "
                             "where the vehicle stands", order)  # fmt: skip
                return
            self._take(order, stitch_at=None)
            return
        if order.order_update_id < self.order_update_id:
            self._reject("orderUpdateError", f"update {order.order_update_id} is older than "
                         f"{self.order_update_id}", order)  # fmt: skip
            return
        if order.order_update_id == self.order_update_id:
            return  # sent again: ignored
        first = order.nodes[0]
        base_end = self._base_end()
        if base_end is not None:  # still running: stitch at the last base node
            if (first.node_id, first.sequence_id) != base_end:
                self._reject("orderUpdateError", f"the update begins at {first.node_id} "
                             f"#{first.sequence_id}, not at the last base node {base_end[0]} "
                             f"#{base_end[1]}", order)  # fmt: skip
                return
        elif (first.node_id, first.sequence_id) != (self.last_node_id, self.last_node_sequence_id):
            self._reject("orderUpdateError", f"the update begins at {first.node_id}, not at the "
                         f"last node traversed {self.last_node_id}", order)  # fmt: skip
            return
        self._take(order, stitch_at=first.sequence_id)

    def instant(self, message: InstantActions) -> set[str]:
        """Carry out instant actions; returns what to send at once (``state``,
        ``factsheet``)."""
        send = {"state"}
        for a in message.actions:
            status, error = "FINISHED", None
            if a.action_type == "startPause":
                self.paused = True
            elif a.action_type == "stopPause":
                self.paused = False
            elif a.action_type == "cancelOrder":
                if not self.nodes and not self.edges:
                    status, error = "FAILED", ("noOrderToCancel", "the vehicle has no order")
                else:
                    status = self._cancel(a.action_id)
            elif a.action_type == "startCharging":
                if self.v > 0.01 or not self._on_charger():
                    status, error = "FAILED", ("chargingError", "not standing on a charger")
                else:
                    self.charging = True
            elif a.action_type == "stopCharging":
                self.charging = False
            elif a.action_type == "initPosition":
                status, error = self._init_position(a)
            elif a.action_type == "factsheetRequest":
                send.add("factsheet")
            elif a.action_type == "clearInstantActions":  # 3.0's: 2.x has no list to clear
                done = [k for k in self.instant_ids if k in self.actions
                        and self.actions[k].action_status in ("FINISHED", "FAILED")]  # fmt: skip
                for k in done:
                    del self.actions[k]
                    self.instant_ids.discard(k)
            elif a.action_type == "enableZoneSet" and self.zone_types:
                wanted = {p.key: p.value for p in a.action_parameters or []}.get("zoneSetId")
                if not self.enable_zone_set(str(wanted)):
                    status, error = "FAILED", ("zoneSetError", f"no zone set {wanted!r} stored")
            elif a.action_type != "stateRequest":
                status, error = "FAILED", ("unsupportedAction",
                                           f"the vehicle cannot do {a.action_type!r}")  # fmt: skip
            self.instant_ids.add(a.action_id)
            self.actions[a.action_id] = ActionState(action_id=a.action_id,
                                                    action_type=a.action_type,
                                                    action_status=status)  # fmt: skip
            if error is not None:
                ref = Reference(reference_key="actionId", reference_value=a.action_id)
                self.errors.append(Error(error_type=error[0], error_level="WARNING",
                                         error_description=error[1],
                                         error_references=[ref]))  # fmt: skip
        return send

    # driving --------------------------------------------------------------------------------

    def step(self, dt: float) -> bool:
        """Drive for ``dt`` seconds; True when something a state reports changed (a node
        traversed, a stop, a start)."""
        p = self.params
        was_driving = self.v > 0.01
        target = self._target()
        if self.charging:
            self.charge = min(1.0, self.charge + p.charging_w * dt / 3600.0 / p.battery_wh)
        used = p.idle_w * dt / 3600.0
        handled = self._handle(dt)
        held = target is not None and self.enabled is not None and not self._may_enter(*target)
        stopped = target is None or held or self.paused or self.charging or self.charge <= 0
        if stopped or self.handling:
            self.v = max(0.0, self.v - p.brake_deceleration * dt)
            self.omega = 0.0
            if target is None and self.face is not None and self.v < 0.05 and not self.paused:
                error = wrap(self.face - self.theta)  # turn to the node's theta
                turn = math.copysign(min(abs(error), p.turn_rate * dt), error)
                self.theta = wrap(self.theta + turn)
                self.omega = turn / dt
                if abs(error - turn) < 1e-6:
                    self.face, self.omega = None, 0.0
        else:
            assert target is not None  # not stopped
            tx, ty = target
            heading = math.atan2(ty - self.y, tx - self.x)
            error = wrap(heading - self.theta)
            if abs(error) > ALIGNED and self.v < 0.05:  # turn on the spot
                self.v = 0.0
                turn = math.copysign(min(abs(error), p.turn_rate * dt), error)
                self.theta = wrap(self.theta + turn)
                self.omega = turn / dt
            else:
                self.theta = wrap(self.theta + error)
                self.omega = 0.0
                room = self._stop_distance()
                braking = math.sqrt(max(0.0, 2 * p.brake_deceleration * 0.8 * room))
                limit = self.edges[0].max_speed if self.edges else None  # the edge it is on
                top = min(p.max_speed, limit) if limit else p.max_speed
                allowed = min(top, max(braking, CREEP))  # the step ends on the node
                if self.v < allowed:
                    self.v = min(allowed, self.v + p.acceleration * dt)
                else:
                    self.v = max(allowed, self.v - p.brake_deceleration * dt)
        step = min(self.v * dt, math.hypot(*self._to_next()) if target is not None else 0.0)
        if step > 0:
            self.x += step * math.cos(self.theta)
            self.y += step * math.sin(self.theta)
            self.odometer += step
            used += p.wh_per_m * step
        self.charge = max(0.0, self.charge - used / p.battery_wh)
        event = self._traverse()
        if self.cancelling is not None and not self.nodes and self.v <= 0.01:
            self.actions[self.cancelling].action_status = "FINISHED"  # it stands: cancelled
            self.cancelling, event = None, True
        return event or handled or (self.v > 0.01) != was_driving

    # what is sent ---------------------------------------------------------------------------

    def state(self, header: dict[str, object]) -> State:
        """The state message."""
        return State(
            **header, order_id=self.order_id, order_update_id=self.order_update_id,
            last_node_id=self.last_node_id, last_node_sequence_id=self.last_node_sequence_id,
            driving=self.v > 0.01 or self.omega != 0.0, paused=self.paused,
            operating_mode="AUTOMATIC",
            node_states=[NodeState(node_id=n.node_id, sequence_id=n.sequence_id,
                                   released=n.released) for n in self.nodes],
            edge_states=[EdgeState(edge_id=e.edge_id, sequence_id=e.sequence_id,
                                   released=e.released) for e in self.edges],
            agv_position=self._position(), velocity=Velocity(vx=self.v, vy=0.0, omega=self.omega),
            action_states=list(self.actions.values()),
            battery_state=BatteryState(battery_charge=round(100 * self.charge, 2),
                                       charging=self.charging),
            errors=list(self.errors),
            safety_state=SafetyState(e_stop="NONE", field_violation=False),
        )  # fmt: skip

    def visualization(self, header: dict[str, object]) -> Visualization:
        """The visualization message."""
        return Visualization(**header, agv_position=self._position(),
                             velocity=Velocity(vx=self.v, vy=0.0, omega=self.omega))  # fmt: skip

    def factsheet(self, header: dict[str, object]) -> Factsheet:
        """The factsheet: its physics, and the limits it keeps."""
        p, r = self.params, self.params.footprint_radius
        return Factsheet(
            **header,
            type_specification=TypeSpecification(
                series_name="agvtwin simulated AGV", agv_kinematic="DIFF", agv_class="CARRIER",
                max_load_mass=100.0, localization_types=["NATURAL"],
                navigation_types=["AUTONOMOUS"]),
            physical_parameters=PhysicalParameters(
                speed_min=0.0, speed_max=p.max_speed, acceleration_max=p.acceleration,
                deceleration_max=p.brake_deceleration, height_min=0.3, height_max=0.3,
                width=2 * r, length=2 * r),
            protocol_limits=ProtocolLimits(
                max_string_lens=MaxStringLens(id_len=64, msg_len=1_000_000),
                max_array_lens=MaxArrayLens(order_nodes=self.max_nodes,
                                            order_edges=self.max_nodes - 1),
                timing=Timing(min_order_interval=0.1, min_state_interval=0.1,
                              default_state_interval=1.0, visualization_interval=0.1)),
            protocol_features=ProtocolFeatures(
                optional_parameters=[],
                agv_actions=[AgvAction(action_type=a, action_scopes=_scopes(a))
                             for a in dict.fromkeys(INSTANT + NODE)]
                + ([AgvAction(action_type="enableZoneSet", action_scopes=["INSTANT"],
                              action_parameters=[ActionParameterSpec(
                                  key="zoneSetId", value_data_type="STRING")])]
                   if self.zone_types else [])),
            agv_geometry=AgvGeometry(envelopes2d=[Envelope2d(set="default", polygon_points=[
                Point(x=r * math.cos(k * math.pi / 4), y=r * math.sin(k * math.pi / 4))
                for k in range(8)])]),
            load_specification=LoadSpecification(),
        )  # fmt: skip

    # helpers ----------------------------------------------------------------------------------

    def _unusable(self, order: Order) -> str | None:
        if len(order.nodes) > self.max_nodes:
            return f"{len(order.nodes)} nodes: the vehicle takes at most {self.max_nodes}"
        for n in order.nodes:
            if n.node_position is None:
                return f"node {n.node_id} has no position: the vehicle needs one"
            if n.node_position.map_id != self.map_id:
                return (
                    f"node {n.node_id} lies on map {n.node_position.map_id!r}, not {self.map_id!r}"
                )
        for n in order.nodes:
            for a in n.actions:
                if a.action_type not in NODE:
                    return f"the vehicle cannot do the action {a.action_type!r} on a node"
        for e in order.edges:
            if e.actions:
                return f"the vehicle does no actions on edges ({e.actions[0].action_type!r})"
        return None

    def _reject(self, kind: str, why: str, order: Order) -> None:
        self.errors = [e for e in self.errors if e.error_type not in ORDER_WARNINGS]
        self.errors.append(Error(
            error_type=kind, error_level="WARNING", error_description=why,
            error_references=[Reference(reference_key="orderId", reference_value=order.order_id),
                              Reference(reference_key="orderUpdateId",
                                        reference_value=str(order.order_update_id))],
        ))  # fmt: skip

    def _busy(self) -> bool:
        running = any(s.action_status not in ("FINISHED", "FAILED") for s in self.actions.values())
        return bool(self.nodes) or running

    def _cancel(self, action_id: str) -> Literal["RUNNING", "FINISHED"]:
        """Cancel the order (section 6.6.4.1): its actions fail, and it stops on the next
        node if it drives to one (the cancel is RUNNING until it stands), else at once."""
        for s in self.actions.values():
            if s.action_status not in ("FINISHED", "FAILED"):
                s.action_status = "FAILED"
        self.handling, self.busy_until = [], 0.0
        if self.v > 0.01 and self.nodes and self.nodes[0].released:
            self.nodes = [self.nodes[0].model_copy(update={"actions": []})]
            self.edges = [e.model_copy(update={"actions": []}) for e in self.edges[:1]]
            self.cancelling = action_id
            return "RUNNING"
        self.nodes, self.edges = [], []
        return "FINISHED"

    # zones (VDA 5050 3.0, 6.4) -----------------------------------------------------------------

    def store_zone_set(self, zone_set_id: str, zones: list[ZoneShape]) -> str | None:
        """Keep a zone set (disabled until enabled); why not, if it is not kept."""
        if zone_set_id in self.zone_sets:
            return f"zone set {zone_set_id!r} is known already: a changed set needs a new id"
        self.zone_sets[zone_set_id] = zones
        return None

    def enable_zone_set(self, zone_set_id: str) -> bool:
        """Use this zone set from now on (False: it has no such set)."""
        if zone_set_id not in self.zone_sets:
            return False
        self.enabled = zone_set_id
        for old in [k for k in self.zone_sets if k != zone_set_id]:
            del self.zone_sets[old]  # one set per map: the others are of no use to it
        self._grid = {}
        for z in self.zone_sets[zone_set_id]:
            xs, ys = [p[0] for p in z.vertices], [p[1] for p in z.vertices]
            for cx in range(math.floor(min(xs) / CELL), math.floor(max(xs) / CELL) + 1):
                for cy in range(math.floor(min(ys) / CELL), math.floor(max(ys) / CELL) + 1):
                    self._grid.setdefault((cx, cy), []).append(z)
        self.requests = {z: s for z, s in self.requests.items() if self._zone(z) is not None}
        return True

    def zone_requests(self) -> dict[str, str]:
        """Its RELEASE zone requests now: for the zone it stands in and those of the released
        nodes ahead (new ones REQUESTED); those it no longer needs are dropped."""
        wanted: list[str] = []
        for x, y in [(self.x, self.y), *self._released_positions()]:
            for z in self._zones_at(x, y, "RELEASE"):
                if z.zone_id not in wanted:
                    wanted.append(z.zone_id)
        self.requests = {z: self.requests.get(z, "REQUESTED") for z in wanted}
        return dict(self.requests)

    def answer(self, zone_id: str, grant: str) -> None:
        """The master's answer to its request for ``zone_id``."""
        if zone_id in self.requests and grant in ("GRANTED", "REVOKED"):
            self.requests[zone_id] = "GRANTED" if grant == "GRANTED" else "REVOKED"

    def _may_enter(self, x: float, y: float) -> bool:
        """Whether it may drive to (x, y): not into a BLOCKED zone, nor a RELEASE zone whose
        access it has not been granted."""
        if self._zones_at(x, y, "BLOCKED"):
            return False
        return all(self.requests.get(z.zone_id) == "GRANTED"
                   for z in self._zones_at(x, y, "RELEASE"))  # fmt: skip

    def _zone(self, zone_id: str) -> ZoneShape | None:
        return next((z for z in self.zone_sets.get(self.enabled or "", []) if z.zone_id == zone_id),
                    None)  # fmt: skip

    def zones_at(self, x: float, y: float) -> list[ZoneShape]:
        """The zones of its enabled set that (x, y) lies in."""
        near = self._grid.get((math.floor(x / CELL), math.floor(y / CELL)), [])
        return [z for z in near if z.contains(x, y)]

    def _zones_at(self, x: float, y: float, kind: str) -> list[ZoneShape]:
        return [z for z in self.zones_at(x, y) if z.zone_type == kind]

    def _released_positions(self) -> list[tuple[float, float]]:
        out = []
        for n in self.nodes:
            if not n.released or n.node_position is None:
                break
            out.append((n.node_position.x, n.node_position.y))
        return out

    def _near(self, node: Node) -> bool:
        pos = node.node_position
        assert pos is not None  # checked in _unusable
        reach = max(pos.allowed_deviation_xy or 0.0, 0.3)
        return math.hypot(pos.x - self.x, pos.y - self.y) <= reach

    def _base_end(self) -> tuple[str, int] | None:
        base = [n for n in self.nodes if n.released]
        if base:
            return base[-1].node_id, base[-1].sequence_id
        return None

    def _take(self, order: Order, stitch_at: int | None) -> None:
        self.errors = [e for e in self.errors if e.error_type not in ORDER_WARNINGS]
        if stitch_at is None:
            self.order_id, self.nodes, self.edges = order.order_id, [], []
            self.actions = {k: s for k, s in self.actions.items() if s.action_status not in
                            ("FINISHED", "FAILED")}  # fmt: skip
        else:  # the base up to the stitching node stays as first sent; the update adds on
            self.nodes = [n for n in self.nodes if n.sequence_id <= stitch_at]
            self.edges = [e for e in self.edges if e.sequence_id < stitch_at]
        self.order_update_id = order.order_update_id
        new = order.nodes if stitch_at is None else order.nodes[1:]
        self.nodes += new
        self.edges += order.edges
        for n in new:
            for a in n.actions:
                self.actions[a.action_id] = ActionState(action_id=a.action_id,
                                                        action_type=a.action_type,
                                                        action_status="WAITING")  # fmt: skip
        self._traverse()  # the first node is where it stands

    def _target(self) -> tuple[float, float] | None:
        if not self.nodes or not self.nodes[0].released:
            return None
        pos = self.nodes[0].node_position
        assert pos is not None
        return pos.x, pos.y

    def _to_next(self) -> tuple[float, float]:
        t = self._target()
        return (t[0] - self.x, t[1] - self.y) if t is not None else (0.0, 0.0)

    def _stop_distance(self) -> float:
        """Metres to where it must stand: the next node where its path turns, its base ends
        or a zone it may not enter begins (nodes on a straight line are passed at speed)."""
        x, y = self.x, self.y
        dist, heading = 0.0, None
        for n in self.nodes:
            if not n.released:
                break
            pos = n.node_position
            assert pos is not None
            if self.enabled is not None and not self._may_enter(pos.x, pos.y):
                break  # a zone it may not enter (yet): it stands before it
            leg = math.hypot(pos.x - x, pos.y - y)
            if leg > 1e-6:
                h = math.atan2(pos.y - y, pos.x - x)
                if heading is not None and abs(wrap(h - heading)) > 0.05:
                    break
                heading = h
            dist += leg
            x, y = pos.x, pos.y
        return dist

    def _traverse(self) -> bool:
        """Count the nodes it has reached as traversed (with the edges before them)."""
        changed = False
        while self.nodes and self.nodes[0].released:
            n = self.nodes[0]
            pos = n.node_position
            assert pos is not None
            reach = max(pos.allowed_deviation_xy or 0.0, ARRIVED)
            if math.hypot(pos.x - self.x, pos.y - self.y) > reach:
                break
            self.nodes.pop(0)
            self.edges = [e for e in self.edges if e.sequence_id > n.sequence_id]
            self.last_node_id, self.last_node_sequence_id = n.node_id, n.sequence_id
            self.face = pos.theta
            for a in n.actions:
                self._start(a)
            changed = True
            if self.handling:  # it drives on when they are done
                break
        return changed

    def _start(self, a: Action) -> None:
        """Begin a node action on arrival."""
        state = self.actions[a.action_id]
        if a.action_type in ("pick", "drop"):
            values = {p.key: p.value for p in a.action_parameters or []}
            seconds = values.get("duration", 0.0)
            state.action_status = "RUNNING"
            self.handling.append(a.action_id)
            if isinstance(seconds, int | float) and not isinstance(seconds, bool):
                self.busy_until = max(self.busy_until, float(seconds))
        elif a.action_type == "startCharging":
            if self._on_charger():
                self.charging = True
                state.action_status = "FINISHED"
            else:
                state.action_status = "FAILED"
                ref = Reference(reference_key="actionId", reference_value=a.action_id)
                self.errors.append(Error(error_type="chargingError", error_level="WARNING",
                                         error_description="not standing on a charger",
                                         error_references=[ref]))  # fmt: skip
        else:  # stopCharging
            self.charging = False
            state.action_status = "FINISHED"

    def _handle(self, dt: float) -> bool:
        """Load handling goes on; True when it ended now."""
        if not self.handling:
            return False
        self.busy_until -= dt
        if self.busy_until > 1e-9:
            return False
        for action_id in self.handling:
            self.actions[action_id].action_status = "FINISHED"
        self.handling = []
        self.busy_until = 0.0
        self._traverse()  # nodes after it where it stands (a visit next to it)
        return True

    def _on_charger(self) -> bool:
        return any(math.hypot(cx - self.x, cy - self.y) < 0.3 for cx, cy in self.chargers)

    def _init_position(self, a: Action) -> tuple[str, tuple[str, str] | None]:
        values = {p.key: p.value for p in a.action_parameters or []}
        try:
            self.x, self.y = float(values["x"]), float(values["y"])  # type: ignore[arg-type]
            self.theta = float(values.get("theta", self.theta))  # type: ignore[arg-type]
        except (KeyError, TypeError, ValueError):
            return "FAILED", ("validationError", "initPosition needs numbers x and y")
        self.last_node_id = str(values.get("lastNodeId", self.last_node_id))
        return "FINISHED", None

    def _position(self) -> AgvPosition:
        return AgvPosition(x=self.x, y=self.y, theta=wrap(self.theta), map_id=self.map_id,
                           position_initialized=True)  # fmt: skip


@dataclass(frozen=True)
class ZoneShape:
    """A zone of a zone set as the vehicle keeps it: id, type, polygon (map metres)."""

    zone_id: str
    zone_type: str
    vertices: tuple[tuple[float, float], ...]

    def contains(self, x: float, y: float) -> bool:
        """Whether point (x, y) lies inside the polygon (ray casting; on an edge: either)."""
        inside = False
        pts = self.vertices
        for (x1, y1), (x2, y2) in zip(pts, pts[1:] + pts[:1], strict=True):
            if (y1 > y) != (y2 > y) and x < x1 + (y - y1) * (x2 - x1) / (y2 - y1):
                inside = not inside
        return inside


def _scopes(action: str) -> list[Literal["INSTANT", "NODE", "EDGE"]]:
    scopes: list[Literal["INSTANT", "NODE", "EDGE"]] = []
    if action in INSTANT:
        scopes.append("INSTANT")
    if action in NODE:
        scopes.append("NODE")
    return scopes


def _malformed(order: Order) -> str | None:
    """What makes an order malformed (a ``validationError``), if anything: no nodes, edges
    that do not join its nodes one after the other, sequence ids that do not count up by one
    from node to edge to node, or a released part that is not one piece from the start."""
    try:
        parse_timestamp(order.timestamp)
    except ValueError as exc:
        return str(exc)
    nodes, edges = order.nodes, order.edges
    if not nodes:
        return "an order needs at least one node"
    if len(edges) != len(nodes) - 1:
        return f"{len(nodes)} nodes need {len(nodes) - 1} edges, not {len(edges)}"
    first = nodes[0].sequence_id
    for k, n in enumerate(nodes):
        if n.sequence_id != first + 2 * k:
            return f"node {n.node_id} has sequenceId {n.sequence_id}, not {first + 2 * k}"
    for k, e in enumerate(edges):
        if e.sequence_id != first + 2 * k + 1:
            return f"edge {e.edge_id} has sequenceId {e.sequence_id}, not {first + 2 * k + 1}"
        if (e.start_node_id, e.end_node_id) != (nodes[k].node_id, nodes[k + 1].node_id):
            return f"edge {e.edge_id} does not join {nodes[k].node_id} to {nodes[k + 1].node_id}"
    if not nodes[0].released:
        return "the first node of an order must be released"
    flags: list[bool] = [nodes[0].released]
    for e, n in zip(edges, nodes[1:], strict=True):
        flags += [e.released, n.released]
    if any(later and not earlier for earlier, later in pairwise(flags)):
        return "a released node or edge follows one that is not released"
    return None
