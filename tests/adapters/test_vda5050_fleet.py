"""The master control (:class:`Vda5050Fleet` over :class:`MasterControl`) with simulated VDA
5050 vehicles wired to it in process, on a clock the test runs: missions are delivered through
orders, no two AGVs meet, every message sent validates, and lost, refusing, lying and unknown
vehicles are dealt with while the fleet goes on."""

from __future__ import annotations

import json
import math
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field

from agvtwin.adapters.vda5050.agv_sim import (
    ZONE_TYPES,
    fleet_from_scenario,
    hear,
    speak,
)
from agvtwin.adapters.vda5050.fleet import Vda5050Fleet
from agvtwin.adapters.vda5050.orders import Headers, topic, topic_major
from agvtwin.adapters.vda5050.v2_1 import VERSION
from agvtwin.adapters.vda5050.v2_1.connection import Connection
from agvtwin.adapters.vda5050.v2_1.order import Order
from agvtwin.adapters.vda5050.v2_1.state import State
from agvtwin.adapters.vda5050.v3_0 import VERSION as V3
from agvtwin.adapters.vda5050.vehicle import Vehicle
from agvtwin.app import master_control
from agvtwin.sim.scenario import find_scenario, load_scenario, resolve
from agvtwin.twin.events import ConnectionChanged, MissionAssigned, MissionFinished
from tests.adapters.test_vda5050_messages import _valid

DT = 0.05


@dataclass
class Floor:
    """A master and its vehicles, messages passed by hand, time run by the test."""

    fleet: Vda5050Fleet
    vehicles: dict[str, Vehicle]
    t: float = 0.0
    sent: list[tuple[str, bytes]] = field(default_factory=list)
    events: list[object] = field(default_factory=list)
    off: set[str] = field(default_factory=set)
    """Vehicles whose process is 'killed': they neither drive nor hear nor speak."""
    closest: float = math.inf
    headers: dict[str, Headers] = field(default_factory=dict)
    ticks: int = 0
    last_t: float = 0.0
    out_of_order: int = 0
    versions: dict[str, str] = field(default_factory=dict)
    """The protocol version each vehicle announces (2.1.0 unless given)."""
    every: int = 20
    """Ticks between the states a vehicle sends when nothing happens (20: every second)."""
    watch: Callable[[Floor], None] | None = None
    """Called after every tick (a test's check of the floor as it is)."""

    def publish(self, name: str, payload: bytes, kind: str) -> None:
        self.sent.append((name, payload))
        maker, serial = name.split("/")[-3:-1]
        key, v = next((k, v) for k, v in self.vehicles.items()
                      if (v.manufacturer, v.serial) == (maker, serial))  # fmt: skip
        if key in self.off:
            return
        version = self.versions.get(v.serial, VERSION)
        assert name.split("/")[-4] == topic_major(version), f"{kind} on {name} for a {version}"
        for more in hear(v, kind, payload, version):  # raises for what the vehicle refuses
            self.say(v, more)
        if kind != "order":
            self.say(v, "state")

    def say(self, v: Vehicle, kind: str) -> None:
        version = self.versions.get(v.serial, VERSION)
        key = next(k for k, x in self.vehicles.items() if x is v)
        headers = self.headers.setdefault(key, Headers(version, v.manufacturer, v.serial))
        message = speak(v, kind, headers.next(kind), headers.counts.get("state", 0))
        major = topic_major(version)
        self.fleet.receive(topic("uagv", major, v.manufacturer, v.serial, kind), message)

    def run(self, seconds: float) -> None:
        end = self.t + seconds
        while self.t < end - 1e-9:
            self.t += DT
            self.ticks += 1
            on = [v for k, v in self.vehicles.items() if k not in self.off]
            for v in on:
                if v.step(DT) or self.ticks % self.every == 0:
                    self.say(v, "state")
            every = list(self.vehicles.values())
            for k, a in enumerate(every):
                for b in every[k + 1 :]:
                    self.closest = min(self.closest, math.hypot(a.x - b.x, a.y - b.y))
            if self.ticks % 2 == 0:
                self.fleet.advance(self.t)
            else:  # between steps, as the live twin takes states in when they arrive
                self.fleet.take_in()
            for e in self.fleet.poll():
                self.out_of_order += e.t < self.last_t  # the twin would refuse it
                self.last_t = max(self.last_t, e.t)
                self.events.append(e)
            if self.watch is not None:
                self.watch(self)

    def delivered(self, agv: str | None = None) -> list[int]:
        return [e.mission for e in self.events
                if isinstance(e, MissionFinished) and (agv is None or e.agv == agv)]  # fmt: skip


