"""``factsheet`` in 3.0: what a mobile robot is and can do: its type (and the zone types it
understands), physical parameters (speeds, size), the protocol's limits it keeps (e.g. the most
nodes an order may hold), the optional fields and actions it supports, its geometry, loads and
configuration (6.10, 7.10). Sent retained, and again on the instant action
``factsheetRequest``."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from agvtwin.adapters.vda5050.v2_1 import factsheet as v2_1_factsheet
from agvtwin.adapters.vda5050.v2_1 import state as v2_1_state
from agvtwin.adapters.vda5050.v3_0 import STRICT, Header, Message
from agvtwin.adapters.vda5050.v3_0.order import BlockingType
from agvtwin.adapters.vda5050.v3_0.state import BoundingBoxReference
from agvtwin.adapters.vda5050.v3_0.zone_set import Vertex, ZoneType

Limit = int | None
"""A limit (0 or left out: none)."""


class TypeSpecification(Message):
    """The robot's series, kinematics (extensible: DIFFERENTIAL, OMNIDIRECTIONAL, THREE_WHEEL),
    class (extensible: FORKLIFT, CONVEYOR, TUGGER, CARRIER), localization types (NATURAL,
    REFLECTOR, RFID, DMC, SPOT, GRID, ...), navigation types by priority (PHYSICAL_LINE_GUIDED,
    VIRTUAL_LINE_GUIDED, FREELY_NAVIGATING, ...) and the zone types it understands."""

    series_name: str
    series_description: str | None = None
    mobile_robot_kinematics: str
    mobile_robot_class: str
    maximum_load_mass: float = Field(ge=0)
    localization_types: list[str]
    navigation_types: list[str]
    supported_zones: list[ZoneType] | None = None


class PhysicalParameters(Message):
    """Speeds (m/s, rad/s), accelerations (m/s²) and size (m)."""

    minimum_speed: float = Field(ge=0.0)
    maximum_speed: float = Field(ge=0.0)
    minimum_angular_speed: float | None = Field(default=None, ge=0.0)
    maximum_angular_speed: float | None = Field(default=None, ge=0.0)
    maximum_acceleration: float = Field(ge=0.0)
    maximum_deceleration: float
    minimum_height: float
    maximum_height: float
    width: float
    length: float


class MaximumStringLengths(Message):
    """The longest strings the robot takes (0 or left out: no limit)."""

    maximum_message_length: Limit = Field(default=None, ge=0)
    maximum_topic_serial_length: Limit = Field(default=None, ge=0)
    maximum_topic_element_length: Limit = Field(default=None, ge=0)
    maximum_id_length: Limit = Field(default=None, ge=0)
    id_numerical_only: bool | None = None
    maximum_load_id_length: Limit = Field(default=None, ge=0)


class MaximumArrayLengths(Message):
    """The longest lists the robot takes (names as on the wire: ``order.nodes``, ...)."""

    order_nodes: Limit = Field(default=None, ge=0, alias="order.nodes")
    order_edges: Limit = Field(default=None, ge=0, alias="order.edges")
    node_actions: Limit = Field(default=None, ge=0, alias="node.actions")
    edge_actions: Limit = Field(default=None, ge=0, alias="edge.actions")
    actions_parameters: Limit = Field(default=None, ge=0, alias="actions.actionsParameters")
    instant_actions: Limit = Field(default=None, ge=0, alias="instantActions")
    trajectory_knot_vector: Limit = Field(default=None, ge=0, alias="trajectory.knotVector")
    trajectory_control_points: Limit = Field(default=None, ge=0, alias="trajectory.controlPoints")
    zone_set_zones: Limit = Field(default=None, ge=0, alias="zoneSet.zones")
    state_node_states: Limit = Field(default=None, ge=0, alias="state.nodeStates")
    state_edge_states: Limit = Field(default=None, ge=0, alias="state.edgeStates")
    state_loads: Limit = Field(default=None, ge=0, alias="state.loads")
    state_action_states: Limit = Field(default=None, ge=0, alias="state.actionStates")
    state_instant_action_states: Limit = Field(
        default=None, ge=0, alias="state.instantActionStates"
    )
    state_zone_action_states: Limit = Field(default=None, ge=0, alias="state.zoneActionStates")
    state_errors: Limit = Field(default=None, ge=0, alias="state.errors")
    state_information: Limit = Field(default=None, ge=0, alias="state.information")
    error_error_references: Limit = Field(default=None, ge=0, alias="error.errorReferences")
    information_info_references: Limit = Field(
        default=None, ge=0, alias="information.infoReferences"
    )


class Timing(Message):
    """How often the robot takes orders and sends its state and visualization (seconds)."""

    minimum_order_interval: float = Field(ge=0.0)
    minimum_state_interval: float = Field(ge=0.0)
    default_state_interval: float | None = Field(default=None, ge=0.0)
    visualization_interval: float | None = Field(default=None, ge=0.0)


class ProtocolLimits(Message):
    """The protocol's limits the robot keeps."""

    maximum_string_lengths: MaximumStringLengths
    maximum_array_lengths: MaximumArrayLengths
    timing: Timing


class OptionalParameter(Message):
    """An optional field the robot supports or requires (e.g.
    ``order.nodes.nodePosition.allowedDeviationTheta``)."""

    parameter: str
    support: Literal["SUPPORTED", "REQUIRED"]
    description: str | None = None


