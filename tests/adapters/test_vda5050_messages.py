"""The VDA 5050 messages: what the models write validates against the official JSON schema of
its version, reads back the same, and what breaks the specification is refused."""

from __future__ import annotations

import json
import re
from typing import Any

import jsonschema
import pytest
from pydantic import ValidationError

from agvtwin.adapters.vda5050 import v2_0, v2_1
from agvtwin.adapters.vda5050.common import parse_timestamp, timestamp
from agvtwin.adapters.vda5050.v2_0 import connection as connection20
from agvtwin.adapters.vda5050.v2_0 import factsheet as factsheet20
from agvtwin.adapters.vda5050.v2_0 import instant_actions as instant20
from agvtwin.adapters.vda5050.v2_0 import order as order20
from agvtwin.adapters.vda5050.v2_0 import state as state20
from agvtwin.adapters.vda5050.v2_0 import visualization as visualization20
from agvtwin.adapters.vda5050.v2_1 import connection as connection21
from agvtwin.adapters.vda5050.v2_1 import factsheet as factsheet21
from agvtwin.adapters.vda5050.v2_1 import instant_actions as instant21
from agvtwin.adapters.vda5050.v2_1 import order as order21
from agvtwin.adapters.vda5050.v2_1 import state as state21
from agvtwin.adapters.vda5050.v2_1 import visualization as visualization21
from agvtwin.bench.data import shared_dir

VERSIONS = {
    "2.0.0": (v2_0, order20, instant20, state20, connection20, factsheet20, visualization20),
    "2.1.0": (v2_1, order21, instant21, state21, connection21, factsheet21, visualization21),
}
STAMP = re.compile(r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3}Z$")


def _schema(version: str, name: str) -> dict[str, Any]:
    path = shared_dir() / "vda5050" / version / f"{name}.schema"
    return json.loads(path.read_text())


def _valid(version: str, name: str, wire: dict[str, Any]) -> None:
    """Assert that ``wire`` validates against the official schema of ``version`` (2.0.0, 2.1.0
    or 3.0.0), timestamps checked by a strict format checker."""
    if version == "3.0.0":
        from tests.adapters.test_vda5050_v3_messages import _valid as valid_3_0

        valid_3_0(name, wire)
        return
    validator = jsonschema.Draft202012Validator(_schema(version, name), format_checker=FORMATS)
    errors = sorted(validator.iter_errors(wire), key=lambda e: list(e.path))
    assert not errors, [f"{list(e.path)}: {e.message}" for e in errors]
    assert STAMP.match(wire.get("timestamp", "2026-01-01T00:00:00.000Z"))


# jsonschema checks "date-time" only with the rfc3339-validator package: without it any string
# passes. The checker gets a strict check of its own (an RFC 3339 date-time that parses).
FORMATS = jsonschema.FormatChecker()


@FORMATS.checks("date-time")
def _date_time(instance: object) -> bool:
    if not isinstance(instance, str):
        return True
    try:
        parse_timestamp(instance)
    except ValueError:
        return False
    return True


def _header(version: str, n: int = 0) -> dict[str, Any]:
    return {
        "header_id": n,
        "timestamp": timestamp(),
        "version": version,
        "manufacturer": "agvtwin",
        "serial_number": "agv-1",
    }


