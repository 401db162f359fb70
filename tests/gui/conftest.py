"""A live run served on a free port of 127.0.0.1, for the API, stream and browser tests."""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass

import pytest
import uvicorn

from agvtwin.gui.live import LiveRun, live_run
from agvtwin.gui.server import create_app
from agvtwin.sim.scenario import find_scenario

TOKEN = "test-token"


@dataclass
class Served:
    """A running server: its address, token and source."""

    url: str
    token: str
    source: LiveRun


def wait_for(check, seconds: float = 30.0):
    """Ask ``check()`` every 0.1 s until it answers something true; that answer."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        out = check()
        if out:
            return out
        time.sleep(0.1)
    raise AssertionError(f"no answer within {seconds:g} s")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def serve(source: LiveRun, token: str | None = TOKEN) -> Iterator[Served]:
    """Serve ``source`` in a thread until the test is done."""
    port = free_port()
    server = uvicorn.Server(
        uvicorn.Config(create_app(source, token), host="127.0.0.1", port=port, log_level="warning")
    )
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 20
    while not server.started:
        assert time.monotonic() < deadline, "the server did not start"
        time.sleep(0.05)
    source.start()
    try:
        yield Served(f"http://127.0.0.1:{port}", token or "", source)
    finally:
        source.stop()
        server.should_exit = True
        thread.join(timeout=10)


def small_live(speed: float = 20.0, agvs: int = 4) -> LiveRun:
    """The example factory with a few AGVs, fast."""
    return live_run(find_scenario("example-factory"), speed, duration=3600.0, agvs=agvs)


@pytest.fixture
def served() -> Iterator[Served]:
    yield from serve(small_live())
