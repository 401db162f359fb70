"""``connection``: whether an AGV is on line (sent retained; the broker sends the last will,
CONNECTIONBROKEN, when the AGV's connection breaks)."""

from __future__ import annotations

from typing import Literal

from agvtwin.adapters.vda5050.common import Header

ConnectionState = Literal["ONLINE", "OFFLINE", "CONNECTIONBROKEN"]


class Connection(Header):
    """The AGV's connection state."""

    connection_state: ConnectionState
