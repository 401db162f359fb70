"""The simulated VDA 5050 vehicle: it takes orders and updates as the specification's Figure 8
says, rejects the rest with the errors it names, drives its base and stops at its end, and
carries out instant actions; everything it sends validates against the schema."""

from __future__ import annotations

from agvtwin.adapters.vda5050.orders import Headers, OrderTrack
from agvtwin.adapters.vda5050.v2_1.instant_actions import InstantActions
from agvtwin.adapters.vda5050.v2_1.order import Action
from agvtwin.adapters.vda5050.vehicle import Vehicle
from tests.adapters.test_vda5050_messages import _valid

PATH = [(1, 1), (1, 2), (1, 3), (2, 3), (3, 3)]
CENTRES = [(b + 0.5, -(a + 0.5)) for a, b in PATH]


def _vehicle() -> Vehicle:
    return Vehicle("agv-1", x=1.5, y=-1.5, theta=0.0, map_id="floor", chargers=[(1.5, -1.5)])


def _run(v: Vehicle, seconds: float) -> None:
    for _ in range(round(seconds / 0.05)):
        v.step(0.05)


def _errors(v: Vehicle) -> list[str]:
    return [e.error_type for e in v.errors]


def _instant(v: Vehicle, kind: str, **params: float) -> set[str]:
    from agvtwin.adapters.vda5050.v2_1.order import ActionParameter

    action = Action(action_type=kind, action_id=f"i-{kind}", blocking_type="HARD",
                    action_parameters=[ActionParameter(key=k, value=x) for k, x in params.items()]
                    or None)  # fmt: skip
    return v.instant(InstantActions(**Headers("2.1.0", "m", "agv-1").next("instantActions"),
                                    actions=[action]))  # fmt: skip


def test_a_vehicle_drives_its_base_stops_at_its_end_and_keeps_the_horizon() -> None:
    v, h, track = _vehicle(), Headers("2.1.0", "agvtwin", "agv-1"), OrderTrack("o-1", PATH[0])
    v.receive_order(track.message(h.next("order"), PATH, CENTRES, released=2, map_id="floor"))
    assert _errors(v) == [] and v.last_node_id == "zone-1-1"  # it stands on the first node
    _run(v, 10.0)
    assert v.last_node_id == "zone-1-3" and v.last_node_sequence_id == 4
    assert (round(v.x, 2), round(v.y, 2)) == (3.5, -1.5) and v.v == 0.0  # at the base's end
    assert [n.node_id for n in v.nodes] == ["zone-2-3", "zone-3-3"] and not v.nodes[0].released
    state = v.state(h.next("state"))
    _valid("2.1.0", "state", state.wire())
    assert [e.released for e in state.edge_states] == [False, False]
    update = track.message(h.next("order"), PATH[2:], CENTRES[2:], released=2, map_id="floor")
    v.receive_order(update)
    assert _errors(v) == []
    _run(v, 15.0)  # turns at zone (1, 3) on the spot and drives on
    assert v.last_node_id == "zone-3-3" and v.nodes == [] and v.edges == []
    assert (round(v.x, 2), round(v.y, 2)) == (3.5, -3.5)


def test_updates_that_do_not_stitch_or_are_old_are_rejected_and_repeats_ignored() -> None:
    v, h, track = _vehicle(), Headers("2.1.0", "agvtwin", "agv-1"), OrderTrack("o-1", PATH[0])
    first = track.message(h.next("order"), PATH, CENTRES, released=2, map_id="floor")
    v.receive_order(first)
    v.receive_order(first)  # sent again: ignored
    assert _errors(v) == [] and v.order_update_id == 0
    other = OrderTrack("o-1", PATH[1], update_id=0, last_base_seq=2)
    wrong = other.message(h.next("order"), PATH[1:], CENTRES[1:], released=1, map_id="floor")
    v.receive_order(wrong)  # begins at zone (1, 2), not at the last base node (1, 3)
    assert _errors(v) == ["orderUpdateError"] and v.order_update_id == 0
    assert "last base node zone-1-3" in v.errors[0].error_description  # type: ignore[operator]
    later = track.message(h.next("order"), PATH[2:], CENTRES[2:], released=1, map_id="floor")
    v.receive_order(later)
    assert _errors(v) == [] and v.order_update_id == 1  # a good update clears the warning
    v.receive_order(first)  # older than the one it has
    assert _errors(v) == ["orderUpdateError"] and v.order_update_id == 1


def test_orders_it_cannot_take_are_rejected_with_the_errors_the_specification_names() -> None:
    v, h = _vehicle(), Headers("2.1.0", "agvtwin", "agv-1")
    far = OrderTrack("o-far", PATH[4]).message(h.next("order"), PATH[4:], CENTRES[4:], 0, "floor")
    v.receive_order(far)
    assert _errors(v) == ["orderError"] and v.order_id == ""
    other_map = OrderTrack("o-2", PATH[0]).message(h.next("order"), PATH, CENTRES, 1, "hall-2")
    v.receive_order(other_map)
    assert _errors(v) == ["orderError"] and "map" in v.errors[0].error_description  # type: ignore[operator]
    v.receive_order(OrderTrack("o-3", PATH[0]).message(h.next("order"), PATH, CENTRES, 3, "floor"))
    assert _errors(v) == [] and v.order_id == "o-3"
    busy = OrderTrack("o-4", PATH[0]).message(h.next("order"), PATH, CENTRES, 3, "floor")
    v.receive_order(busy)  # a new order while o-3 runs
    assert _errors(v) == ["orderUpdateError"] and v.order_id == "o-3"


