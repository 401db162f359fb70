"""``instantActions`` in 3.0: actions for the mobile robot to do now, outside any order (e.g.
``startPause``, ``cancelOrder``, ``stateRequest``, ``enableZoneSet``); their states come back in
``state.instantActionStates``, kept until ``clearInstantActions`` (6.2.1, 6.6.9)."""

from __future__ import annotations

from typing import Literal

from agvtwin.adapters.vda5050.v3_0 import Header, Message
from agvtwin.adapters.vda5050.v3_0.order import ActionParameter


class InstantAction(Message):
    """An action to do at once: its blocking type is always NONE, and it has no ``retriable``."""

    action_type: str
    action_id: str
    action_descriptor: str | None = None
    blocking_type: Literal["NONE"]
    action_parameters: list[ActionParameter] | None = None


class InstantActions(Header):
    """The actions, in order."""

    actions: list[InstantAction]
