"""The 3.0 <-> 2.1 bridge: a rich 3.0 state, factsheet and order read as 2.1 say to the master
what they say in 3.0; what 2.1 has no word for is read as what it means to a master; and the
master's 2.1 orders and instant actions go out as valid 3.0."""

from __future__ import annotations

import json

from agvtwin.adapters.vda5050.orders import Headers, OrderTrack
from agvtwin.adapters.vda5050.v2_1.instant_actions import InstantActions
from agvtwin.adapters.vda5050.v2_1.order import Action, ActionParameter
from agvtwin.adapters.vda5050.v3_0 import bridge
from agvtwin.adapters.vda5050.v3_0 import state as state30
from tests.adapters.test_vda5050_messages import _valid
from tests.adapters.test_vda5050_v3_messages import _factsheet, _state


def test_a_3_0_state_reads_as_2_1_with_its_position_charge_and_instant_actions() -> None:
    s3 = _state()
    s = bridge.state_in(s3)
    pos, p3 = s.agv_position, s3.mobile_robot_position
    assert pos is not None and p3 is not None
    assert (pos.x, pos.y, pos.theta, pos.position_initialized) == (p3.x, p3.y, p3.theta,
                                                                   p3.localized)  # fmt: skip
    assert s.battery_state.battery_charge == s3.power_supply.state_of_charge
    ids = {a.action_id for a in s.action_states}
    assert {a.action_id for a in s3.action_states + s3.instant_action_states} == ids
    assert (s.order_id, s.last_node_id, s.last_node_sequence_id) == (
        s3.order_id, s3.last_node_id, s3.last_node_sequence_id)  # fmt: skip
    assert [n.node_id for n in s.node_states] == [n.node_id for n in s3.node_states]


def test_what_2_1_cannot_say_is_read_as_what_it_means_to_the_master() -> None:
    s3 = _state().model_copy(update={
        "errors": [state30.Error(error_type="RELEASE_LOST", error_level="CRITICAL"),
                   state30.Error(error_type="low", error_level="URGENT")],
        "action_states": [state30.ActionState(action_id="a", action_status="RETRIABLE"),
                          state30.ActionState(action_id="b", action_status="PAUSED")],
        "operating_mode": "INTERVENED",
    })  # fmt: skip
    s = bridge.state_in(s3)
    assert [e.error_level for e in s.errors] == ["FATAL", "WARNING"]  # stopped: a fault
    status = {a.action_id: a.action_status for a in s.action_states}
    assert status["a"] == "FAILED" and status["b"] == "RUNNING"
    assert s.operating_mode == "MANUAL"


def test_a_3_0_factsheet_gives_the_master_its_limits_speed_actions_and_zones() -> None:
    f3 = _factsheet()
    f = bridge.factsheet_in(f3)
    assert f.physical_parameters.speed_max == f3.physical_parameters.maximum_speed
    nodes = f3.protocol_limits.maximum_array_lengths.order_nodes
    assert f.protocol_limits.max_array_lens.order_nodes == (nodes or None)
    assert {a.action_type for a in f.protocol_features.agv_actions} == {
        a.action_type for a in f3.protocol_features.mobile_robot_actions}  # fmt: skip
    assert bridge.supported_zones(f3) == list(f3.type_specification.supported_zones or [])


def test_the_masters_orders_and_instant_actions_go_out_as_valid_3_0_and_read_back() -> None:
    headers = Headers("3.0.0", "acme", "r-1")
    route = [(1, 1), (1, 2), (1, 3)]
    centres = [(1.5, -1.5), (2.5, -1.5), (3.5, -1.5)]
    given = [ActionParameter(key="stationType", value="floor")]
    pick = Action(action_type="pick", action_id="p", blocking_type="HARD", action_parameters=given)
    track = OrderTrack("o-1", route[0])
    order = track.message(headers.next("order"), route, centres, 1, "m",
                          actions=[[], [], [pick]], deviation=0.5)  # fmt: skip
    o3 = bridge.order_out(order)
    _valid("3.0.0", "order", o3.wire())
    first = o3.nodes[0].node_position
    assert first is not None and first.allowed_deviation_xy is not None
    assert first.allowed_deviation_xy.a == first.allowed_deviation_xy.b == 0.5
    back = bridge.vehicle_order_in(o3)
    assert [(e.start_node_id, e.end_node_id) for e in back.edges] == [
        (e.start_node_id, e.end_node_id) for e in order.edges]  # fmt: skip
    assert back.nodes[-1].actions[0].action_parameters == pick.action_parameters
    message = InstantActions(**headers.next("instantActions"), actions=[
        Action(action_type="startPause", action_id="i", blocking_type="HARD")])  # fmt: skip
    i3 = bridge.instant_actions_out(message)
    _valid("3.0.0", "instantActions", i3.wire())
    assert i3.actions[0].blocking_type == "NONE"


def test_a_3_0_edge_state_with_a_bare_trajectory_and_the_robots_outline_are_read() -> None:
    s3 = _state()
    wire = s3.wire()
    wire["edgeStates"][0]["trajectory"] = {"controlPoints": [{"x": 0.0, "y": 0.0},
                                                             {"x": 1.0, "y": 0.0}]}  # fmt: skip
    s = bridge.state_in(state30.State.model_validate_json(json.dumps(wire)))
    assert [e.edge_id for e in s.edge_states] == [e.edge_id for e in s3.edge_states]
    f3 = _factsheet()
    f = bridge.factsheet_in(f3)
    outlines = f3.mobile_robot_geometry.envelopes2d or []
    assert outlines and [len(e.polygon_points) for e in f.agv_geometry.envelopes2d or []] == [
        len(e.vertices) for e in outlines]  # fmt: skip
