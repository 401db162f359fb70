"""The VDA 5050 3.0 messages: what the models write validates against the official 3.0 JSON
schema (timestamps checked too), reads back the same, every field of the schemas is a field of
the models, and what breaks the specification is refused by the models as by the schemas."""

from __future__ import annotations

import copy
import json
import re
from datetime import UTC, datetime, timedelta
from functools import cache
from typing import Any, Literal, get_args, get_origin

import jsonschema
import pytest
from pydantic import BaseModel, ValidationError

from agvtwin.adapters.vda5050 import v3_0
from agvtwin.adapters.vda5050.common import Message, parse_timestamp, timestamp
from agvtwin.adapters.vda5050.v3_0 import connection as connection30
from agvtwin.adapters.vda5050.v3_0 import factsheet as factsheet30
from agvtwin.adapters.vda5050.v3_0 import instant_actions as instant30
from agvtwin.adapters.vda5050.v3_0 import order as order30
from agvtwin.adapters.vda5050.v3_0 import responses as responses30
from agvtwin.adapters.vda5050.v3_0 import state as state30
from agvtwin.adapters.vda5050.v3_0 import visualization as visualization30
from agvtwin.adapters.vda5050.v3_0 import zone_set as zone_set30
from agvtwin.bench.data import shared_dir

NAMES = [
    "order",
    "instantActions",
    "state",
    "connection",
    "visualization",
    "factsheet",
    "zoneSet",
    "responses",
]
MODELS: dict[str, type[Message]] = {
    "order": order30.Order,
    "instantActions": instant30.InstantActions,
    "state": state30.State,
    "connection": connection30.Connection,
    "visualization": visualization30.Visualization,
    "factsheet": factsheet30.Factsheet,
    "zoneSet": zone_set30.ZoneSetMessage,
    "responses": responses30.Responses,
}
STAMP = re.compile(r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3}Z$")
STAMP_FIELDS = {"timestamp", "eta", "leaseExpiry"}  # the schemas give only "timestamp" a format
DELETE = object()


def _is_stamp(text: str) -> bool:
    """A VDA 5050 timestamp: ``YYYY-MM-DDTHH:mm:ss.fffZ``, UTC, and a real date and time."""
    if not STAMP.match(text):
        return False
    try:
        parse_timestamp(text)
    except ValueError:
        return False
    return True


# jsonschema checks "date-time" only with the rfc3339-validator package, which is not installed:
# without it the format checker passes any string. So the checker gets a strict check of its own.
FORMATS = jsonschema.FormatChecker()


def _date_time(instance: object) -> bool:
    return not isinstance(instance, str) or _is_stamp(instance)


FORMATS.checks("date-time")(_date_time)