def _floor(
    name: str = "factory-twin",
    vehicles: list[Vehicle] | None = None,
    versions: dict[str, str] | None = None,
    parameters: dict[str, str] | None = None,
    names: list[str] | None = None,
    factsheets: bool = True,
) -> Floor:
    """The scenario's floor and fleet; ``parameters`` go with every station's pick and drop;
    ``names`` (default: serial numbers) are the vehicles' in the twin, each known by its
    manufacturer and serial number from the start (else by the first heard)."""
    path = find_scenario(name)
    spec = load_scenario(path)
    setup, options, _ = resolve(spec, path.parent, duration=3600.0)
    vehicles = vehicles or fleet_from_scenario(path)
    keys = names or [v.serial for v in vehicles]
    floor = Floor(None, dict(zip(keys, vehicles, strict=True)), versions=dict(versions or {}))  # type: ignore[arg-type]
    for v in vehicles:
        if floor.versions.get(v.serial) == V3:
            v.zone_types = ZONE_TYPES
    stations = {s.name: dict(parameters or {}) for s in spec.stations if s.kind != "charger"}
    pairs = [(v.manufacturer, v.serial) for v in vehicles] if names else None
    master = master_control(setup, options, background=False)  # step by step on floor.t
    floor.fleet = Vda5050Fleet(master, keys, spec.name, floor, clock=lambda: floor.t,
                               stations=stations, vehicles=pairs)  # fmt: skip
    for v in vehicles if factsheets else []:
        floor.say(v, "factsheet")
    return floor


def test_missions_are_delivered_through_orders_no_two_agvs_meet_and_every_message_validates():
    floor = _floor()
    floor.run(600.0)
    delivered = floor.delivered()
    assert len(delivered) >= 6 and len(delivered) == len(set(delivered))
    radius = floor.fleet.master.params.footprint_radius
    assert floor.closest >= 2 * radius  # footprints never overlap
    assert floor.fleet.figures.contradicting == 0 and floor.fleet.figures.rejections == 0
    assert floor.out_of_order == 0, "events the twin would refuse: not in time order"
    kinds = Counter(name.rsplit("/", 1)[-1] for name, _ in floor.sent)
    assert kinds["order"] > 50
    actions = Counter()
    for name, payload in floor.sent:
        message = json.loads(payload)
        _valid("2.1.0", name.rsplit("/", 1)[-1], message)
        for node in message.get("nodes", []):
            actions.update(a["actionType"] for a in node["actions"])
    assert actions["pick"] > 0 and actions["drop"] > 0
    # the base is only ever what the AGV holds: a node released once stays so in updates
    orders = [Order.decode(p) for n, p in floor.sent if n.endswith("agv-1/order")]
    released: dict[tuple[str, int], bool] = {}
    for o in orders:
        for node in o.nodes:
            key = (o.order_id, node.sequence_id)
            assert not released.get(key) or node.released, "a released node taken back"
            released[key] = node.released


