"""``state`` in 3.0: what a mobile robot reports, on every change and at least every 30 s: its
order's progress (the nodes and edges still to go, the states of order, instant and zone
actions), position and paths, power supply, loads, the zone and corridor requests it states,
errors and safety (6.6, 7.8)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from agvtwin.adapters.vda5050.v2_1 import state as v2_1
from agvtwin.adapters.vda5050.v3_0 import STRICT, Header, Message
from agvtwin.adapters.vda5050.v3_0.order import PI, Trajectory
from agvtwin.adapters.vda5050.v3_0.visualization import (
    IntermediatePath,
    MobileRobotPosition,
    PlannedPath,
    Velocity,
)

ActionStatus = Literal[
    "WAITING", "INITIALIZING", "RUNNING", "PAUSED", "RETRIABLE", "FINISHED", "FAILED"
]
OperatingMode = Literal[
    "STARTUP", "AUTOMATIC", "SEMIAUTOMATIC", "INTERVENED", "MANUAL", "SERVICE", "TEACH_IN"
]
ErrorLevel = Literal["WARNING", "URGENT", "CRITICAL", "FATAL"]
"""WARNING: goes on; URGENT: goes on, needs attention now; CRITICAL: stopped, takes a new order;
FATAL: stopped, takes no order until someone intervenes (6.6.5.1)."""
RequestStatus = Literal["REQUESTED", "GRANTED", "REVOKED", "EXPIRED"]


class MapState(Message):
    """A map the mobile robot has (at most one version per ``mapId`` ENABLED)."""

    map_id: str
    map_version: str
    map_descriptor: str | None = None
    map_status: Literal["ENABLED", "DISABLED"]


class ZoneSetState(Message):
    """A zone set the mobile robot has, and whether it is the one it uses for map ``mapId``
    (at most one ENABLED per map; a new one is DISABLED until ``enableZoneSet``)."""

    zone_set_id: str
    map_id: str
    zone_set_status: Literal["ENABLED", "DISABLED"]


class StatePosition(Message):
    """A node's position as the state repeats it."""

    x: float
    y: float
    theta: float | None = Field(default=None, ge=-PI, le=PI)
    map_id: str


class NodeState(Message):
    """A node of the order the mobile robot has not passed yet."""

    node_id: str
    sequence_id: int
    node_descriptor: str | None = None
    released: bool
    node_position: StatePosition | None = None


class EdgeState(Message):
    """An edge of the order the mobile robot has not finished yet (``trajectory``: the one
    given in the order or the layout, acknowledged)."""

    edge_id: str
    sequence_id: int
    edge_descriptor: str | None = None
    released: bool
    trajectory: Trajectory | None = None


class BoundingBoxReference(v2_1.BoundingBoxReference):
    """A load's reference point, as in 2.1."""

    model_config = STRICT


class LoadDimensions(Message):
    """A load's size (metres)."""

    length: float = Field(ge=0.0)
    width: float = Field(ge=0.0)
    height: float | None = Field(default=None, ge=0.0)


class Load(Message):
    """A load the mobile robot carries."""

    load_id: str | None = None
    load_type: str | None = None
    load_position: str | None = None
    bounding_box_reference: BoundingBoxReference | None = None
    load_dimensions: LoadDimensions | None = None
    weight: float | None = Field(default=None, ge=0.0)


class ZoneRequest(Message):
    """The robot asks to enter a RELEASE zone (ACCESS) or to take or change its path in a
    COORDINATED_REPLANNING zone (REPLANNING, with that path); the master answers on
    ``responses``, the robot reports the answer in ``requestStatus`` (6.4.3)."""

    request_id: str
    request_type: Literal["ACCESS", "REPLANNING"]
    zone_id: str
    zone_set_id: str
    request_status: RequestStatus
    trajectory: Trajectory | None = None


class EdgeRequest(Message):
    """The robot asks to use the corridor of edge ``edgeId``/``sequenceId`` (6.6.10)."""

    request_id: str
    request_type: Literal["CORRIDOR"]
    edge_id: str
    sequence_id: int
    request_status: RequestStatus


class ActionState(Message):
    """Where an action stands."""

    action_id: str
    action_type: str | None = None
    action_descriptor: str | None = None
    action_status: ActionStatus
    action_result: str | None = None


class PowerSupply(Message):
    """The battery: ``stateOfCharge`` in percent (100 for a robot on permanent power),
    ``range`` in metres."""

    state_of_charge: float = Field(ge=0, le=100)
    battery_voltage: float | None = None
    battery_current: float | None = None
    battery_health: float | None = Field(default=None, ge=0, le=100)
    charging: bool
    range: float | None = Field(default=None, ge=0)


class Reference(v2_1.Reference):
    """What an error or information is about (e.g. ``zoneId``: the zone), as in 2.1."""

    model_config = STRICT


class Translation(Message):
    """A text in the language ``translationKey`` (ISO 639-1)."""

    translation_key: str
    translation_value: str


class Error(Message):
    """An error, at one of four levels (6.6.5)."""

    error_type: str
    error_references: list[Reference] | None = None
    error_description: str | None = None
    error_description_translations: list[Translation] | None = None
    error_hint: str | None = None
    error_hint_translations: list[Translation] | None = None
    error_level: ErrorLevel


class Information(Message):
    """Information, for display and debugging only."""

    info_type: str
    info_references: list[Reference] | None = None
    info_descriptor: str | None = None
    info_level: Literal["INFO", "DEBUG"]


class SafetyState(Message):
    """The emergency stop active (MANUAL, REMOTE or NONE) and whether a protective field is
    violated."""

    active_emergency_stop: Literal["MANUAL", "REMOTE", "NONE"]
    field_violation: bool


class State(Header):
    """A mobile robot's state."""

    maps: list[MapState] | None = None
    zone_sets: list[ZoneSetState] | None = None
    order_id: str
    order_update_id: int
    last_node_id: str
    last_node_sequence_id: int
    node_states: list[NodeState]
    edge_states: list[EdgeState]
    planned_path: PlannedPath | None = None
    intermediate_path: IntermediatePath | None = None
    mobile_robot_position: MobileRobotPosition | None = None
    velocity: Velocity | None = None
    loads: list[Load] | None = None
    driving: bool
    paused: bool | None = None
    new_base_request: bool | None = None
    zone_requests: list[ZoneRequest] | None = None
    edge_requests: list[EdgeRequest] | None = None
    distance_since_last_node: float | None = None
    action_states: list[ActionState]
    instant_action_states: list[ActionState]
    zone_action_states: list[ActionState] | None = None
    power_supply: PowerSupply
    operating_mode: OperatingMode
    errors: list[Error]
    information: list[Information] | None = None
    safety_state: SafetyState