@cache
def _schema(name: str) -> dict[str, Any]:
    path = shared_dir() / "vda5050" / "3.0.0" / f"{name}.schema"
    schema: dict[str, Any] = json.loads(path.read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    return schema


def _errors(name: str, wire: dict[str, Any]) -> list[str]:
    """What the official 3.0 schema (draft 2020-12, formats checked) finds wrong with ``wire``."""
    validator = jsonschema.Draft202012Validator(_schema(name), format_checker=FORMATS)
    found = sorted(validator.iter_errors(wire), key=lambda e: list(e.path))
    return [f"{list(e.path)}: {e.message}" for e in found]


def _stamps(data: object) -> list[str]:
    """Every timestamp in a message, at any depth."""
    if isinstance(data, dict):
        return [v for k, v in data.items() if k in STAMP_FIELDS] + [
            s for v in data.values() for s in _stamps(v)
        ]
    if isinstance(data, list):
        return [s for v in data for s in _stamps(v)]
    return []


def _valid(name: str, wire: dict[str, Any]) -> None:
    errors = _errors(name, wire)
    assert not errors, errors
    assert all(_is_stamp(s) for s in _stamps(wire)), _stamps(wire)


def _header(n: int) -> dict[str, Any]:
    return {
        "header_id": n,
        "timestamp": timestamp(),
        "version": v3_0.VERSION,
        "manufacturer": "agvtwin",
        "serial_number": "agv-1",
    }


def _square(x: float, y: float, side: float) -> list[zone_set30.Vertex]:
    """A square's corners, counter-clockwise."""
    corners = [(0, 0), (1, 0), (1, 1), (0, 1)]
    return [zone_set30.Vertex(x=x + side * a, y=y + side * b) for a, b in corners]


def _order() -> order30.Order:
    """Three nodes along row 1, the first two released, with actions and parameters."""
    wait = order30.Action(
        action_type="waitForTrigger",
        action_id="a-wait",
        blocking_type="SOFT",
        action_parameters=[order30.ActionParameter(key="triggerType", value=["FLEET_CONTROL"])],
    )
    pick = order30.Action(
        action_type="pick",
        action_id="a-pick",
        action_descriptor="pick the pallet at rack 5",
        blocking_type="HARD",
        retriable=True,
        action_parameters=[
            order30.ActionParameter(key="lhd", value="LHD1"),
            order30.ActionParameter(key="stationType", value="rack"),
            order30.ActionParameter(key="loadType", value="EPAL"),
            order30.ActionParameter(key="height", value=0.5),
            order30.ActionParameter(key="level", value=2),
        ],
    )
    nodes = [
        order30.Node(
            node_id=f"z-1-{b}",
            sequence_id=2 * k,
            node_descriptor=f"zone (1, {b})",
            released=k < 2,
            node_position=order30.NodePosition(
                x=b + 0.5,
                y=-1.5,
                theta=0.0,
                allowed_deviation_xy=order30.AllowedDeviationXY(a=0.2, b=0.1, theta=0.0),
                allowed_deviation_theta=0.2,
                map_id="floor",
            ),
            actions=[[], [wait], [pick]][k],
        )
        for k, b in enumerate((3, 4, 5))
    ]
    edges = [
        order30.Edge(
            edge_id=f"e-{b}-{b + 1}",
            sequence_id=2 * k + 1,
            edge_descriptor="straight",
            released=k < 1,
            maximum_speed=1.0,
            maximum_mobile_robot_height=2.0,
            minimum_load_handling_device_height=0.1,
            orientation=0.0,
            orientation_type="TANGENTIAL",
            reach_orientation_before_entering=False,
            max_rotation_speed=0.5,
            length=1.0,
            trajectory=order30.Trajectory(
                degree=1,
                knot_vector=[0.0, 0.0, 1.0, 1.0],
                control_points=[
                    order30.ControlPoint(x=b + 0.5, y=-1.5),
                    order30.ControlPoint(x=b + 1.5, y=-1.5, weight=1.0),
                ],
            ),
            corridor=order30.Corridor(
                left_width=0.2,
                right_width=0.3,
                corridor_reference_point="KINEMATIC_CENTER",
                release_required=True,
                release_loss_behavior="RETURN",
            ),
            actions=[
                order30.Action(
                    action_type="detectObject",
                    action_id=f"a-detect-{k}",
                    blocking_type="SINGLE",
                    action_parameters=[order30.ActionParameter(key="objectType", value="pallet")],
                )
            ],
        )
        for k, b in enumerate((3, 4))
    ]
    return order30.Order(
        **_header(3),
        order_id="o-1",
        order_update_id=0,
        order_description="fetch a pallet from rack 5",
        nodes=nodes,
        edges=edges,
    )


def _position() -> visualization30.MobileRobotPosition:
    return visualization30.MobileRobotPosition(
        x=3.9,
        y=-1.5,
        theta=0.1,
        map_id="floor",
        localized=True,
        localization_score=0.9,
        deviation_range=0.05,
    )


def _paths() -> tuple[visualization30.PlannedPath, visualization30.IntermediatePath]:
    now = datetime.now(UTC)
    planned = visualization30.PlannedPath(
        trajectory=order30.Trajectory(
            control_points=[
                order30.ControlPoint(x=3.9, y=-1.5),
                order30.ControlPoint(x=5.5, y=-1.5),
            ]
        ),
        traversed_nodes=["z-1-4", "z-1-5"],
    )
    intermediate = visualization30.IntermediatePath(
        polyline=[
            visualization30.Waypoint(x=4.5, y=-1.5, eta=timestamp(now + timedelta(seconds=1))),
            visualization30.Waypoint(
                x=5.0, y=-1.5, theta=0.0, eta=timestamp(now + timedelta(seconds=2))
            ),
        ]
    )
    return planned, intermediate


def _state() -> state30.State:
    """Under way on the order's first edge, asking to enter the RELEASE zone ``dock``."""
    planned, intermediate = _paths()
    trajectory = order30.Trajectory(
        degree=1,
        knot_vector=[0.0, 0.0, 1.0, 1.0],
        control_points=[order30.ControlPoint(x=3.5, y=-1.5), order30.ControlPoint(x=4.5, y=-1.5)],
    )
    return state30.State(
        **_header(7),
        maps=[state30.MapState(map_id="floor", map_version="1", map_status="ENABLED")],
        zone_sets=[
            state30.ZoneSetState(zone_set_id="zs-1", map_id="floor", zone_set_status="ENABLED"),
            state30.ZoneSetState(zone_set_id="zs-0", map_id="floor", zone_set_status="DISABLED"),
        ],
        order_id="o-1",
        order_update_id=0,
        last_node_id="z-1-3",
        last_node_sequence_id=0,
        node_states=[
            state30.NodeState(
                node_id="z-1-4",
                sequence_id=2,
                node_descriptor="zone (1, 4)",
                released=True,
                node_position=state30.StatePosition(x=4.5, y=-1.5, theta=0.0, map_id="floor"),
            ),
            state30.NodeState(node_id="z-1-5", sequence_id=4, released=False),
        ],
        edge_states=[
            state30.EdgeState(edge_id="e-3-4", sequence_id=1, released=True, trajectory=trajectory),
            state30.EdgeState(edge_id="e-4-5", sequence_id=3, released=False),
        ],
        planned_path=planned,
        intermediate_path=intermediate,
        mobile_robot_position=_position(),
        velocity=visualization30.Velocity(vx=0.5, vy=0.0, omega=0.0),
        loads=[
            state30.Load(
                load_id="pallet-17",
                load_type="EPAL",
                load_position="LHD1",
                bounding_box_reference=state30.BoundingBoxReference(x=0.0, y=0.0, z=0.1, theta=0),
                load_dimensions=state30.LoadDimensions(length=1.2, width=0.8, height=0.15),
                weight=20.0,
            )
        ],
        driving=True,
        paused=False,
        new_base_request=False,
        zone_requests=[
            state30.ZoneRequest(
                request_id="r-1",
                request_type="ACCESS",
                zone_id="dock",
                zone_set_id="zs-1",
                request_status="REQUESTED",
            )
        ],
        edge_requests=[
            state30.EdgeRequest(
                request_id="r-2",
                request_type="CORRIDOR",
                edge_id="e-3-4",
                sequence_id=1,
                request_status="GRANTED",
            )
        ],
        distance_since_last_node=0.4,
        action_states=[
            state30.ActionState(action_id="a-detect-0", action_status="RUNNING"),
            state30.ActionState(action_id="a-detect-1", action_status="WAITING"),
            state30.ActionState(
                action_id="a-wait", action_type="waitForTrigger", action_status="WAITING"
            ),
            state30.ActionState(action_id="a-pick", action_type="pick", action_status="WAITING"),
        ],
        instant_action_states=[
            state30.ActionState(
                action_id="i-1",
                action_type="enableZoneSet",
                action_status="FINISHED",
                action_result="zs-1 enabled",
            )
        ],
        zone_action_states=[],
        power_supply=state30.PowerSupply(
            state_of_charge=80.0,
            battery_voltage=48.2,
            battery_current=-12.5,
            battery_health=97.0,
            charging=False,
            range=1200.0,
        ),
        operating_mode="AUTOMATIC",
        errors=[
            state30.Error(
                error_type="DUPLICATE_ZONE_SET",
                error_level="WARNING",
                error_references=[
                    state30.Reference(reference_key="zoneSetId", reference_value="zs-1")
                ],
                error_description="zone set zs-1 is known already",
                error_description_translations=[
                    state30.Translation(
                        translation_key="de", translation_value="Zonenset zs-1 ist schon bekannt"
                    )
                ],
                error_hint="send changed zones under a new zoneSetId",
            )
        ],
        information=[
            state30.Information(
                info_type="note",
                info_level="INFO",
                info_descriptor="approaching the dock",
                info_references=[state30.Reference(reference_key="zoneId", reference_value="dock")],
            )
        ],
        safety_state=state30.SafetyState(active_emergency_stop="NONE", field_violation=False),
    )


def _factsheet() -> factsheet30.Factsheet:
    f = factsheet30
    return f.Factsheet(
        **_header(1),
        type_specification=f.TypeSpecification(
            series_name="agvtwin sim",
            series_description="the simulated carrier",
            mobile_robot_kinematics="DIFFERENTIAL",
            mobile_robot_class="CARRIER",
            maximum_load_mass=100.0,
            localization_types=["NATURAL"],
            navigation_types=["FREELY_NAVIGATING", "VIRTUAL_LINE_GUIDED"],
            supported_zones=["BLOCKED", "RELEASE", "SPEED_LIMIT"],
        ),
        physical_parameters=f.PhysicalParameters(
            minimum_speed=0.05,
            maximum_speed=1.0,
            minimum_angular_speed=0.05,
            maximum_angular_speed=1.5,
            maximum_acceleration=0.5,
            maximum_deceleration=1.0,
            minimum_height=0.2,
            maximum_height=0.4,
            width=0.9,
            length=0.9,
        ),
        protocol_limits=f.ProtocolLimits(
            maximum_string_lengths=f.MaximumStringLengths(
                maximum_message_length=65536, maximum_id_length=64, id_numerical_only=False
            ),
            maximum_array_lengths=f.MaximumArrayLengths(
                order_nodes=20,
                order_edges=19,
                node_actions=4,
                zone_set_zones=50,
                state_instant_action_states=100,
                state_zone_action_states=20,
            ),
            timing=f.Timing(
                minimum_order_interval=0.5,
                minimum_state_interval=0.1,
                default_state_interval=1.0,
                visualization_interval=0.1,
            ),
        ),
        protocol_features=f.ProtocolFeatures(
            optional_parameters=[
                f.OptionalParameter(
                    parameter="order.nodes.nodePosition.allowedDeviationXY",
                    support="SUPPORTED",
                    description="an ellipse up to 0.5 m",
                )
            ],
            mobile_robot_actions=[
                f.MobileRobotAction(
                    action_type="startPause",
                    action_scopes=["INSTANT"],
                    blocking_types=["NONE"],
                    pause_allowed=False,
                    cancel_allowed=False,
                ),
                f.MobileRobotAction(
                    action_type="pick",
                    action_description="lift a load from a station",
                    action_scopes=["NODE", "EDGE"],
                    action_parameters=[
                        f.ActionParameterSpec(key="lhd", value_data_type="STRING"),
                        f.ActionParameterSpec(
                            key="height",
                            value_data_type="NUMBER",
                            description="bottom of the load above the floor (m)",
                            is_optional=True,
                        ),
                    ],
                    action_result="the load's id",
                    blocking_types=["HARD"],
                    pause_allowed=True,
                    cancel_allowed=False,
                ),
                f.MobileRobotAction(
                    action_type="enableZoneSet",
                    action_scopes=["INSTANT", "NODE"],
                    action_parameters=[
                        f.ActionParameterSpec(key="zoneSetId", value_data_type="STRING")
                    ],
                    blocking_types=["NONE"],
                    pause_allowed=False,
                    cancel_allowed=False,
                ),
                f.MobileRobotAction(
                    action_type="activateWarningLights",
                    action_scopes=["ZONE"],
                    blocking_types=["NONE"],
                    pause_allowed=False,
                    cancel_allowed=True,
                ),
            ],
        ),
        mobile_robot_geometry=f.MobileRobotGeometry(
            wheel_definitions=[
                f.WheelDefinition(
                    type="DRIVE",
                    is_active_driven=True,
                    is_active_steered=False,
                    position=f.WheelPosition(x=0.0, y=0.3, theta=0.0),
                    diameter=0.2,
                    width=0.05,
                    center_displacement=0.0,
                )
            ],
            envelopes2d=[
                f.Envelope2d(
                    envelope2d_id="unloaded",
                    vertices=_square(-0.45, -0.45, 0.9),
                    description="the chassis",
                )
            ],
            envelopes3d=[
                f.Envelope3d(envelope3d_id="body", format="DXF", url="https://example.com/body")
            ],
        ),
        load_specification=f.LoadSpecification(
            load_positions=["LHD1"],
            load_sets=[
                f.LoadSet(
                    set_name="DEFAULT",
                    load_type="EPAL",
                    load_positions=["LHD1"],
                    bounding_box_reference=state30.BoundingBoxReference(x=0.0, y=0.0, z=0.1),
                    load_dimensions=f.LoadDimensions(length=1.2, width=0.8),
                    maximum_weight=100.0,
                    maximum_loadhandling_height=0.3,
                    maximum_speed=0.8,
                    pick_time=10.0,
                    drop_time=8.0,
                )
            ],
        ),
        mobile_robot_configuration=f.MobileRobotConfiguration(
            versions=[f.VersionInfo(key="softwareVersion", value="0.1.0")],
            network=f.Network(
                dns_servers=["10.0.0.1"],
                local_ip_address="10.0.0.21",
                netmask="255.255.255.0",
                default_gateway="10.0.0.1",
            ),
            battery_charging=f.BatteryCharging(
                critical_low_charging_level=10.0,
                minimum_desired_charging_level=30.0,
                maximum_desired_charging_level=90.0,
                minimum_charging_time=600,
            ),
        ),
    )


def _zone_set() -> zone_set30.ZoneSetMessage:
    """A pillar nobody may enter and a dock one robot at a time, on granted access."""
    return zone_set30.ZoneSetMessage(
        **_header(2),
        zone_set=zone_set30.ZoneSet(
            map_id="floor",
            zone_set_id="zs-1",
            zone_set_descriptor="pillar and dock",
            zones=[
                zone_set30.Zone(zone_id="pillar", zone_type="BLOCKED", vertices=_square(2, 2, 1)),
                zone_set30.Zone(
                    zone_id="dock",
                    zone_type="RELEASE",
                    zone_descriptor="loading dock",
                    vertices=_square(5, -2, 1),
                    release_loss_behavior="EVACUATE",
                ),
            ],
        ),
    )


def _messages() -> dict[str, Message]:
    """A rich example of every 3.0 message, as the models build it."""
    planned, intermediate = _paths()
    lease = timestamp(datetime.now(UTC) + timedelta(seconds=60))
    return {
        "order": _order(),
        "instantActions": instant30.InstantActions(
            **_header(4),
            actions=[
                instant30.InstantAction(
                    action_type="enableZoneSet",
                    action_id="i-1",
                    blocking_type="NONE",
                    action_parameters=[order30.ActionParameter(key="zoneSetId", value="zs-1")],
                ),
                instant30.InstantAction(
                    action_type="startPause",
                    action_id="i-2",
                    action_descriptor="operator pause",
                    blocking_type="NONE",
                ),
            ],
        ),
        "state": _state(),
        "connection": connection30.Connection(**_header(0), connection_state="ONLINE"),
        "visualization": visualization30.Visualization(
            **_header(9),
            reference_state_header_id=7,
            planned_path=planned,
            intermediate_path=intermediate,
            mobile_robot_position=_position(),
            velocity=visualization30.Velocity(vx=0.5, omega=0.1),
        ),
        "factsheet": _factsheet(),
        "zoneSet": _zone_set(),
        "responses": responses30.Responses(
            **_header(5),
            responses=[
                responses30.Response(request_id="r-1", grant_type="GRANTED", lease_expiry=lease),
                responses30.Response(request_id="r-2", grant_type="GRANTED"),
            ],
        ),
    }


@pytest.mark.parametrize("name", NAMES)
def test_every_message_validates_against_the_official_schema_and_reads_back(name: str) -> None:
    message = _messages()[name]
    assert isinstance(message, MODELS[name])
    wire = message.wire()
    _valid(name, wire)
    assert wire["version"] == "3.0.0" and "serialNumber" in wire and "serial_number" not in wire
    again = type(message).decode(message.encode())
    assert again == message
    assert again.wire() == wire


def test_the_format_checker_checks_timestamps() -> None:
    wire = _messages()["connection"].wire()
    for bad in ("2026-02-30T10:00:00.000Z", "2026-01-01T10:00:00+01:00", "yesterday"):
        assert _errors("connection", {**wire, "timestamp": bad}), bad
    assert not _errors("connection", {**wire, "timestamp": "2026-01-01T10:00:00.000Z"})


def test_the_wire_names_are_the_schemas() -> None:
    m = _messages()
    node = m["order"].wire()["nodes"][0]
    assert node["nodePosition"]["allowedDeviationXY"] == {"a": 0.2, "b": 0.1, "theta": 0.0}
    assert "startNodeId" not in m["order"].wire()["edges"][0]
    state = m["state"].wire()
    assert state["mobileRobotPosition"]["localized"] is True
    assert state["powerSupply"]["stateOfCharge"] == 80.0 and "batteryState" not in state
    assert state["safetyState"]["activeEmergencyStop"] == "NONE"
    sheet = m["factsheet"].wire()
    assert sheet["protocolLimits"]["maximumArrayLengths"]["zoneSet.zones"] == 50
    assert sheet["mobileRobotGeometry"]["envelopes2d"][0]["envelope2dId"] == "unloaded"
    assert sheet["mobileRobotGeometry"]["envelopes3d"][0]["envelope3dId"] == "body"
    assert m["zoneSet"].wire()["zoneSet"]["zones"][1]["releaseLossBehavior"] == "EVACUATE"
    assert m["responses"].wire()["responses"][0]["grantType"] == "GRANTED"
    # integers stay integers (3.0 lists "integer" among a parameter's types)
    assert b'"value":2}' in order30.ActionParameter(key="level", value=2).encode()


def _models_in(annotation: object) -> list[type[BaseModel]]:
    """The models inside an annotation (through ``| None``, ``list[...]``)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    return [m for a in get_args(annotation) for m in _models_in(a)]


def _literals_in(annotation: object) -> set[object]:
    if get_origin(annotation) is Literal:
        return set(get_args(annotation))
    return {v for a in get_args(annotation) for v in _literals_in(a)}


def _resolve(node: dict[str, Any], root: dict[str, Any]) -> dict[str, Any]:
    while "$ref" in node:
        target: Any = root
        for part in node["$ref"].removeprefix("#/").split("/"):
            target = target[part]
        node = target
    return node


def _mismatches(model: type[BaseModel], node: dict[str, Any], root: dict[str, Any]) -> list[str]:
    """Where a model and a schema object differ: fields, required ones, enums, bounds."""
    props = dict(node.get("properties", {}))
    for branch in node.get("allOf", []):  # the zone's per-type fields
        props.update(branch.get("then", {}).get("properties", {}))
    fields = {f.alias or name: f for name, f in model.model_fields.items()}
    out = [f"{model.__name__}: no field {p}" for p in props.keys() - fields.keys()]
    out += [f"{model.__name__}: {p} not in the schema" for p in fields.keys() - props.keys()]
    for key in props.keys() & fields.keys():
        prop, field = _resolve(props[key], root), fields[key]
        where = f"{model.__name__}.{key}"
        if field.is_required() != (key in node.get("required", [])):
            out.append(f"{where}: required is {field.is_required()}")
        items = _resolve(prop.get("items", {}), root)
        enum = prop.get("enum") or items.get("enum")
        if enum and set(enum) != _literals_in(field.annotation):
            out.append(f"{where}: enum {enum}")
        bounds = {"minimum": "ge", "maximum": "le", "minItems": "min_length"}
        for word, attribute in bounds.items():
            if word in prop and prop[word] not in [
                getattr(m, attribute, None) for m in field.metadata
            ]:
                out.append(f"{where}: no {attribute}={prop[word]}")
        inner = items if prop.get("type") == "array" else prop
        nested = _models_in(field.annotation)
        if "properties" in inner:
            if not nested:
                out.append(f"{where}: an object in the schema, no model")
            for m in nested:
                out += _mismatches(m, inner, root)
    return out


@pytest.mark.parametrize("name", NAMES)
def test_every_field_of_the_schema_is_a_field_of_the_model(name: str) -> None:
    """The same names, the same required ones, the same enums and bounds, at every depth."""
    schema = _schema(name)
    assert _mismatches(MODELS[name], schema, schema) == []


def _mutate(wire: dict[str, Any], path: list[str | int], value: object) -> dict[str, Any]:
    out = copy.deepcopy(wire)
    target: Any = out
    for step in path[:-1]:
        target = target[step]
    if value is DELETE:
        del target[path[-1]]
    else:
        target[path[-1]] = value
    return out


@pytest.mark.parametrize(
    ("name", "path", "value"),
    [
        ("state", ["powerSupply", "stateOfCharge"], "80"),
        ("state", ["powerSupply", "stateOfCharge"], 100.5),
        ("state", ["driving"], 1),
        ("state", ["instantActionStates"], DELETE),
        ("state", ["actionStates", 0, "actionStatus"], "DONE"),
        ("state", ["errors", 0, "errorLevel"], "ERROR"),
        ("state", ["zoneRequests", 0, "requestType"], "ENTRY"),
        ("state", ["zoneRequests", 0, "requestStatus"], "QUEUED"),
        ("state", ["safetyState", "activeEmergencyStop"], "AUTOACK"),
        ("zoneSet", ["zoneSet", "zones", 0, "vertices"], DELETE),
        ("zoneSet", ["zoneSet", "zones", 0, "vertices"], [{"x": 0, "y": 0}, {"x": 1, "y": 0}]),
        ("zoneSet", ["zoneSet", "zones", 1, "releaseLossBehavior"], DELETE),
        ("zoneSet", ["zoneSet", "zones", 0, "zoneType"], "FORBIDDEN"),
        ("connection", ["connectionState"], "CONNECTIONBROKEN"),
        ("instantActions", ["actions", 0, "blockingType"], "HARD"),
        ("responses", ["responses", 0, "grantType"], "ACCEPTED"),
        ("order", ["nodes", 0, "nodePosition", "allowedDeviationXY"], 0.1),
        ("order", ["nodes", 1, "nodePosition", "theta"], 4.0),
        ("order", ["edges", 0, "actions"], DELETE),
        ("order", ["edges", 0, "corridor", "corridorReferencePoint"], "KINEMATICCENTER"),
        ("order", ["edges", 0, "trajectory", "knotVector", 1], 1.5),
        ("factsheet", ["typeSpecification", "supportedZones", 1], "NO_GO"),
        ("factsheet", ["protocolFeatures", "mobileRobotActions", 0, "pauseAllowed"], DELETE),
        ("visualization", ["referenceStateHeaderId"], DELETE),
    ],
)
def test_what_breaks_the_specification_is_refused_by_model_and_schema(
    name: str, path: list[str | int], value: object
) -> None:
    bad = _mutate(_messages()[name].wire(), path, value)
    assert _errors(name, bad), "the schema takes it"
    with pytest.raises(ValidationError):
        MODELS[name].decode(json.dumps(bad))


ZONE_FIELDS: dict[str, dict[str, Any]] = {
    "BLOCKED": {},
    "LINE_GUIDED": {},
    "RELEASE": {"release_loss_behavior": "STOP"},
    "COORDINATED_REPLANNING": {},
    "SPEED_LIMIT": {"maximum_speed": 0.3},
    "ACTION": {
        "entry_actions": [
            zone_set30.ZoneAction(
                action_type="activateWarningLights",
                blocking_type="NONE",
                action_parameters=[order30.ActionParameter(key="pattern", value={"hz": 2})],
            )
        ],
        "during_actions": [],
        "exit_actions": [
            zone_set30.ZoneAction(
                action_type="deactivateWarningLights", blocking_type="NONE", retriable=False
            )
        ],
    },
    "PRIORITY": {"priority_factor": 0.5},
    "PENALTY": {"penalty_factor": 1.0},
    "DIRECTED": {"direction": 1.5708, "directed_limitation": "STRICT"},
    "BIDIRECTED": {"direction": 0.0, "bidirected_limitation": "RESTRICTED"},
}


@pytest.mark.parametrize("zone_type", sorted(ZONE_FIELDS))
def test_each_zone_type_needs_its_own_fields_as_the_schema_says(zone_type: str) -> None:
    assert set(ZONE_FIELDS) == set(get_args(zone_set30.ZoneType))
    zone = zone_set30.Zone.model_validate(
        {"zone_id": "z", "zone_type": zone_type, "vertices": _square(0, 0, 2)}
        | ZONE_FIELDS[zone_type]
    )
    message = _zone_set().model_copy(
        update={"zone_set": _zone_set().zone_set.model_copy(update={"zones": [zone]})}
    )
    wire = message.wire()
    _valid("zoneSet", wire)
    assert zone_set30.ZoneSetMessage.decode(message.encode()) == message
    for field in zone_set30.REQUIRED_BY_TYPE.get(zone_type, ()):
        alias = zone_set30.Zone.model_fields[field].alias
        assert alias is not None
        bad = _mutate(wire, ["zoneSet", "zones", 0, alias], DELETE)
        assert _errors("zoneSet", bad), f"the schema takes a {zone_type} zone without {alias}"
        with pytest.raises(ValidationError, match=alias):
            zone_set30.ZoneSetMessage.decode(json.dumps(bad))


def test_version_and_topic_level() -> None:
    assert v3_0.VERSION == "3.0.0" and v3_0.MAJOR == "v3"
