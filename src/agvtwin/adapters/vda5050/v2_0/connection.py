"""``connection`` in 2.0: as in 2.1."""

from agvtwin.adapters.vda5050.v2_1.connection import Connection, ConnectionState

__all__ = ["Connection", "ConnectionState"]