def _messages(version: str) -> dict[str, Any]:
    """A rich example of every message, as the models build it."""
    _, order, instant, state, connection, factsheet, visualization = VERSIONS[version]
    action = order.Action(
        action_type="pick",
        action_id="a-1",
        blocking_type="HARD",
        action_parameters=[
            order.ActionParameter(key="stationType", value="rack"),
            order.ActionParameter(key="height", value=0.5),
        ],
    )
    nodes = [
        order.Node(
            node_id=f"z-1-{b}",
            sequence_id=2 * k,
            released=k < 2,
            node_position=order.NodePosition(
                x=b + 0.5,
                y=-1.5,
                theta=0.0,
                map_id="floor",
                allowed_deviation_xy=0.1,
                allowed_deviation_theta=0.2,
            ),
            actions=[action] if k == 2 else [],
        )
        for k, b in enumerate((3, 4, 5))
    ]
    edge_kw: dict[str, Any] = {}
    if version == "2.1.0":
        edge_kw["corridor"] = order.Corridor(left_width=0.2, right_width=0.2)
    edges = [
        order.Edge(
            edge_id=f"e-{k}",
            sequence_id=2 * k + 1,
            released=k < 1,
            start_node_id=nodes[k].node_id,
            end_node_id=nodes[k + 1].node_id,
            max_speed=1.0,
            rotation_allowed=True,
            length=1.0,
            orientation=0.0,
            trajectory=order.Trajectory(
                degree=1,
                knot_vector=[0, 0, 1, 1],
                control_points=[
                    order.ControlPoint(x=3.5, y=-1.5),
                    order.ControlPoint(x=4.5, y=-1.5, weight=1.0),
                ],
            ),
            **edge_kw,
        )
        for k in range(2)
    ]
    position = visualization.AgvPosition(
        x=3.5, y=-1.5, theta=0.1, map_id="floor", position_initialized=True, localization_score=0.9
    )
    velocity = visualization.Velocity(vx=0.5, vy=0.0, omega=0.1)
    st = state.State(
        **_header(version, 7),
        order_id="o-1",
        order_update_id=0,
        last_node_id="z-1-3",
        last_node_sequence_id=0,
        driving=True,
        paused=False,
        new_base_request=False,
        distance_since_last_node=0.4,
        operating_mode="AUTOMATIC",
        node_states=[
            state.NodeState(node_id=n.node_id, sequence_id=n.sequence_id, released=n.released)
            for n in nodes[1:]
        ],
        edge_states=[
            state.EdgeState(edge_id=e.edge_id, sequence_id=e.sequence_id, released=e.released)
            for e in edges
        ],
        agv_position=position,
        velocity=velocity,
        loads=[state.Load(load_id="l-1", weight=20.0)],
        action_states=[
            state.ActionState(action_id="a-1", action_type="pick", action_status="WAITING")
        ],
        battery_state=state.BatteryState(
            battery_charge=80.0, charging=False, battery_health=90, reach=1000.0
        ),
        errors=[
            state.Error(
                error_type="orderUpdateError",
                error_level="WARNING",
                error_references=[state.Reference(reference_key="orderId", reference_value="o-1")],
            )
        ],
        information=[state.Information(info_type="note", info_level="INFO")],
        safety_state=state.SafetyState(e_stop="NONE", field_violation=False),
    )
    sheet = factsheet.Factsheet(
        **_header(version, 1),
        type_specification=factsheet.TypeSpecification(
            series_name="agvtwin sim",
            agv_kinematic="DIFF",
            agv_class="CARRIER",
            max_load_mass=100.0,
            localization_types=["NATURAL"],
            navigation_types=["AUTONOMOUS"],
        ),
        physical_parameters=factsheet.PhysicalParameters(
            speed_min=0.0,
            speed_max=1.0,
            acceleration_max=0.5,
            deceleration_max=1.0,
            height_min=0.2,
            height_max=0.4,
            width=0.9,
            length=0.9,
        ),
        protocol_limits=factsheet.ProtocolLimits(
            max_string_lens=factsheet21.MaxStringLens(id_len=64),
            max_array_lens=factsheet21.MaxArrayLens(order_nodes=20, order_edges=19),
            timing=factsheet21.Timing(
                min_order_interval=0.5,
                min_state_interval=0.1,
                default_state_interval=1.0,
                visualization_interval=0.1,
            ),
        ),
        protocol_features=factsheet.ProtocolFeatures(
            optional_parameters=[
                factsheet21.OptionalParameter(
                    parameter="order.nodes.nodePosition", support="REQUIRED"
                )
            ],
            agv_actions=[
                factsheet21.AgvAction(action_type="startPause", action_scopes=["INSTANT"])
            ],
        ),
        agv_geometry=factsheet.AgvGeometry(
            envelopes2d=[
                factsheet21.Envelope2d(
                    set="default",
                    polygon_points=[
                        factsheet21.Point(x=0.45, y=0.45),
                        factsheet21.Point(x=-0.45, y=0.45),
                        factsheet21.Point(x=-0.45, y=-0.45),
                    ],
                )
            ]
        ),
        load_specification=factsheet.LoadSpecification(load_positions=["top"]),
    )
    return {
        "order": order.Order(
            **_header(version, 3), order_id="o-1", order_update_id=0, nodes=nodes, edges=edges
        ),
        "instantActions": instant.InstantActions(
            **_header(version, 4),
            actions=[order.Action(action_type="startPause", action_id="i-1", blocking_type="HARD")],
        ),
        "state": st,
        "connection": connection.Connection(**_header(version, 0), connection_state="ONLINE"),
        "visualization": visualization.Visualization(
            **_header(version, 9), agv_position=position, velocity=velocity
        ),
        "factsheet": sheet,
    }


