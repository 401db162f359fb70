"""``visualization`` in 3.0: the mobile robot's position, velocity and planned paths at a
higher rate than its state, for display only; ``referenceStateHeaderId`` names the state they
go with (6.7, 7.9). The position and path objects are the state's."""

from __future__ import annotations

from pydantic import Field

from agvtwin.adapters.vda5050.v2_1 import visualization as v2_1
from agvtwin.adapters.vda5050.v3_0 import STRICT, Header, Message
from agvtwin.adapters.vda5050.v3_0.order import PI, Trajectory


class MobileRobotPosition(Message):
    """Where the mobile robot is (metres, radians, on map ``mapId``); ``localized`` false: the
    position cannot be trusted and the robot does not drive on (it reports a FATAL
    ``LOCALIZATION_ERROR``)."""

    x: float
    y: float
    theta: float = Field(ge=-PI, le=PI)
    map_id: str
    localized: bool
    localization_score: float | None = Field(default=None, ge=0.0, le=1.0)
    deviation_range: float | None = Field(default=None, ge=0.0)


class Velocity(v2_1.Velocity):
    """The mobile robot's velocity in its own frame (m/s, rad/s), as in 2.1."""

    model_config = STRICT


class PlannedPath(Message):
    """The path a freely navigating robot plans within its order, as a NURBS, and the order's
    nodes it passes on it (6.8)."""

    trajectory: Trajectory
    traversed_nodes: list[str] | None = None


class Waypoint(Message):
    """An end of a segment of the intermediate path, with the time the robot expects to be
    there (``eta``, ISO 8601 UTC)."""

    x: float
    y: float
    theta: float | None = Field(default=None, ge=-PI, le=PI)
    eta: str


class IntermediatePath(Message):
    """The next few metres the robot can see, as a polyline from its position (6.8)."""

    polyline: list[Waypoint]


class Visualization(Header):
    """Position, velocity and paths of the state ``referenceStateHeaderId``."""

    reference_state_header_id: int
    planned_path: PlannedPath | None = None
    intermediate_path: IntermediatePath | None = None
    mobile_robot_position: MobileRobotPosition | None = None
    velocity: Velocity | None = None