def test_each_vehicle_is_written_to_in_the_version_it_announces():
    # one vehicle announces 2.0.0 (a strict 2.0 vehicle rejects 2.1 orders), the others 2.1.0
    floor = _floor(versions={"agv-1": "2.0.0"})
    floor.run(400.0)
    seen = Counter()
    for name, payload in floor.sent:
        message = json.loads(payload)
        want = "2.0.0" if name.split("/")[-2] == "agv-1" else "2.1.0"
        assert message["version"] == want, name
        _valid(want, name.rsplit("/", 1)[-1], message)
        seen[want] += 1
    assert seen["2.0.0"] > 10 and seen["2.1.0"] > 10
    assert floor.delivered("agv-1") and floor.fleet.figures.rejections == 0


def test_a_vehicle_heard_without_a_factsheet_is_asked_for_it_once_and_its_factsheet_used():
    floor = _floor(factsheets=False, parameters={"stationType": "floor"})
    floor.run(20.0)
    asked = [n for n, p in floor.sent
             if n.endswith("/instantActions") and b"factsheetRequest" in p]  # fmt: skip
    assert len(asked) == 8  # one each, not one per state
    assert set(floor.fleet._factsheets) == set(floor.vehicles)
    assert floor.fleet.figures.messages["factsheet"] == 8


def test_a_vehicle_of_a_major_version_the_master_does_not_speak_is_refused_not_driven():
    floor = _floor(versions={"agv-1": "4.0.0"})
    floor.run(30.0)
    assert floor.fleet.figures.refused > 0
    assert not [n for n, _ in floor.sent if n.split("/")[-2] == "agv-1"]


def test_another_makers_vehicle_with_our_serial_and_a_state_for_another_change_nothing():
    floor = _floor()
    floor.run(100.0)
    before = len(floor.delivered("agv-1"))
    broken = Connection(**Headers(VERSION, "othermaker", "agv-1").next("connection"),
                        connection_state="CONNECTIONBROKEN")  # fmt: skip
    floor.fleet.receive(topic("uagv", "v2", "othermaker", "agv-1", "connection"), broken.encode())
    # agv-2's state on agv-1's topic: it speaks for another vehicle
    other = floor.vehicles["agv-2"]
    spoof = other.state(Headers(VERSION, "agvtwin", "agv-2").next("state"))
    floor.fleet.receive(topic("uagv", "v2", "agvtwin", "agv-1", "state"), spoof.encode())
    floor.run(300.0)
    assert floor.fleet.figures.refused == 2
    assert not [e for e in floor.events if isinstance(e, ConnectionChanged) and e.agv == "agv-1"
                and not e.connected]  # fmt: skip
    assert len(floor.delivered("agv-1")) > before  # agv-1 kept its work
    assert floor.fleet.figures.contradicting == 0


def test_two_makers_vehicles_with_one_serial_number_are_two_agvs_in_the_twin():
    vehicles = fleet_from_scenario(find_scenario("factory-twin"))
    vehicles[0].manufacturer, vehicles[1].manufacturer = "acme", "bolt"
    vehicles[1].serial = vehicles[0].serial  # both agv-1
    names = ["acme:agv-1", "bolt:agv-1", *[v.serial for v in vehicles[2:]]]
    floor = _floor(vehicles=vehicles, names=names)
    floor.run(500.0)
    assert floor.delivered("acme:agv-1") and floor.delivered("bolt:agv-1")
    assert floor.fleet.identity("bolt:agv-1") == ("bolt", "agv-1")
    for name, payload in floor.sent:  # each message goes to its vehicle, by maker and serial
        maker, serial = name.split("/")[2:4]
        message = json.loads(payload)
        assert (message["manufacturer"], message["serialNumber"]) == (maker, serial)
    assert {n.split("/")[2] for n, _ in floor.sent if "/agv-1/" in n} == {"acme", "bolt"}
    assert floor.fleet.figures.refused == 0
    # a third maker's agv-1 is no vehicle of the fleet: refused
    stranger = Vehicle("agv-1", 1.0, 1.0, 0.0, "factory-twin", manufacturer="other")
    h = Headers(VERSION, "other", "agv-1")
    floor.fleet.receive(topic("uagv", "v2", "other", "agv-1", "state"),
                        stranger.state(h.next("state")).encode())  # fmt: skip
    floor.fleet.take_in()
    assert floor.fleet.figures.refused == 1


