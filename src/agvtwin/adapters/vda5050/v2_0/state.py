"""``state`` in 2.0: as 2.1, but actions may be PAUSED, the battery's health is a whole
number, node positions repeat their deviations, edge trajectories need no degree, and there
are no maps and no error hints."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from agvtwin.adapters.vda5050.common import Message
from agvtwin.adapters.vda5050.v2_1 import state as v2_1
from agvtwin.adapters.vda5050.v2_1.order import ControlPoint
from agvtwin.adapters.vda5050.v2_1.state import (
    BatteryState as BatteryState21,
)
from agvtwin.adapters.vda5050.v2_1.state import (
    Information,
    Load,
    OperatingMode,
    Reference,
    SafetyState,
)
from agvtwin.adapters.vda5050.v2_1.visualization import AgvPosition, Velocity

__all__ = ["ActionState", "AgvPosition", "BatteryState", "EdgeState", "Error", "Information",
           "Load", "NodeState", "OperatingMode", "Reference", "SafetyState", "State",
           "Velocity"]  # fmt: skip

ActionStatus = Literal["WAITING", "INITIALIZING", "RUNNING", "PAUSED", "FINISHED", "FAILED"]


class StatePosition(v2_1.StatePosition):
    """A node's position as the state repeats it."""

    allowed_deviation_xy: float | None = Field(default=None, alias="allowedDeviationXY")
    allowed_deviation_theta: float | None = None
    map_description: str | None = None


class NodeState(v2_1.NodeState):
    """A node of the order the AGV has not passed yet."""

    node_position: StatePosition | None = None


class Trajectory(Message):
    """A NURBS curve as the state repeats it (the degree may be left out)."""

    degree: float | None = Field(default=None, ge=1)
    knot_vector: list[float]
    control_points: list[ControlPoint]


class EdgeState(v2_1.EdgeState):
    """An edge of the order the AGV has not finished yet."""

    trajectory: Trajectory | None = None  # type: ignore[assignment]


class ActionState(v2_1.ActionState):
    """Where an action stands (2.0 also has PAUSED)."""

    action_status: ActionStatus  # type: ignore[assignment]


class BatteryState(BatteryState21):
    """The battery (health a whole number of percent)."""

    battery_health: int | None = Field(default=None, ge=0, le=100)


class Error(v2_1.Error):
    """An error (2.0 has no hints)."""

    error_hint: str | None = Field(default=None, exclude=True)  # read, never written


class State(v2_1.State):
    """An AGV's state (2.0 has no maps)."""

    maps: list[v2_1.MapState] | None = Field(default=None, exclude=True)  # read, never written
    node_states: list[NodeState]  # type: ignore[assignment]
    edge_states: list[EdgeState]  # type: ignore[assignment]
    action_states: list[ActionState]  # type: ignore[assignment]
    battery_state: BatteryState
    errors: list[Error]  # type: ignore[assignment]
    information: list[Information] | None = None
    loads: list[Load] | None = None
