"""``instantActions``: actions for the AGV to do now, outside any order."""

from __future__ import annotations

from agvtwin.adapters.vda5050.common import Header
from agvtwin.adapters.vda5050.v2_1.order import Action


class InstantActions(Header):
    """The actions, in order (e.g. ``startPause``, ``cancelOrder``, ``stateRequest``)."""

    actions: list[Action]