def test_a_vehicle_that_comes_online_unheard_is_asked_for_its_state():
    floor = _floor(versions={"agv-1": "2.0.0"})
    online = Connection(**Headers("2.0.0", "agvtwin", "agv-1").next("connection"),
                        connection_state="ONLINE")  # fmt: skip
    floor.fleet.receive(topic("uagv", "v2", "agvtwin", "agv-1", "connection"), online.encode())
    floor.fleet.take_in()
    asked = [json.loads(p) for n, p in floor.sent if n.endswith("agv-1/instantActions")]
    assert [a["actionType"] for m in asked for a in m["actions"]] == ["stateRequest"]
    assert asked[0]["version"] == "2.0.0"
    _valid("2.0.0", "instantActions", asked[0])
    assert not [n for n, _ in floor.sent if n.split("/")[-2] != "agv-1"]  # only the unheard


def test_a_factsheet_limits_the_nodes_of_every_order():
    path = find_scenario("factory-twin")
    vehicles = fleet_from_scenario(path)
    for v in vehicles:
        v.max_nodes = 3
    floor = _floor(vehicles=vehicles)
    floor.run(300.0)
    assert floor.delivered()
    nodes = [len(Order.decode(p).nodes) for n, p in floor.sent if n.endswith("/order")]
    assert max(nodes) == 3
    assert floor.fleet.figures.rejections == 0


def test_the_factsheets_speed_and_size_go_to_the_planner_and_the_twin():
    path = find_scenario("factory-twin")
    vehicles = fleet_from_scenario(path)
    vehicles[0].params = type(vehicles[0].params)(**{**vehicles[0].params.__dict__,
                                                     "max_speed": 0.5})  # fmt: skip
    told = []
    floor = _floor(vehicles=vehicles)
    floor.fleet.on_params = told.append
    floor.say(vehicles[0], "factsheet")
    floor.run(1.0)
    assert floor.fleet.master.params.max_speed == 0.5
    assert told and told[-1].max_speed == 0.5


class Refusing(Vehicle):
    """A vehicle that refuses its first two orders (orderError)."""

    refused: int = 0

    def receive_order(self, order: Order) -> None:
        if self.refused < 2 and order.order_id != self.order_id:
            self.refused += 1
            self._reject("orderError", "not now", order)
            return
        super().receive_order(order)


def test_an_agv_that_rejects_an_order_gets_a_new_plan_and_delivers():
    path = find_scenario("factory-twin")
    vehicles = fleet_from_scenario(path)
    first = vehicles[0]
    vehicles[0] = Refusing(first.serial, first.x, first.y, first.theta, first.map_id,
                           first.params, first.charge, first.chargers)  # fmt: skip
    floor = _floor(vehicles=vehicles)
    floor.run(600.0)
    assert floor.fleet.figures.rejections >= 2
    ids = {Order.decode(p).order_id for n, p in floor.sent if n.endswith("agv-1/order")}
    assert len(ids) >= 3  # each rejection: a new order from where it stands
    assert floor.delivered("agv-1"), "the AGV that refused twice never delivered"
    assert floor.closest >= 2 * floor.fleet.master.params.footprint_radius