class ActionParameterSpec(Message):
    """A parameter an action takes."""

    key: str
    value_data_type: Literal["BOOL", "NUMBER", "INTEGER", "STRING", "OBJECT", "ARRAY"]
    description: str | None = None
    is_optional: bool | None = None


class MobileRobotAction(Message):
    """An action the robot can do, where (instantly, on nodes, on edges, in ACTION zones),
    with which blocking types, and whether ``startPause`` pauses it and ``cancelOrder``
    cancels it."""

    action_type: str
    action_description: str | None = None
    action_scopes: list[Literal["INSTANT", "NODE", "EDGE", "ZONE"]]
    action_parameters: list[ActionParameterSpec] | None = None
    action_result: str | None = None
    blocking_types: list[BlockingType] | None = None
    pause_allowed: bool
    cancel_allowed: bool


class ProtocolFeatures(Message):
    """Optional fields and actions the robot supports."""

    optional_parameters: list[OptionalParameter]
    mobile_robot_actions: list[MobileRobotAction]


class WheelPosition(v2_1_factsheet.WheelPosition):
    """Where a wheel sits (metres, radians), as in 2.1."""

    model_config = STRICT


class WheelDefinition(Message):
    """One wheel (type extensible: DRIVE, CASTER, FIXED, MECANUM, ...)."""

    type: str
    is_active_driven: bool
    is_active_steered: bool
    position: WheelPosition
    diameter: float
    width: float
    center_displacement: float | None = None
    constraints: str | None = None


class Envelope2d(Message):
    """The robot's outline in the plane (a closed simple polygon), e.g. unloaded or loaded."""

    envelope2d_id: str = Field(alias="envelope2dId")
    vertices: list[Vertex]
    description: str | None = None


class Envelope3d(Message):
    """The robot's outline in space, in ``format`` (e.g. DXF), given or to download."""

    envelope3d_id: str = Field(alias="envelope3dId")
    format: str
    data: dict[str, object] | None = None
    url: str | None = None
    description: str | None = None


class MobileRobotGeometry(Message):
    """Wheels and outlines."""

    wheel_definitions: list[WheelDefinition] | None = None
    envelopes2d: list[Envelope2d] | None = Field(default=None, alias="envelopes2d")
    envelopes3d: list[Envelope3d] | None = Field(default=None, alias="envelopes3d")


class LoadDimensions(v2_1_state.LoadDimensions):
    """A load set's size (metres), as 2.1's load dimensions (here without bounds)."""

    model_config = STRICT


class LoadSet(Message):
    """A kind of load the robot handles, and the limits that come with it (kg, m, rad, m/s,
    m/s², s)."""

    set_name: str
    load_type: str
    load_positions: list[str] | None = None
    bounding_box_reference: BoundingBoxReference | None = None
    load_dimensions: LoadDimensions | None = None
    maximum_weight: float | None = Field(default=None, ge=0.0)
    minimum_loadhandling_height: float | None = Field(default=None, ge=0.0)
    maximum_loadhandling_height: float | None = Field(default=None, ge=0.0)
    minimum_loadhandling_depth: float | None = None
    maximum_loadhandling_depth: float | None = None
    minimum_loadhandling_tilt: float | None = None
    maximum_loadhandling_tilt: float | None = None
    maximum_speed: float | None = Field(default=None, ge=0.0)
    maximum_acceleration: float | None = Field(default=None, ge=0.0)
    maximum_deceleration: float | None = None
    pick_time: float | None = Field(default=None, ge=0.0)
    drop_time: float | None = Field(default=None, ge=0.0)
    description: str | None = None


class LoadSpecification(Message):
    """The load positions (values of ``state.loads[].loadPosition`` and of the ``lhd`` action
    parameter; none: no load handling device) and load sets."""

    load_positions: list[str] | None = None
    load_sets: list[LoadSet] | None = None


class VersionInfo(Message):
    """A software or hardware version (e.g. ``softwareVersion``: ``v1.03.2``)."""

    key: str
    value: str


class Network(Message):
    """The robot's network settings (fixed while it runs)."""

    dns_servers: list[str] | None = None
    ntp_servers: list[str] | None = None
    local_ip_address: str | None = None
    netmask: str | None = None
    default_gateway: str | None = None


class BatteryCharging(Message):
    """Charging levels (percent) and the least charging time (s); at or below
    ``criticalLowChargingLevel`` the master should send the robot only to a charger."""

    critical_low_charging_level: float | None = Field(default=None, ge=0.0, le=100.0)
    minimum_desired_charging_level: float | None = Field(default=None, ge=0.0, le=100.0)
    maximum_desired_charging_level: float | None = Field(default=None, ge=0.0, le=100.0)
    minimum_charging_time: float | None = Field(default=None, ge=0.0)


class MobileRobotConfiguration(Message):
    """Versions, network and charging configuration."""

    versions: list[VersionInfo] | None = None
    network: Network | None = None
    battery_charging: BatteryCharging | None = None


class Factsheet(Header):
    """A mobile robot's factsheet (3.0 requires its header)."""

    type_specification: TypeSpecification
    physical_parameters: PhysicalParameters
    protocol_limits: ProtocolLimits
    protocol_features: ProtocolFeatures
    mobile_robot_geometry: MobileRobotGeometry
    load_specification: LoadSpecification
    mobile_robot_configuration: MobileRobotConfiguration | None = None
