"""``state``: what an AGV reports, on every change and at least every 30 s: its order's
progress (the nodes and edges still to go, the actions' states), position, battery,
errors and safety."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from agvtwin.adapters.vda5050.common import Header, Message
from agvtwin.adapters.vda5050.v2_1.order import Trajectory
from agvtwin.adapters.vda5050.v2_1.visualization import AgvPosition, Velocity

ActionStatus = Literal["WAITING", "INITIALIZING", "RUNNING", "FINISHED", "FAILED"]
OperatingMode = Literal["AUTOMATIC", "SEMIAUTOMATIC", "MANUAL", "SERVICE", "TEACHIN"]


class MapState(Message):
    """A map the AGV has (2.1)."""

    map_id: str
    map_version: str
    map_description: str | None = None
    map_status: Literal["ENABLED", "DISABLED"]


class StatePosition(Message):
    """A node's position as the state repeats it."""

    x: float
    y: float
    theta: float | None = None
    map_id: str


class NodeState(Message):
    """A node of the order the AGV has not passed yet."""

    node_id: str
    sequence_id: int
    node_description: str | None = None
    released: bool
    node_position: StatePosition | None = None


class EdgeState(Message):
    """An edge of the order the AGV has not finished yet."""

    edge_id: str
    sequence_id: int
    edge_description: str | None = None
    released: bool
    trajectory: Trajectory | None = None


class ActionState(Message):
    """Where an action stands."""

    action_id: str
    action_type: str | None = None
    action_description: str | None = None
    action_status: ActionStatus
    result_description: str | None = None


class BatteryState(Message):
    """The battery: ``batteryCharge`` in percent."""

    battery_charge: float
    battery_voltage: float | None = None
    battery_health: float | None = Field(default=None, ge=0, le=100)
    charging: bool
    reach: float | None = Field(default=None, ge=0)


class Reference(Message):
    """What an error or information is about (e.g. ``orderId``: the order)."""

    reference_key: str
    reference_value: str


class Error(Message):
    """An error: a WARNING, or FATAL (the AGV cannot go on)."""

    error_type: str
    error_references: list[Reference] | None = None
    error_description: str | None = None
    error_hint: str | None = None
    error_level: Literal["WARNING", "FATAL"]


class Information(Message):
    """Information, for display."""

    info_type: str
    info_references: list[Reference] | None = None
    info_description: str | None = None
    info_level: Literal["INFO", "DEBUG"]


class BoundingBoxReference(Message):
    """A load's reference point."""

    x: float
    y: float
    z: float
    theta: float | None = None


class LoadDimensions(Message):
    """A load's size (metres)."""

    length: float
    width: float
    height: float | None = None


class Load(Message):
    """A load the AGV carries."""

    load_id: str | None = None
    load_type: str | None = None
    load_position: str | None = None
    bounding_box_reference: BoundingBoxReference | None = None
    load_dimensions: LoadDimensions | None = None
    weight: float | None = Field(default=None, ge=0)


class SafetyState(Message):
    """The emergency stop and whether a protective field is violated."""

    e_stop: Literal["AUTOACK", "MANUAL", "REMOTE", "NONE"]
    field_violation: bool


class State(Header):
    """An AGV's state."""

    maps: list[MapState] | None = None
    order_id: str
    order_update_id: int
    zone_set_id: str | None = None
    last_node_id: str
    last_node_sequence_id: int
    driving: bool
    paused: bool | None = None
    new_base_request: bool | None = None
    distance_since_last_node: float | None = None
    operating_mode: OperatingMode
    node_states: list[NodeState]
    edge_states: list[EdgeState]
    agv_position: AgvPosition | None = None
    velocity: Velocity | None = None
    loads: list[Load] | None = None
    action_states: list[ActionState]
    battery_state: BatteryState
    errors: list[Error]
    information: list[Information] | None = None
    safety_state: SafetyState
