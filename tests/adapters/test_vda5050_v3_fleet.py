"""The master with VDA 5050 3.0 vehicles (in process, on the test's clock): they get the
floor's zones as a zone set, enter a RELEASE zone only once the master grants it, and the
grants follow the zone reservations, so no two vehicles are ever in one zone; the twin's closed
zones are BLOCKED zones; a fleet mixing 2.0, 2.1 and 3.0 vehicles delivers together; every
message sent validates against its version's official schema."""

from __future__ import annotations

import json
from collections import Counter

from agvtwin.adapters.vda5050.agv_sim import fleet_from_scenario, speak
from agvtwin.adapters.vda5050.fleet import REJECTIONS_IN_A_ROW
from agvtwin.adapters.vda5050.orders import Headers, topic
from agvtwin.adapters.vda5050.v2_1.order import Order
from agvtwin.adapters.vda5050.v2_1.state import Error
from agvtwin.adapters.vda5050.v3_0.connection import Connection as Connection30
from agvtwin.adapters.vda5050.v3_0.order import Order as Order30
from agvtwin.adapters.vda5050.vehicle import Vehicle
from agvtwin.sim.scenario import find_scenario
from agvtwin.twin.events import ConnectionChanged
from tests.adapters.test_vda5050_fleet import Floor, _floor
from tests.adapters.test_vda5050_messages import _valid

V3 = "3.0.0"
THIRD = {f"agv-{k}": V3 for k in range(1, 9)}


def _kind(name: str) -> str:
    return name.rsplit("/", 1)[-1]


class ZoneWatch:
    """Checks the floor after every tick: no RELEASE zone granted to two vehicles at once, no
    two vehicles in one zone, none entering a RELEASE zone without its grant or a BLOCKED
    zone at all."""

    def __init__(self) -> None:
        self.blocked_since = 0.0
        """When the zones were last closed (a vehicle moving may brake into one closed then)."""
        self.where: dict[str, str | None] = {}
        self.entries = 0
        self.violations: list[str] = []

    def __call__(self, floor: Floor) -> None:
        granted: Counter[str] = Counter()
        inside: Counter[str] = Counter()
        for key, v in floor.vehicles.items():
            granted.update(z for z, status in v.requests.items() if status == "GRANTED")
            here = next(iter(v.zones_at(v.x, v.y)), None)
            zone_id = here.zone_id if here is not None else None
            if zone_id is not None:
                inside[zone_id] += 1
            before = self.where.get(key)
            if here is not None and zone_id != before and before is not None:
                self.entries += 1
                if here.zone_type == "BLOCKED":
                    if floor.t > self.blocked_since + 2.0:
                        self.violations.append(f"{floor.t:.2f} s: {key} entered BLOCKED {zone_id}")
                elif v.requests.get(here.zone_id) != "GRANTED":
                    self.violations.append(f"{floor.t:.2f} s: {key} entered {zone_id} ungranted")
            self.where[key] = zone_id
        for zone_id, n in (granted + inside).items():
            if granted[zone_id] > 1 or inside[zone_id] > 1:
                self.violations.append(f"{floor.t:.2f} s: zone {zone_id}: {n} vehicles")


def _sent_valid(floor: Floor, versions: dict[str, str]) -> Counter[str]:
    """Check that every message sent validates in its vehicle's version; how many per kind."""
    kinds: Counter[str] = Counter()
    for name, payload in floor.sent:
        version = versions.get(name.split("/")[-2], "2.1.0")
        message = json.loads(payload)
        assert message["version"] == version, name
        _valid(version, _kind(name), message)
        kinds[f"{version} {_kind(name)}"] += 1
    return kinds


def test_a_3_0_fleet_enters_release_zones_only_when_granted_and_never_two_in_one() -> None:
    floor = _floor(versions=THIRD)
    watch = ZoneWatch()
    floor.watch = watch
    floor.run(400.0)
    delivered = floor.delivered()
    assert len(delivered) >= 6 and len(delivered) == len(set(delivered))
    assert watch.entries > 100, "the vehicles drove through zones"
    assert not watch.violations, watch.violations[:5]
    f = floor.fleet.figures
    assert f.zone_sets == 8 and f.zone_grants > 100 and f.zone_rejected == 0
    assert f.rejections == 0 and f.contradicting == 0
    kinds = _sent_valid(floor, THIRD)
    assert kinds[f"{V3} zoneSet"] == 8 and kinds[f"{V3} responses"] > 50
    assert kinds[f"{V3} order"] > 50
    assert all(v.enabled is not None for v in floor.vehicles.values())


def _ask(floor: Floor, key: str, zone_id: str, zone_set: str | None = None) -> dict[str, str]:
    """Vehicle ``key`` states a request for zone ``zone_id`` beside its own: the master's
    answers to it since."""
    v = floor.vehicles[key]
    headers = floor.headers[key]
    wire = json.loads(speak(v, "state", headers.next("state")))
    asked = {"requestId": "asked", "requestType": "ACCESS", "zoneId": zone_id,
             "zoneSetId": zone_set or v.enabled, "requestStatus": "REQUESTED"}  # fmt: skip
    wire["zoneRequests"].append(asked)
    before = len(floor.sent)
    floor.fleet.receive(topic("uagv", "v3", v.manufacturer, v.serial, "state"),
                        json.dumps(wire).encode())  # fmt: skip
    floor.fleet.take_in()
    answers = [json.loads(p) for n, p in floor.sent[before:] if n.endswith(f"{key}/responses")]
    return {r["requestId"]: r["grantType"] for m in answers for r in m["responses"]}


