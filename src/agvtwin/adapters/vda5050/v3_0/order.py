"""``order`` in 3.0: nodes and edges for a mobile robot to travel, the part it may drive now
released (the base), the rest not yet (the horizon), with the actions on them. Edge ``n``
joins the nodes of sequence ids ``n-1`` and ``n+1`` (3.0 edges name no start and end node)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from agvtwin.adapters.vda5050.v3_0 import Header, Message

BlockingType = Literal["NONE", "SOFT", "SINGLE", "HARD"]
"""NONE: drive and run other actions; SINGLE: drive, no other action; SOFT: other actions, no
driving; HARD: nothing else (6.2.2)."""

PI = 3.14159265359
Knot = Annotated[float, Field(ge=0.0, le=1.0)]


class ActionParameter(Message):
    """A key and its value (a boolean, integer, number, string, list or object; 3.0 lists
    integers apart, so ``3`` stays ``3`` on the wire)."""

    key: str
    value: bool | int | float | str | list[object] | dict[str, object]


class Action(Message):
    """Something for the mobile robot to do on a node or an edge; ``retriable``: it may go to
    RETRIABLE instead of FAILED, to be retried or skipped by instant action."""

    action_type: str
    action_id: str
    action_descriptor: str | None = None
    blocking_type: BlockingType
    action_parameters: list[ActionParameter] | None = None
    retriable: bool | None = None


class AllowedDeviationXY(Message):
    """The ellipse around a node's position its control point has to reach for the node to
    count as traversed (metres, the major axis ``theta`` radians from the x axis)."""

    a: float = Field(ge=0)
    b: float = Field(ge=0)
    theta: float = Field(ge=-1.570796327, le=1.570796327)


class NodePosition(Message):
    """Where a node lies on map ``mapId`` (metres, radians)."""

    x: float
    y: float
    theta: float | None = Field(default=None, ge=-PI, le=PI)
    allowed_deviation_xy: AllowedDeviationXY | None = Field(
        default=None, alias="allowedDeviationXY"
    )
    allowed_deviation_theta: float | None = Field(default=None, ge=0.0, le=3.141592654)
    map_id: str


class Node(Message):
    """A point of the order; ``sequenceId`` counts nodes and edges along the order (nodes even,
    edges odd); ``actions`` is required, empty if none."""

    node_id: str
    sequence_id: int = Field(ge=0)
    node_descriptor: str | None = None
    released: bool
    node_position: NodePosition | None = None
    actions: list[Action]


class ControlPoint(Message):
    """A NURBS control point (``weight`` 1 if left out)."""

    x: float
    y: float
    weight: float | None = None


class Trajectory(Message):
    """A NURBS curve along an edge (``degree`` 1 and uniform knots if left out)."""

    degree: int | None = Field(default=None, ge=1)
    knot_vector: list[Knot] | None = None
    control_points: list[ControlPoint]


class Corridor(Message):
    """How far the mobile robot may leave the edge's trajectory to either side; with
    ``releaseRequired`` only once the master grants an edge request, and ``releaseLossBehavior``
    (STOP or RETURN) when that grant is revoked or expires (6.1.5, 6.6.10)."""

    left_width: float = Field(ge=0)
    right_width: float = Field(ge=0)
    corridor_reference_point: Literal["KINEMATIC_CENTER", "CONTOUR"] | None = None
    release_required: bool | None = None
    release_loss_behavior: Literal["STOP", "RETURN"] | None = None


class Edge(Message):
    """A directed connection between the nodes before and after it in the order."""

    edge_id: str
    sequence_id: int = Field(ge=0)
    edge_descriptor: str | None = None
    released: bool
    maximum_speed: float | None = None
    maximum_mobile_robot_height: float | None = None
    minimum_load_handling_device_height: float | None = None
    orientation: float | None = Field(default=None, ge=-PI, le=PI)
    orientation_type: Literal["GLOBAL", "TANGENTIAL"] | None = None
    direction: str | None = None
    reach_orientation_before_entering: bool | None = None
    max_rotation_speed: float | None = None
    trajectory: Trajectory | None = None
    length: float | None = None
    corridor: Corridor | None = None
    actions: list[Action]


class Order(Header):
    """An order or an update of one (same ``orderId``, ``orderUpdateId`` + 1)."""

    order_id: str
    order_update_id: int = Field(ge=0)
    order_description: str | None = None
    nodes: list[Node]
    edges: list[Edge]