def test_instant_actions_pause_cancel_charge_and_ask_for_the_factsheet() -> None:
    v, h = _vehicle(), Headers("2.1.0", "agvtwin", "agv-1")
    assert _instant(v, "cancelOrder") == {"state"}
    assert (
        _errors(v) == ["noOrderToCancel"] and v.actions["i-cancelOrder"].action_status == "FAILED"
    )
    v.errors.clear()
    v.receive_order(OrderTrack("o-1", PATH[0]).message(h.next("order"), PATH, CENTRES, 4, "floor"))
    _instant(v, "startPause")
    _run(v, 3.0)
    assert v.paused and v.last_node_id == "zone-1-1" and v.v == 0.0
    _instant(v, "stopPause")
    _run(v, 2.0)
    assert v.last_node_id != "zone-1-1"
    _instant(v, "cancelOrder")
    _run(v, 2.0)
    assert v.nodes == [] and v.v == 0.0 and v.actions["i-cancelOrder"].action_status == "FINISHED"
    _instant(v, "startCharging")  # it left the charger at (1, 1)
    assert not v.charging and "chargingError" in _errors(v)
    _instant(v, "initPosition", x=1.5, y=-1.5, theta=0.0)
    _instant(v, "startCharging")
    assert v.charging
    assert _instant(v, "factsheetRequest") == {"state", "factsheet"}
    _valid("2.1.0", "factsheet", v.factsheet(h.next("factsheet")).wire())
    _valid("2.1.0", "visualization", v.visualization(h.next("visualization")).wire())
    _valid("2.1.0", "state", v.state(h.next("state")).wire())
    _instant(v, "dance")
    assert "unsupportedAction" in _errors(v)


def test_a_malformed_order_is_a_validation_error_and_an_accepted_one_ends_it() -> None:
    v, h, track = _vehicle(), Headers("2.1.0", "agvtwin", "agv-1"), OrderTrack("o-1", PATH[0])
    good = track.message(h.next("order"), PATH, CENTRES, released=2, map_id="floor")
    for broken in (
        good.model_copy(update={"edges": good.edges[:-1]}),  # edges do not join the nodes
        good.model_copy(update={"nodes": [good.nodes[0].model_copy(update={"sequence_id": 1}),
                                          *good.nodes[1:]]}),  # sequence ids do not count up
        good.model_copy(update={"nodes": [n.model_copy(update={"released": k != 1})
                                          for k, n in enumerate(good.nodes)]}),  # a gap
        good.model_copy(update={"timestamp": "22.12.2026 09:00"}),  # not RFC 3339
        good.model_copy(update={"timestamp": "2026-12-22T09:00:00"}),  # no offset
    ):  # fmt: skip
        v.receive_order(broken)
        assert _errors(v) == ["validationError"] and v.order_id == ""
    v.receive_order(good)
    assert _errors(v) == [] and v.order_id == "o-1"


def test_an_update_keeps_the_stitching_node_as_first_sent_and_turning_counts_as_driving() -> None:
    v, h, track = _vehicle(), Headers("2.1.0", "agvtwin", "agv-1"), OrderTrack("o-1", PATH[0])
    v.receive_order(track.message(h.next("order"), PATH, CENTRES, released=2, map_id="floor"))
    stitch = next(n for n in v.nodes if n.node_id == "zone-1-3")
    update = track.message(h.next("order"), PATH[2:], CENTRES[2:], released=2, map_id="floor")
    v.receive_order(update)
    assert [n for n in v.nodes if n.node_id == "zone-1-3"] == [stitch]  # not the update's copy
    assert [n.sequence_id for n in v.nodes] == [2, 4, 6, 8]
    _run(v, 6.0)  # at zone (1, 3) it turns on the spot to go south
    turning = [v.step(0.05) or v.state(h.next("state")).driving for _ in range(10)]
    assert any(turning)


def test_a_cancel_while_driving_stops_on_the_next_node_and_runs_until_it_stands() -> None:
    v, h = _vehicle(), Headers("2.1.0", "agvtwin", "agv-1")
    v.receive_order(OrderTrack("o-1", PATH[0]).message(h.next("order"), PATH, CENTRES, 4, "floor"))
    _run(v, 1.5)
    assert v.v > 0.1 and v.last_node_id == "zone-1-1"
    _instant(v, "cancelOrder")
    assert v.actions["i-cancelOrder"].action_status == "RUNNING"
    assert [n.node_id for n in v.nodes] == ["zone-1-2"]  # the next node, nothing after it
    _run(v, 4.0)
    assert v.last_node_id == "zone-1-2" and v.v == 0.0 and v.nodes == []
    assert v.actions["i-cancelOrder"].action_status == "FINISHED"
    assert abs(v.x - CENTRES[1][0]) < 0.1 and v.order_id == "o-1"  # the order id stays


def test_an_edges_max_speed_holds_and_a_nodes_theta_is_turned_to_at_the_end() -> None:
    v, h = _vehicle(), Headers("2.1.0", "agvtwin", "agv-1")
    track = OrderTrack("o-1", PATH[0])
    order = track.message(h.next("order"), PATH[:3], CENTRES[:3], 2, "floor")
    last = order.nodes[-1]
    order = order.model_copy(update={
        "edges": [e.model_copy(update={"max_speed": 0.3}) for e in order.edges],
        "nodes": [*order.nodes[:-1], last.model_copy(update={"node_position": last.node_position
                  .model_copy(update={"theta": 1.5})})],
    })  # fmt: skip
    v.receive_order(order)
    fastest = 0.0
    for _ in range(round(12.0 / 0.05)):
        v.step(0.05)
        fastest = max(fastest, v.v)
    assert 0.25 < fastest <= 0.3 + 1e-9
    assert v.last_node_id == "zone-1-3" and abs(v.theta - 1.5) < 1e-6 and v.face is None