def test_a_release_zone_another_vehicle_holds_is_queued_not_granted() -> None:
    floor = _floor(versions=THIRD)
    floor.run(30.0)
    held = next(z for z, status in floor.vehicles["agv-1"].requests.items() if status == "GRANTED")
    assert _ask(floor, "agv-2", held) == {"asked": "QUEUED"}
    assert floor.fleet.figures.zone_queued >= 1


def test_an_unknown_zone_or_zone_set_is_rejected() -> None:
    floor = _floor(versions=THIRD)
    floor.run(10.0)
    assert _ask(floor, "agv-3", "zone-9999-9999") == {"asked": "REJECTED"}
    own = next(iter(floor.vehicles["agv-3"].requests))
    assert _ask(floor, "agv-3", own, zone_set="another-set") == {"asked": "REJECTED"}
    assert floor.fleet.figures.zone_rejected == 2


def test_blocked_zones_follow_the_twins_closures() -> None:
    floor = _floor(versions=THIRD)
    watch = ZoneWatch()
    floor.watch = watch
    fleet = floor.fleet
    ahead: list[int] = []
    while not ahead and floor.t < 600.0:  # until a vehicle has a way ahead of it
        floor.run(5.0)
        held = {v for zones in fleet.master.held for v in zones}
        ahead = [v for way in fleet.master.control.ways() for v in way if v not in held]
    # close a zone on a vehicle's way that no vehicle holds, then open it again
    zone = fleet._zone(ahead[len(ahead) // 2])
    first = {k: v.enabled for k, v in floor.vehicles.items()}
    fleet.close_zones({zone})
    watch.blocked_since = floor.t
    floor.run(60.0)
    blocked = f"blocked-{zone[0]}-{zone[1]}"
    for key, v in floor.vehicles.items():
        assert v.enabled != first[key], f"{key} got no new zone set"
        kinds = {z.zone_id: z.zone_type for z in v.zone_sets[v.enabled or ""]}
        assert kinds[blocked] == "BLOCKED" and f"zone-{zone[0]}-{zone[1]}" not in kinds
    fleet.close_zones(set())
    floor.run(120.0)
    for v in floor.vehicles.values():
        kinds = {z.zone_id: z.zone_type for z in v.zone_sets[v.enabled or ""]}
        assert blocked not in kinds and kinds[f"zone-{zone[0]}-{zone[1]}"] == "RELEASE"
    assert not watch.violations, watch.violations[:5]
    assert fleet.figures.zone_sets == 3 * 8
    assert len(set(floor.delivered())) >= 4


def test_a_fleet_of_2_0_2_1_and_3_0_vehicles_delivers_together_each_in_its_version() -> None:
    versions = {"agv-1": "2.0.0", "agv-2": "2.0.0", "agv-3": V3, "agv-6": V3, "agv-7": V3}
    floor = _floor(versions=versions)
    watch = ZoneWatch()
    floor.watch = watch
    floor.run(300.0)
    groups = {"2.0": ("agv-1", "agv-2"), "3.0": ("agv-3", "agv-6", "agv-7"),
              "2.1": ("agv-4", "agv-5", "agv-8")}  # fmt: skip
    for version, agvs in groups.items():
        assert any(floor.delivered(a) for a in agvs), f"no {version} vehicle delivered"
    delivered = floor.delivered()
    assert len(delivered) == len(set(delivered))
    kinds = _sent_valid(floor, versions)
    assert kinds["2.0.0 order"] and kinds["2.1.0 order"] and kinds[f"{V3} order"]
    assert kinds[f"{V3} zoneSet"] == 3 and not kinds["2.1.0 zoneSet"]
    radius = floor.fleet.master.params.footprint_radius
    assert floor.closest >= 2 * radius
    assert floor.fleet.figures.rejections == 0
    assert not watch.violations, watch.violations[:5]


def test_a_3_0_vehicle_without_zones_in_its_factsheet_is_driven_by_orders_alone() -> None:
    floor = _floor(versions={"agv-1": V3})
    floor.vehicles["agv-1"].zone_types = ()
    floor.say(floor.vehicles["agv-1"], "factsheet")
    floor.run(200.0)
    assert floor.delivered("agv-1")
    assert not [n for n, _ in floor.sent if n.endswith("/zoneSet")]
    assert floor.vehicles["agv-1"].enabled is None


def test_3_0_orders_name_no_edge_ends_and_read_back_as_the_master_planned() -> None:
    floor = _floor(versions={"agv-1": V3})
    floor.run(60.0)
    orders = [Order30.decode(p) for n, p in floor.sent if n.endswith("agv-1/order")]
    assert orders
    for o in orders:
        wire = o.wire()
        assert all("startNodeId" not in e for e in wire["edges"])
        assert all(isinstance(n["actions"], list) for n in wire["nodes"])
        sequence = sorted([n.sequence_id for n in o.nodes] + [e.sequence_id for e in o.edges])
        assert sequence == list(range(sequence[0], sequence[0] + len(sequence)))
    first = orders[0].nodes[0].node_position
    assert first is not None and first.allowed_deviation_xy is not None
    assert first.allowed_deviation_xy.a == first.allowed_deviation_xy.b > 0


def test_a_hibernating_3_0_vehicle_is_planned_round_and_gets_a_new_order_on_waking() -> None:
    floor = _floor(versions=THIRD)
    floor.run(30.0)
    v = floor.vehicles["agv-4"]
    headers = Headers(V3, v.manufacturer, v.serial)

    def connection(state: str) -> None:
        c = Connection30(**headers.next("connection"), connection_state=state)  # type: ignore[arg-type]
        floor.fleet.receive(topic("uagv", "v3", v.manufacturer, v.serial, "connection"),
                            c.encode())  # fmt: skip
        floor.fleet.take_in()

    def orders() -> set[str]:
        return {Order30.decode(p).order_id for n, p in floor.sent if n.endswith("agv-4/order")}

    floor.off.add("agv-4")  # it sleeps: no states; its order is cleared (6.6.7), its id kept
    v.nodes, v.edges = [], []
    connection("HIBERNATING")
    assert floor.fleet.agvs["agv-4"].lost
    assert floor.fleet.figures.refused == 0
    events = [e for e in floor.fleet.poll() if isinstance(e, ConnectionChanged)]
    assert [(e.agv, e.connected) for e in events] == [("agv-4", False)]
    floor.run(5.0)
    before = orders()
    floor.off.discard("agv-4")
    connection("ONLINE")
    floor.run(10.0)
    assert not floor.fleet.agvs["agv-4"].lost
    assert orders() - before, "no new order: an update of the order it no longer has"


def test_a_3_0_vehicles_finished_instant_actions_are_cleared_once_a_few_are_kept() -> None:
    floor = _floor(versions=THIRD)
    floor.run(5.0)
    for _ in range(6):  # twelve instant actions, each FINISHED at once
        floor.fleet.pause("agv-1", True)
        floor.run(0.5)
        floor.fleet.pause("agv-1", False)
        floor.run(0.5)
    cleared = [n for n, p in floor.sent
               if n.endswith("agv-1/instantActions") and b"clearInstantActions" in p]  # fmt: skip
    assert len(cleared) == 1  # once, not on every state after
    v = floor.vehicles["agv-1"]
    assert len(v.instant_ids) < 10 and not v.paused


class Unreachable(Vehicle):
    """A 3.0 vehicle that finds no route for any order: NO_ROUTE_TO_TARGET, naming no order
    (3.0, 6.1.4.8: reported until it accepts a new order)."""

    def receive_order(self, order: Order) -> None:
        self.errors = [Error(error_type="NO_ROUTE_TO_TARGET", error_level="WARNING")]


def test_a_3_0_vehicle_refusing_orders_with_errors_that_name_no_order_is_given_up() -> None:
    path = find_scenario("factory-twin")
    vehicles = fleet_from_scenario(path)
    v = vehicles[0]
    vehicles[0] = Unreachable(v.serial, v.x, v.y, v.theta, v.map_id, v.params, v.charge,
                              v.chargers, v.manufacturer)  # fmt: skip
    floor = _floor(vehicles=vehicles, versions=THIRD)
    floor.run(120.0)
    f = floor.fleet.figures
    assert f.rejections == REJECTIONS_IN_A_ROW and f.given_up == 1  # no endless resend
    orders = [n for n, _ in floor.sent if n.endswith("agv-1/order")]
    assert len(orders) < 20
    assert floor.fleet.agvs["agv-1"].refusing.startswith("NO_ROUTE_TO_TARGET")


def test_a_closed_zone_a_vehicle_holds_is_blocked_only_once_it_is_let_go_of() -> None:
    floor = _floor(versions=THIRD)
    floor.run(30.0)
    fleet, control = floor.fleet, floor.fleet.master
    i = next(
        k for k in range(control.n) if control.held[k] and control.control.mission[k] is not None
    )
    name = fleet._names[i]
    v = control.held[i][0]  # where it stands, on its way to a station
    zone = fleet._zone(v)
    fleet.close_zones({zone})
    floor.run(1.0)
    vehicle = floor.vehicles[name]
    kinds = {z.zone_id: z.zone_type for z in vehicle.zone_sets[vehicle.enabled or ""]}
    assert kinds[f"zone-{zone[0]}-{zone[1]}"] == "RELEASE"  # not BLOCKED under it
    floor.run(120.0)
    assert v not in control.held[i]  # it has left
    kinds = {z.zone_id: z.zone_type for z in vehicle.zone_sets[vehicle.enabled or ""]}
    assert kinds[f"blocked-{zone[0]}-{zone[1]}"] == "BLOCKED"
