"""``connection`` in 3.0: whether a mobile robot is on line (sent retained, QoS 1; the broker
sends the last will, CONNECTION_BROKEN, when the robot's connection breaks; HIBERNATING: still
connected, but sending no states until ``stopHibernation``) (6.5, 7.7)."""

from __future__ import annotations

from typing import Literal

from agvtwin.adapters.vda5050.v3_0 import Header

ConnectionState = Literal["ONLINE", "OFFLINE", "HIBERNATING", "CONNECTION_BROKEN"]


class Connection(Header):
    """The mobile robot's connection state."""

    connection_state: ConnectionState