def test_a_lost_agv_is_planned_round_its_mission_goes_to_another_and_it_comes_back():
    floor = _floor()
    floor.run(60.0)
    carrying = {e.agv: e.mission for e in floor.events if isinstance(e, MissionAssigned)}
    lost = next(a for a, m in carrying.items() if m not in floor.delivered())
    mission = carrying[lost]
    done_before = len(floor.delivered(lost))
    v = floor.vehicles[lost]
    index = floor.fleet.agvs[lost].index
    planned = floor.fleet.master.control.phase[index] > 0  # its pick is on its route already
    floor.off.add(lost)  # its process is killed: its last will says so
    broken = Connection(**floor.headers[lost].next("connection"),
                        connection_state="CONNECTIONBROKEN")  # fmt: skip
    floor.fleet.receive(topic("uagv", "v2", "agvtwin", lost, "connection"), broken.encode())
    floor.run(400.0)
    assert any(isinstance(e, ConnectionChanged) and e.agv == lost and not e.connected
               for e in floor.events)  # fmt: skip
    others = floor.delivered()
    assert len(others) >= 4 and len(floor.delivered(lost)) == done_before
    if not planned:
        assert mission in others  # not picked up, nor planned to be: another AGV took it
    assert floor.closest >= 2 * floor.fleet.master.params.footprint_radius
    # it comes back where it stopped, a fresh process that knows no order
    fresh = Vehicle(v.serial, v.x, v.y, v.theta, v.map_id, v.params, v.charge, v.chargers)
    floor.vehicles[lost] = fresh
    floor.off.discard(lost)
    floor.say(fresh, "factsheet")
    floor.run(400.0)
    assert floor.fleet.figures.reinitialised == 1
    assert floor.out_of_order == 0
    assert len(floor.delivered(lost)) > done_before, "the AGV that came back got no work done"
    assert floor.closest >= 2 * floor.fleet.master.params.footprint_radius


def test_bad_messages_unknown_serials_and_lying_states_are_refused_and_the_fleet_goes_on():
    floor = _floor()
    floor.run(100.0)
    before = len(floor.delivered())
    state_topic = topic("uagv", "v2", "agvtwin", "agv-1", "state")
    floor.fleet.receive(state_topic, b"{not json")
    floor.fleet.receive(state_topic, json.dumps({"headerId": "x"}).encode())  # breaks the schema
    stranger = Vehicle("agv-99", 1.0, 1.0, 0.0, "factory-twin")
    h = Headers(VERSION, "agvtwin", "agv-99")
    floor.fleet.receive(topic("uagv", "v2", "agvtwin", "agv-99", "state"),
                        stranger.state(h.next("state")).encode())  # fmt: skip
    liar = floor.vehicles["agv-2"]
    x = liar.x
    liar.x += 30.0  # the state says it is somewhere it holds no zone
    floor.say(liar, "state")
    liar.x = x
    floor.run(300.0)
    f = floor.fleet.figures
    assert f.refused == 2 and f.unknown == 1 and f.contradicting >= 1
    assert len(floor.delivered()) >= before + 3
    assert floor.closest >= 2 * floor.fleet.master.params.footprint_radius


class HandDriven(Vehicle):
    """A vehicle whose operator may take it over (its operatingMode MANUAL)."""

    manual: bool = False

    def state(self, header: dict[str, object]) -> State:
        s = super().state(header)
        return s.model_copy(update={"operating_mode": "MANUAL"}) if self.manual else s


def test_a_vehicle_in_manual_mode_gets_no_orders_and_goes_on_when_back_in_automatic():
    path = find_scenario("factory-twin")
    vehicles = fleet_from_scenario(path)
    v = vehicles[0]
    vehicles[0] = HandDriven(v.serial, v.x, v.y, v.theta, v.map_id, v.params, v.charge,
                             v.chargers, v.manufacturer)  # fmt: skip
    floor = _floor(vehicles=vehicles)
    floor.run(20.0)
    vehicles[0].manual = True  # type: ignore[attr-defined]
    floor.run(2.0)
    assert floor.fleet.agvs["agv-1"].lost
    sent = len([n for n, _ in floor.sent if n.endswith("agv-1/order")])
    floor.run(60.0)
    assert len([n for n, _ in floor.sent if n.endswith("agv-1/order")]) == sent
    vehicles[0].manual = False  # type: ignore[attr-defined]
    floor.run(400.0)
    assert not floor.fleet.agvs["agv-1"].lost and floor.delivered("agv-1")
