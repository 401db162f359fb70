"""``factsheet``: what an AGV is and can do: its type, physical parameters (speeds, size), the
protocol's limits it keeps (e.g. the most nodes an order may hold), the features and actions
it supports, its geometry and loads."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from agvtwin.adapters.vda5050.common import Message


class TypeSpecification(Message):
    """The AGV's series, kinematics and class."""

    series_name: str
    series_description: str | None = None
    agv_kinematic: Literal["DIFF", "OMNI", "THREEWHEEL"]
    agv_class: Literal["FORKLIFT", "CONVEYOR", "TUGGER", "CARRIER"]
    max_load_mass: float = Field(ge=0)
    localization_types: list[Literal["NATURAL", "REFLECTOR", "RFID", "DMC", "SPOT", "GRID"]]
    navigation_types: list[Literal["PHYSICAL_LINE_GUIDED", "VIRTUAL_LINE_GUIDED", "AUTONOMOUS"]]


class PhysicalParameters(Message):
    """Speeds (m/s), accelerations (m/s²) and size (m)."""

    speed_min: float
    speed_max: float
    acceleration_max: float
    deceleration_max: float
    height_min: float | None = None
    height_max: float
    width: float
    length: float


class MaxStringLens(Message):
    """The longest strings the AGV takes."""

    msg_len: int | None = None
    topic_serial_len: int | None = None
    topic_elem_len: int | None = None
    id_len: int | None = None
    id_numerical_only: bool | None = None
    enum_len: int | None = None
    load_id_len: int | None = None


class MaxArrayLens(Message):
    """The longest lists the AGV takes (names as on the wire: ``order.nodes``, ...)."""

    order_nodes: int | None = Field(default=None, alias="order.nodes")
    order_edges: int | None = Field(default=None, alias="order.edges")
    node_actions: int | None = Field(default=None, alias="node.actions")
    edge_actions: int | None = Field(default=None, alias="edge.actions")
    actions_parameters: int | None = Field(default=None, alias="actions.actionsParameters")
    instant_actions: int | None = Field(default=None, alias="instantActions")
    trajectory_knot_vector: int | None = Field(default=None, alias="trajectory.knotVector")
    trajectory_control_points: int | None = Field(default=None, alias="trajectory.controlPoints")
    state_node_states: int | None = Field(default=None, alias="state.nodeStates")
    state_edge_states: int | None = Field(default=None, alias="state.edgeStates")
    state_loads: int | None = Field(default=None, alias="state.loads")
    state_action_states: int | None = Field(default=None, alias="state.actionStates")
    state_errors: int | None = Field(default=None, alias="state.errors")
    state_information: int | None = Field(default=None, alias="state.information")
    error_error_references: int | None = Field(default=None, alias="error.errorReferences")
    information_info_references: int | None = Field(
        default=None, alias="information.infoReferences"
    )


class Timing(Message):
    """How often the AGV takes orders and sends its state (seconds)."""

    min_order_interval: float
    min_state_interval: float
    default_state_interval: float | None = None
    visualization_interval: float | None = None


class ProtocolLimits(Message):
    """The protocol's limits the AGV keeps."""

    max_string_lens: MaxStringLens
    max_array_lens: MaxArrayLens
    timing: Timing


class OptionalParameter(Message):
    """An optional field the AGV supports or requires."""

    parameter: str
    support: Literal["SUPPORTED", "REQUIRED"]


class ActionParameterSpec(Message):
    """A parameter an action takes."""

    key: str
    value_data_type: Literal["BOOL", "NUMBER", "INTEGER", "FLOAT", "STRING", "OBJECT", "ARRAY"]
    is_optional: bool | None = None


class AgvAction(Message):
    """An action the AGV can do, and where (instantly, on nodes, on edges). (The schema's
    ``blockingTypes`` is left out: as published it accepts no list.)"""

    action_type: str
    action_description: str | None = None
    action_scopes: list[Literal["INSTANT", "NODE", "EDGE"]]
    action_parameters: list[ActionParameterSpec] | None = None
    result_description: str | None = None


class ProtocolFeatures(Message):
    """Optional fields and actions the AGV supports."""

    optional_parameters: list[OptionalParameter]
    agv_actions: list[AgvAction]


class WheelPosition(Message):
    """Where a wheel sits (metres, radians)."""

    x: float
    y: float
    theta: float | None = None


class WheelDefinition(Message):
    """One wheel."""

    type: Literal["DRIVE", "CASTER", "FIXED", "MECANUM"]
    is_active_driven: bool
    is_active_steered: bool
    position: WheelPosition
    diameter: float
    width: float
    center_displacement: float | None = None
    constraints: str | None = None


class Point(Message):
    """A polygon's corner (metres)."""

    x: float
    y: float


class Envelope2d(Message):
    """The AGV's outline in the plane."""

    set: str
    polygon_points: list[Point]


class Envelope3d(Message):
    """The AGV's outline in space."""

    set: str
    format: str
    data: dict[str, object] | None = None
    url: str | None = None


class AgvGeometry(Message):
    """Wheels and outlines."""

    wheel_definitions: list[WheelDefinition] | None = None
    envelopes2d: list[Envelope2d] | None = Field(default=None, alias="envelopes2d")
    envelopes3d: list[Envelope3d] | None = Field(default=None, alias="envelopes3d")


class LoadSet(Message):
    """A kind of load the AGV handles."""

    set_name: str
    load_type: str
    load_positions: list[str] | None = None
    max_weight: float | None = None
    pick_time: float | None = None
    drop_time: float | None = None


class LoadSpecification(Message):
    """The loads the AGV handles."""

    load_positions: list[str] | None = None
    load_sets: list[LoadSet] | None = None


class Factsheet(Message):
    """An AGV's factsheet (in 2.1 the header id and timestamp are optional)."""

    header_id: int | None = Field(default=None, ge=0)
    timestamp: str | None = None
    version: str
    manufacturer: str
    serial_number: str
    type_specification: TypeSpecification
    physical_parameters: PhysicalParameters
    protocol_limits: ProtocolLimits
    protocol_features: ProtocolFeatures
    agv_geometry: AgvGeometry
    load_specification: LoadSpecification
