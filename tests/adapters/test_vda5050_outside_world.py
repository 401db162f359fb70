"""The master control with vehicles that are not like ours: ones that keep rejecting orders,
require action parameters, report every 30 s, fall silent all at once, or send values no
vehicle can have. Each is dealt with (refused, counted, planned round, given up on) while the
rest of the fleet goes on."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from typing import Any

from agvtwin.adapters.vda5050.agv_sim import fleet_from_scenario
from agvtwin.adapters.vda5050.fleet import REJECTIONS_IN_A_ROW
from agvtwin.adapters.vda5050.orders import Headers, topic
from agvtwin.adapters.vda5050.v2_1 import VERSION
from agvtwin.adapters.vda5050.v2_1.factsheet import ActionParameterSpec, Factsheet
from agvtwin.adapters.vda5050.v2_1.order import Order
from agvtwin.adapters.vda5050.vehicle import Vehicle
from agvtwin.sim.scenario import find_scenario
from agvtwin.twin.events import (
    AlarmRaised,
    FaultCleared,
    FaultRaised,
    MissionAssigned,
    StateReported,
)
from tests.adapters.test_vda5050_fleet import _floor
from tests.adapters.test_vda5050_messages import _valid

NEEDED = ("stationType", "loadType")
"""The parameters VDA 5050 2.1 (section 6.8.1) makes required for ``pick`` and ``drop``."""


def _fleet_with(kind: type[Vehicle]) -> list[Vehicle]:
    """The factory's fleet with its first vehicle made a ``kind``."""
    vehicles = fleet_from_scenario(find_scenario("factory-twin"))
    v = vehicles[0]
    vehicles[0] = kind(v.serial, v.x, v.y, v.theta, v.map_id, v.params, v.charge, v.chargers)
    return vehicles


class Rejecting(Vehicle):
    """A vehicle that rejects every order (as one does whose software cannot execute them)."""

    rejecting = True

    def receive_order(self, order: Order) -> None:
        if self.rejecting:
            self._reject("orderError", "order action is not executable", order)
            return
        super().receive_order(order)


class Particular(Vehicle):
    """A vehicle whose factsheet requires ``stationType`` and ``loadType`` for its picks and
    drops and lists ``duration`` as optional, and that rejects an order without them."""

    def factsheet(self, header: dict[str, object]) -> Factsheet:
        f = super().factsheet(header)
        specs = [ActionParameterSpec(key=k, value_data_type="STRING", is_optional=False)
                 for k in NEEDED]  # fmt: skip
        specs.append(ActionParameterSpec(key="duration", value_data_type="FLOAT", is_optional=True))
        for action in f.protocol_features.agv_actions:
            if action.action_type in ("pick", "drop"):
                action.action_parameters = specs
        return f

    def receive_order(self, order: Order) -> None:
        for node in order.nodes:
            for a in node.actions:
                given = {p.key for p in a.action_parameters or []}
                if a.action_type in ("pick", "drop") and not set(NEEDED) <= given:
                    self._reject("orderError", "invalid actionParameter", order)
                    return
        super().receive_order(order)


class Unhurried(Vehicle):
    """A vehicle whose factsheet gives no state interval: it keeps to the 30 s rule."""

    def factsheet(self, header: dict[str, object]) -> Factsheet:
        f = super().factsheet(header)
        assert f.protocol_limits.timing is not None
        f.protocol_limits.timing.default_state_interval = None
        return f


def test_a_vehicle_that_keeps_rejecting_is_given_up_with_a_fault_until_its_new_factsheet():
    vehicles = _fleet_with(Rejecting)
    floor = _floor(vehicles=vehicles)
    floor.run(300.0)
    f = floor.fleet.figures
    assert f.given_up == 1 and f.rejections == REJECTIONS_IN_A_ROW  # no endless resend
    ids = {Order.decode(p).order_id for n, p in floor.sent if n.endswith("agv-1/order")}
    assert len(ids) == REJECTIONS_IN_A_ROW
    faults = [e for e in floor.events if isinstance(e, FaultRaised) and e.agv == "agv-1"]
    assert len(faults) == 1 and faults[0].reason.startswith("rejects its orders: orderError")
    assert floor.fleet.master.control.mission[floor.fleet.agvs["agv-1"].index] is None
    assert len(floor.delivered()) >= 3 and not floor.delivered("agv-1")
    assert floor.closest >= 2 * floor.fleet.master.params.footprint_radius
    # its software is fixed: a new factsheet, orders again, and it delivers
    vehicles[0].rejecting = False  # type: ignore[attr-defined]
    floor.say(vehicles[0], "factsheet")
    floor.run(400.0)
    assert [e for e in floor.events if isinstance(e, FaultCleared) and e.agv == "agv-1"]
    assert floor.delivered("agv-1")
    assert floor.fleet.figures.rejections == REJECTIONS_IN_A_ROW


def test_a_vehicle_that_requires_parameters_the_stations_lack_is_not_sent_there():
    floor = _floor(vehicles=_fleet_with(Particular))
    floor.run(300.0)
    alarms = [e for e in floor.events if isinstance(e, AlarmRaised) and e.agv == "agv-1"]
    assert len(alarms) == 1 and "'stationType'" in alarms[0].reason
    assert not [e for e in floor.events if isinstance(e, MissionAssigned) and e.agv == "agv-1"]
    assert floor.fleet.figures.rejections == 0
    assert len(floor.delivered()) >= 3  # the others serve them


