"""``zoneSet``: the zones the master defines on one map, sent to a mobile robot, which keeps
them DISABLED until the instant action ``enableZoneSet`` (6.4, 7.6; how RELEASE zones are
asked for and granted is summed up in ``agvtwin.adapters.vda5050.v3_0``).

A zone is a simple polygon (at least three vertices, counter-clockwise, in the project's
coordinates). Contour-based zones (any part of the robot or its load inside counts): BLOCKED
(never enter), LINE_GUIDED (follow edge trajectories only), RELEASE (enter only when granted),
COORDINATED_REPLANNING (change path only when granted), SPEED_LIMIT, ACTION (actions on entry,
during, on exit). Kinematic-center zones: PRIORITY and PENALTY (path preferences), DIRECTED and
BIDIRECTED (directions of travel) (6.4.1). Each type's own fields are required for it (as the
schema's conditions say) and meaningless for the others."""

from __future__ import annotations

from typing import Literal, Self

from pydantic import Field, model_validator

from agvtwin.adapters.vda5050.v3_0 import Header, Message
from agvtwin.adapters.vda5050.v3_0.order import ActionParameter, BlockingType

ZoneType = Literal[
    "BLOCKED",
    "LINE_GUIDED",
    "RELEASE",
    "COORDINATED_REPLANNING",
    "SPEED_LIMIT",
    "ACTION",
    "PRIORITY",
    "PENALTY",
    "DIRECTED",
    "BIDIRECTED",
]

REQUIRED_BY_TYPE: dict[str, tuple[str, ...]] = {
    "RELEASE": ("release_loss_behavior",),
    "SPEED_LIMIT": ("maximum_speed",),
    "ACTION": ("entry_actions", "during_actions", "exit_actions"),
    "PRIORITY": ("priority_factor",),
    "PENALTY": ("penalty_factor",),
    "DIRECTED": ("direction", "directed_limitation"),
    "BIDIRECTED": ("direction", "bidirected_limitation"),
}
"""The fields each zone type needs besides the common ones."""


class Vertex(Message):
    """A corner of a polygon (metres)."""

    x: float
    y: float


class ZoneAction(Message):
    """An action of an ACTION zone: an action without an ``actionId`` (the robot makes one up
    and reports it in ``state.zoneActionStates``)."""

    action_type: str
    action_descriptor: str | None = None
    blocking_type: BlockingType
    action_parameters: list[ActionParameter] | None = None
    retriable: bool | None = None


class Zone(Message):
    """A zone: its type, polygon, and the fields of its type. ``releaseLossBehavior`` (RELEASE):
    what a robot inside does when its grant is revoked or expires (STOP and report
    ``RELEASE_LOST``, CONTINUE its path, or EVACUATE the zone); ``maximumSpeed`` (SPEED_LIMIT,
    m/s, reached on entry); ``priorityFactor``/``penaltyFactor`` in [0, 1]; ``direction`` (rad)
    with how strictly it holds (DIRECTED: SOFT, RESTRICTED, STRICT; BIDIRECTED: SOFT,
    RESTRICTED)."""

    zone_id: str
    zone_type: ZoneType
    zone_descriptor: str | None = None
    vertices: list[Vertex] = Field(min_length=3)
    release_loss_behavior: Literal["STOP", "CONTINUE", "EVACUATE"] | None = None
    maximum_speed: float | None = None
    entry_actions: list[ZoneAction] | None = None
    during_actions: list[ZoneAction] | None = None
    exit_actions: list[ZoneAction] | None = None
    priority_factor: float | None = Field(default=None, ge=0.0, le=1.0)
    penalty_factor: float | None = Field(default=None, ge=0.0, le=1.0)
    direction: float | None = None
    directed_limitation: Literal["SOFT", "RESTRICTED", "STRICT"] | None = None
    bidirected_limitation: Literal["SOFT", "RESTRICTED"] | None = None

    @model_validator(mode="after")
    def _has_the_fields_of_its_type(self) -> Self:
        missing = [f for f in REQUIRED_BY_TYPE.get(self.zone_type, ()) if getattr(self, f) is None]
        if missing:
            names = ", ".join(type(self).model_fields[f].alias or f for f in missing)
            raise ValueError(f"a {self.zone_type} zone needs {names}")
        return self


class ZoneSet(Message):
    """The zones of map ``mapId`` under a globally unique ``zoneSetId``; a set's content never
    changes (a changed set gets a new id; a known id sent again is refused by the robot with
    ``DUPLICATE_ZONE_SET``) (6.4.2)."""

    map_id: str
    zone_set_id: str
    zone_set_descriptor: str | None = None
    zones: list[Zone]


class ZoneSetMessage(Header):
    """The ``zoneSet`` message: one zone set for the robot to store (DISABLED)."""

    zone_set: ZoneSet
