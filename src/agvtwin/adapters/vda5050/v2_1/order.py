"""``order``: nodes and edges for an AGV to travel, the part it may drive now released (the
base), the rest not yet (the horizon), with the actions on them."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from agvtwin.adapters.vda5050.common import Header, Message

BlockingType = Literal["NONE", "SOFT", "HARD"]


class ActionParameter(Message):
    """A key and its value (a number, string, boolean, list or object)."""

    key: str
    value: float | bool | str | list[object] | dict[str, object]


class Action(Message):
    """Something for the AGV to do (on a node, an edge, or at once)."""

    action_type: str
    action_id: str
    action_description: str | None = None
    blocking_type: BlockingType
    action_parameters: list[ActionParameter] | None = None


class NodePosition(Message):
    """Where a node lies on a map (metres, radians; ``mapId`` names the map)."""

    x: float
    y: float
    theta: float | None = Field(default=None, ge=-3.14159265359, le=3.14159265359)
    allowed_deviation_xy: float | None = Field(default=None, ge=0, alias="allowedDeviationXY")
    allowed_deviation_theta: float | None = Field(default=None, ge=-3.141592654, le=3.141592654)
    map_id: str
    map_description: str | None = None


class Node(Message):
    """A point of the order; ``sequenceId`` counts nodes and edges along the order."""

    node_id: str
    sequence_id: int = Field(ge=0)
    node_description: str | None = None
    released: bool
    node_position: NodePosition | None = None
    actions: list[Action] = Field(default_factory=list)


class ControlPoint(Message):
    """A NURBS control point."""

    x: float
    y: float
    weight: float | None = Field(default=None, ge=0)


class Trajectory(Message):
    """A NURBS curve the AGV is to follow along an edge."""

    degree: int = Field(ge=1)
    knot_vector: list[float]
    control_points: list[ControlPoint]


class Corridor(Message):
    """How far the AGV may leave the edge to either side (2.1)."""

    left_width: float = Field(ge=0)
    right_width: float = Field(ge=0)
    corridor_ref_point: Literal["KINEMATICCENTER", "CONTOUR"] | None = None


class Edge(Message):
    """A connection from ``startNodeId`` to ``endNodeId``."""

    edge_id: str
    sequence_id: int = Field(ge=0)
    edge_description: str | None = None
    released: bool
    start_node_id: str
    end_node_id: str
    max_speed: float | None = None
    max_height: float | None = None
    min_height: float | None = None
    orientation: float | None = Field(default=None, ge=-3.14159265359, le=3.14159265359)
    orientation_type: str | None = None
    direction: str | None = None
    rotation_allowed: bool | None = None
    max_rotation_speed: float | None = None
    length: float | None = None
    trajectory: Trajectory | None = None
    corridor: Corridor | None = None
    actions: list[Action] = Field(default_factory=list)


class Order(Header):
    """An order or an update of one (same ``orderId``, ``orderUpdateId`` + 1)."""

    order_id: str
    order_update_id: int = Field(ge=0)
    zone_set_id: str | None = None
    nodes: list[Node]
    edges: list[Edge]
