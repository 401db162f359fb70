"""``responses``: the master's answers to the requests a mobile robot states in its ``state``
(``zoneRequests`` for RELEASE and COORDINATED_REPLANNING zones, ``edgeRequests`` for
corridors), one response per request (6.4.3, 6.9, 7.5; the protocol is summed up in
``agvtwin.adapters.vda5050.v3_0``)."""

from __future__ import annotations

from typing import Literal

from agvtwin.adapters.vda5050.v3_0 import Header, Message

GrantType = Literal["GRANTED", "QUEUED", "REVOKED", "REJECTED"]
"""GRANTED: go ahead (until ``leaseExpiry``); QUEUED: received, wait; REVOKED: a grant
withdrawn; REJECTED: do not (6.9)."""


class Response(Message):
    """The answer to request ``requestId``; ``leaseExpiry`` (ISO 8601 UTC, only with GRANTED)
    limits a grant, and a later GRANTED for the same request extends it."""

    request_id: str
    grant_type: GrantType
    lease_expiry: str | None = None


class Responses(Header):
    """Answers to one mobile robot's requests."""

    responses: list[Response]
