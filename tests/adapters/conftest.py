"""A real MQTT broker for the VDA 5050 tests: Debian's Mosquitto on a free port of 127.0.0.1
(agvtwin.adapters.vda5050.mosquitto), one per test."""

from __future__ import annotations

import os
from collections.abc import Iterator

import pytest

from agvtwin.adapters.vda5050.mosquitto import local_broker, mosquitto_binary


@pytest.fixture
def broker() -> Iterator[tuple[str, int]]:
    """(host, port) of a Mosquitto running for this test."""
    need_mosquitto()
    with local_broker() as address:
        yield address


def need_mosquitto() -> None:
    """Skip the test without Mosquitto, or fail it where the tools are required (CI)."""
    if mosquitto_binary() is None:
        if os.environ.get("AGVTWIN_REQUIRE_TOOLS"):
            pytest.fail("mosquitto is missing: install Debian's mosquitto package")
        pytest.skip("mosquitto is missing (scripts/test installs it when run as root on Debian)")
