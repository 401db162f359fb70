"""``visualization``: the AGV's position and velocity at a higher rate than its state, for
display only."""

from __future__ import annotations

from pydantic import Field

from agvtwin.adapters.vda5050.common import Message


class AgvPosition(Message):
    """Where the AGV is (metres, radians, on map ``mapId``)."""

    x: float
    y: float
    theta: float
    map_id: str
    map_description: str | None = None
    position_initialized: bool
    localization_score: float | None = Field(default=None, ge=0.0, le=1.0)
    deviation_range: float | None = None


class Velocity(Message):
    """The AGV's velocity in its own frame (m/s, rad/s)."""

    vx: float | None = None
    vy: float | None = None
    omega: float | None = None


class Visualization(Message):
    """Position and velocity (every field optional: the schema requires none)."""

    header_id: int | None = Field(default=None, ge=0)
    timestamp: str | None = None
    version: str | None = None
    manufacturer: str | None = None
    serial_number: str | None = None
    agv_position: AgvPosition | None = None
    velocity: Velocity | None = None