def test_the_stations_parameters_go_with_each_pick_and_drop_as_the_factsheet_lists_them():
    floor = _floor(vehicles=_fleet_with(Particular),
                   parameters={"stationType": "floor", "loadType": "EPAL"})  # fmt: skip
    floor.run(500.0)
    assert floor.delivered("agv-1") and floor.fleet.figures.rejections == 0
    assert not [e for e in floor.events if isinstance(e, AlarmRaised)]
    keys: dict[str, set[frozenset[str]]] = {"agv-1": set(), "agv-2": set()}
    for name, payload in floor.sent:
        serial = name.split("/")[-2]
        if not name.endswith("/order") or serial not in keys:
            continue
        message = json.loads(payload)
        _valid("2.1.0", "order", message)
        for node in message["nodes"]:
            for a in node["actions"]:
                if a["actionType"] in ("pick", "drop"):
                    keys[serial].add(frozenset(p["key"] for p in a["actionParameters"]))
    # agv-1 gets what its factsheet lists; agv-2 lists no parameters: it gets them all
    assert keys["agv-1"] == {frozenset({*NEEDED, "duration"})}
    assert keys["agv-2"] == {frozenset({*NEEDED, "duration"})}


def test_a_vehicle_that_reports_every_25_s_is_never_taken_for_silent():
    vehicles = [Unhurried(v.serial, v.x, v.y, v.theta, v.map_id, v.params, v.charge, v.chargers)
                for v in fleet_from_scenario(find_scenario("factory-twin"))]  # fmt: skip
    floor = _floor(vehicles=vehicles)
    floor.every = 500  # a state every 25 s, and whenever something happens
    floor.run(400.0)
    assert floor.fleet.silent_after("agv-1") == 37.5  # 30 s and a quarter
    assert floor.fleet.figures.silences == 0
    assert len(floor.delivered()) >= 3


def test_a_fleet_gone_silent_is_found_by_the_clock_planned_round_and_goes_on_when_heard():
    floor = _floor()
    floor.run(60.0)
    before = len(floor.delivered())
    floor.off = set(floor.vehicles)  # the broker is down: nothing comes in, nothing reaches them
    floor.run(3.5)  # these report every second: silent after 3 s
    assert floor.fleet.figures.silences == len(floor.vehicles)
    assert floor.fleet.master.control.absent.all()
    quiet = len(floor.sent)
    floor.run(10.0)
    assert not [n for n, _ in floor.sent[quiet:] if n.endswith("/order")]  # none while silent
    floor.off.clear()  # the broker is back
    floor.run(300.0)
    assert not floor.fleet.master.control.absent.any()
    assert floor.fleet.figures.silences == len(floor.vehicles)
    assert len(floor.delivered()) > before + 2
    assert floor.closest >= 2 * floor.fleet.master.params.footprint_radius


def test_values_out_of_range_stale_headers_and_unknown_orders_are_refused_or_counted():
    floor = _floor()
    floor.run(60.0)
    v, headers = floor.vehicles["agv-1"], floor.headers["agv-1"]
    state_topic = topic("uagv", "v2", "agvtwin", "agv-1", "state")

    def send(change: Callable[[dict[str, Any]], object]) -> None:
        message = json.loads(v.state(headers.next("state")).encode())
        change(message)
        floor.fleet.receive(state_topic, json.dumps(message).encode())

    send(lambda m: m["batteryState"].update(batteryCharge=1e308))
    send(lambda m: m["batteryState"].update(batteryCharge=-50))
    send(lambda m: m["velocity"].update(vx=1e308))
    send(lambda m: m["agvPosition"].update(x=1e300))
    floor.fleet.receive(state_topic, v.state(Headers(VERSION, "agvtwin", "agv-1").next(
        "state")).encode())  # headerId 0, long gone: a replay  # fmt: skip
    send(lambda m: m.update(orderId="another-masters-order"))
    floor.fleet.take_in()
    f = floor.fleet.figures
    assert (f.out_of_range, f.refused, f.stale, f.unknown_orders) == (4, 4, 1, 1)
    floor.run(200.0)
    battery = floor.fleet.master.params.battery_wh
    for e in floor.events:
        if isinstance(e, StateReported):
            assert 0.0 <= e.charge_wh <= battery and math.isfinite(e.speed) and abs(e.x) < 1e3
    assert len(floor.delivered()) >= 3


def test_a_2_0_vehicles_paused_action_is_read_as_2_0_says():
    floor = _floor(versions={"agv-1": "2.0.0"})
    floor.run(30.0)
    v, headers = floor.vehicles["agv-1"], floor.headers["agv-1"]
    message = json.loads(v.state(headers.next("state")).encode())
    message["actionStates"] = [{"actionId": "a-1", "actionType": "pick", "actionStatus": "PAUSED"}]
    floor.fleet.receive(topic("uagv", "v2", "agvtwin", "agv-1", "state"),
                        json.dumps(message).encode())  # fmt: skip
    floor.fleet.take_in()
    assert floor.fleet.figures.refused == 0  # PAUSED is 2.0's (2.1 has no such status)
    message["version"] = "2.1.0"
    message["headerId"] += 1
    floor.fleet.receive(topic("uagv", "v2", "agvtwin", "agv-1", "state"),
                        json.dumps(message).encode())  # fmt: skip
    floor.fleet.take_in()
    assert floor.fleet.figures.refused == 1


def test_states_that_never_arrive_are_counted_from_the_gaps_in_their_header_ids():
    floor = _floor()
    floor.run(10.0)
    v, headers = floor.vehicles["agv-1"], floor.headers["agv-1"]
    state_topic = topic("uagv", "v2", "agvtwin", "agv-1", "state")
    before = floor.fleet.figures.skipped
    for _ in range(3):
        headers.next("state")  # sent, and lost on the way
    floor.fleet.receive(state_topic, v.state(headers.next("state")).encode())
    floor.fleet.take_in()
    assert floor.fleet.figures.skipped == before + 3
    floor.run(10.0)
    assert floor.fleet.figures.skipped == before + 3  # the states that came since: none lost
