"""``order`` in 2.0: as 2.1, but edges have no corridor, ``orientationType`` is GLOBAL or
TANGENTIAL, and a node's ``allowedDeviationTheta`` lies in [0, pi]."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from agvtwin.adapters.vda5050.common import Header
from agvtwin.adapters.vda5050.v2_1 import order as v2_1
from agvtwin.adapters.vda5050.v2_1.order import Action, ActionParameter, BlockingType, ControlPoint

__all__ = ["Action", "ActionParameter", "BlockingType", "ControlPoint", "Edge", "Node",
           "NodePosition", "Order", "Trajectory"]  # fmt: skip


class NodePosition(v2_1.NodePosition):
    """Where a node lies on a map."""

    allowed_deviation_theta: float | None = Field(default=None, ge=0.0, le=3.141592654)


class Node(v2_1.Node):
    """A point of the order."""

    node_position: NodePosition | None = None


class Trajectory(v2_1.Trajectory):
    """A NURBS curve (2.0 sets no least degree)."""

    degree: int


class Edge(v2_1.Edge):
    """A connection between two nodes (2.0 has no corridors)."""

    orientation_type: Literal["GLOBAL", "TANGENTIAL"] | None = None
    trajectory: Trajectory | None = None
    corridor: v2_1.Corridor | None = Field(default=None, exclude=True)  # read, never written


class Order(Header):
    """An order or an update of one (same ``orderId``, ``orderUpdateId`` + 1)."""

    order_id: str
    order_update_id: int = Field(ge=0)
    zone_set_id: str | None = None
    nodes: list[Node]
    edges: list[Edge]