@pytest.mark.parametrize("version", sorted(VERSIONS))
@pytest.mark.parametrize(
    "name", ["order", "instantActions", "state", "connection", "visualization", "factsheet"]
)
def test_every_message_validates_against_its_official_schema_and_reads_back(
    version: str, name: str
) -> None:
    message = _messages(version)[name]
    wire = message.wire()
    _valid(version, name, wire)
    assert wire["version"] == version and "serialNumber" in wire and "serial_number" not in wire
    again = type(message).decode(message.encode())
    assert again == message


def test_the_smallest_order_is_one_node_and_no_edges() -> None:
    o = order21.Order(
        **_header("2.1.0"),
        order_id="o",
        order_update_id=0,
        edges=[],
        nodes=[order21.Node(node_id="n", sequence_id=0, released=True)],
    )
    _valid("2.1.0", "order", o.wire())
    assert o.wire()["nodes"][0]["actions"] == []  # required, even empty


@pytest.mark.parametrize(
    ("model", "payload", "says"),
    [
        (state21.State, {"headerId": 1}, "Field required"),
        (
            connection21.Connection,
            {
                **{
                    "headerId": 1,
                    "timestamp": "t",
                    "version": "2.1.0",
                    "manufacturer": "m",
                    "serialNumber": "s",
                },
                "connectionState": "SLEEPING",
            },
            "ONLINE",
        ),
        (
            order21.Node,
            {"nodeId": "n", "sequenceId": -1, "released": True, "actions": []},
            "greater than or equal",
        ),
        (state21.ActionState, {"actionId": "a", "actionStatus": "PAUSED"}, "FINISHED"),
    ],
)
def test_what_breaks_the_specification_is_refused(model, payload, says) -> None:
    with pytest.raises(ValidationError, match=says):
        model.model_validate(payload)


def test_the_versions_differ_where_the_specifications_do() -> None:
    assert state20.ActionState(action_id="a", action_status="PAUSED").action_status == "PAUSED"
    with pytest.raises(ValidationError):
        state20.BatteryState(battery_charge=50.0, charging=False, battery_health=90.5)
    maps = [state21.MapState(map_id="floor", map_version="1", map_status="ENABLED")]
    st = _messages("2.1.0")["state"].model_copy(update={"maps": maps})
    _valid("2.1.0", "state", st.wire())
    assert "maps" in st.wire()
    st20 = state20.State.model_validate({**st.wire(), "version": "2.0.0"})  # a 2.0 AGV ignores them
    assert "maps" not in st20.wire()
    _valid("2.0.0", "state", st20.wire())
    edge = order20.Edge(
        edge_id="e",
        sequence_id=1,
        released=True,
        start_node_id="a",
        end_node_id="b",
        orientation_type="TANGENTIAL",
    )
    assert "corridor" not in edge.wire()
    with pytest.raises(ValidationError):
        order20.Edge(
            edge_id="e",
            sequence_id=1,
            released=True,
            start_node_id="a",
            end_node_id="b",
            orientation_type="SIDEWAYS",
        )


def test_timestamps_are_iso_8601_utc_with_milliseconds() -> None:
    text = timestamp()
    assert STAMP.match(text)
    assert parse_timestamp(text).utcoffset().total_seconds() == 0  # type: ignore[union-attr]
    assert v2_1.VERSION == "2.1.0" and v2_0.VERSION == "2.0.0" and v2_1.MAJOR == "v2"
