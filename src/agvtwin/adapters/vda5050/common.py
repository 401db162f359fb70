"""What every VDA 5050 message shares: the header, camelCase names on the wire, timestamps."""

from __future__ import annotations

import json
import re
from datetime import UTC, datetime
from typing import Any, Self

from pydantic import BaseModel, ConfigDict, Field
from pydantic.alias_generators import to_camel


class Message(BaseModel):
    """A VDA 5050 object: snake_case in Python, camelCase on the wire; fields the version
    does not know are ignored when read (the specification lets vehicles add their own)."""

    model_config = ConfigDict(
        alias_generator=to_camel, populate_by_name=True, extra="ignore", allow_inf_nan=False
    )

    def wire(self) -> dict[str, Any]:
        """The object as JSON-ready data: camelCase, fields left unset left out."""
        return self.model_dump(by_alias=True, exclude_none=True, mode="json")

    def encode(self) -> bytes:
        """The object as compact JSON."""
        return json.dumps(self.wire(), separators=(",", ":")).encode()

    @classmethod
    def decode(cls, payload: bytes | str) -> Self:
        """Read a message (raises pydantic's ``ValidationError`` for a bad one)."""
        return cls.model_validate_json(payload)


class Header(Message):
    """The header of every message: ``headerId`` counts per topic, ``timestamp`` in ISO 8601
    UTC, the protocol ``version`` (e.g. ``2.1.0``), and the vehicle it is of or for."""

    header_id: int = Field(ge=0)
    timestamp: str
    version: str
    manufacturer: str
    serial_number: str


def timestamp(when: datetime | None = None) -> str:
    """``when`` (default: now) as VDA 5050 writes it: ``YYYY-MM-DDTHH:mm:ss.fffZ`` in UTC."""
    t = (when or datetime.now(UTC)).astimezone(UTC)
    return t.strftime("%Y-%m-%dT%H:%M:%S.") + f"{t.microsecond // 1000:03d}Z"


TIMESTAMP = re.compile(r"\d{4}-\d{2}-\d{2}[Tt]\d{2}:\d{2}:\d{2}(\.\d+)?([Zz]|[+-]\d{2}:\d{2})")
"""An RFC 3339 date-time (what the schemas' ``"format": "date-time"`` means; VDA 5050 writes
``YYYY-MM-DDTHH:mm:ss.fffZ``)."""


def parse_timestamp(text: str) -> datetime:
    """A VDA 5050 timestamp as an aware datetime.

    Raises:
        ValueError: for one that is not an RFC 3339 date-time with its offset.
    """
    if not TIMESTAMP.fullmatch(text):
        raise ValueError(
            f"timestamp {text!r} is not an RFC 3339 date-time (YYYY-MM-DDTHH:mm:ss.fffZ)"
        )
    return datetime.fromisoformat(text.upper().replace("Z", "+00:00"))
