"""End to end, every part its own process: Mosquitto, ``agvtwin serve --vda5050`` (the twin,
its services, the page and API, the master control) and ``agvtwin agv-sim`` (two processes,
one of them for agv-2 alone). Missions are delivered over the broker; agv-2's process is
killed mid-run and it is marked CONNECTIONBROKEN while the others go on round it; restarted
where it stopped it is re-initialised and works again; malformed JSON, a state that breaks
the schema, an unknown serial number and a state that contradicts an order are refused while
the fleet goes on; and after the broker is restarted both sides reconnect and every mission
given out before is delivered, none twice; while the broker is down (10 s) every vehicle
is marked silent within its own limit and dispatched nothing until heard."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from collections import Counter
from collections.abc import Callable, Iterator
from contextlib import ExitStack, contextmanager
from itertools import pairwise
from pathlib import Path
from typing import Any

import httpx
import yaml

from agvtwin.adapters.vda5050.fleet import silence_limit
from agvtwin.adapters.vda5050.mosquitto import free_port, local_broker
from agvtwin.adapters.vda5050.mqtt import Broker, Client
from agvtwin.adapters.vda5050.orders import Headers, topic
from agvtwin.adapters.vda5050.v2_1 import VERSION
from agvtwin.adapters.vda5050.vehicle import Vehicle
from agvtwin.twin.events import FaultRaised, MissionAssigned, MissionFinished, StateReported
from agvtwin.twin.history import History
from tests.adapters.conftest import need_mosquitto

STATIONS = ["ws-1", "ws-2", "ws-4", "ws-5"]
"""Four workstations 7 m apart on the example floor: missions between them are short."""
DOCKS = {(5, 4), (5, 11), (12, 4), (12, 11)}
"""Their zones (row, column) at 1 m zones."""


def _scenario(folder: Path) -> Path:
    missions = [
        {"at": 2.0 * k, "origin": STATIONS[k % 4], "destination": STATIONS[(k + 1 + k // 4) % 4]}
        for k in range(150)
    ]
    missions = [m for m in missions if m["origin"] != m["destination"]]
    spec = {
        "name": "e2e",
        "floor": {"map": "example", "zone_size": 1.0},
        "stations": [
            {"name": "ws-1", "kind": "workstation", "x": 4.5, "y": 18.5},
            {"name": "ws-2", "kind": "workstation", "x": 11.5, "y": 18.5},
            {"name": "ws-4", "kind": "workstation", "x": 4.5, "y": 11.5},
            {"name": "ws-5", "kind": "workstation", "x": 11.5, "y": 11.5},
        ],
        "fleet": {"count": 3, "starts": [[8, 6], [8, 10], [8, 14]]},
        "missions": {"dwell": 1.0, "list": missions},
        "twin": {"faults": {"silent_after": 5.0}},
    }
    path = folder / "e2e.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


def _agv_sim(url: str, scenario: Path, *extra: str) -> subprocess.Popen[bytes]:
    return subprocess.Popen([sys.executable, "-m", "agvtwin", "agv-sim", "--broker", url,
                             "--scenario", str(scenario), *extra],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)  # fmt: skip


@contextmanager
def _processes() -> Iterator[list[subprocess.Popen[bytes]]]:
    procs: list[subprocess.Popen[bytes]] = []
    try:
        yield procs
    finally:
        for p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()


def _wait(what: str, check: Callable[[], Any], seconds: float) -> Any:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        try:
            out = check()
        except httpx.HTTPError:
            out = None
        if out:
            return out
        time.sleep(0.5)
    raise AssertionError(f"not within {seconds:g} s: {what}")


def test_a_fleet_over_the_broker_survives_a_killed_agv_bad_messages_and_a_broker_restart(
    tmp_path: Path,
) -> None:
    need_mosquitto()
    scenario = _scenario(tmp_path)
    port, web = free_port(), free_port()
    url = f"mqtt://127.0.0.1:{port}"
    db = tmp_path / "history.sqlite"
    api = f"http://127.0.0.1:{web}/api"

    def agv(name: str) -> dict[str, Any]:
        return httpx.get(f"{api}/agvs/{name}", timeout=5).json()

    def missions() -> list[dict[str, Any]]:
        return httpx.get(f"{api}/missions", timeout=5).json()

    def delivered(by: str | None = None) -> list[int]:
        return [m["id"] for m in missions()
                if m["status"] == "delivered" and (by is None or m["agv"] == by)]  # fmt: skip

    def fleet() -> dict[str, int]:
        return httpx.get(f"{api}/summary", timeout=5).json()["fleet"]

    served = (tmp_path / "serve.log").open("wb")
    with _processes() as procs, ExitStack() as first_broker:
        first_broker.enter_context(local_broker(port))
        serve = subprocess.Popen(
            [sys.executable, "-m", "agvtwin", "serve", str(scenario), "--vda5050", url,
             "--port", str(web), "--token", "t0ken", "--db", str(db)],
            stdout=served, stderr=subprocess.STDOUT,
        )  # fmt: skip
        procs.append(serve)
        procs.append(_agv_sim(url, scenario, "--serials", "agv-1,agv-3"))
        sim2 = _agv_sim(url, scenario, "--serials", "agv-2")
        procs.append(sim2)
        _wait("three missions delivered over the broker", lambda: len(delivered()) >= 3, 90)

        # agv-2's process is killed mid-order, away from the stations: its last will says
        # CONNECTIONBROKEN (killed on a station, it would block that station's missions)
        def under_way() -> bool:
            a = agv("agv-2")
            ahead = {tuple(z) for z in a["path"][: a["released"] + 2]}
            return a["mission"] is not None and a["state"] == "moving" and not ahead & DOCKS

        _wait("agv-2 under way with a mission, away from the stations", under_way, 90)
        sim2.send_signal(signal.SIGKILL)
        sim2.wait()
        _wait("agv-2 marked broken", lambda: agv("agv-2")["connected"] is False, 15)
        stopped = agv("agv-2")
        by_agv2 = len(delivered("agv-2"))
        count = len(delivered())
        _wait("the others deliver round it", lambda: len(delivered()) >= count + 2, 120)
        assert len(delivered("agv-2")) == by_agv2

        # it comes back where it stopped, a new process: re-initialised, it works again
        at = f"{stopped['x']},{stopped['y']},{stopped['yaw']}"
        procs.append(_agv_sim(url, scenario, "--serials", "agv-2", "--at", at))
        _wait("agv-2 heard again", lambda: agv("agv-2")["connected"] is True, 20)
        _wait("agv-2 re-initialised", lambda: fleet()["reinitialised"] >= 1, 20)
        _wait("agv-2 delivers again", lambda: len(delivered("agv-2")) > by_agv2, 120)

        # bad messages: refused, logged, and the fleet goes on
        b = Broker("127.0.0.1", port)
        rogue = Client(b, "rogue")
        rogue.start()
        state_topic = topic("uagv", "v2", "agvtwin", "agv-1", "state")
        rogue.publish(state_topic, b"{not json", "state")
        rogue.publish(state_topic, json.dumps({"headerId": "one"}).encode(), "state")
        stranger = Vehicle("agv-99", 5.0, 5.0, 0.0, "e2e")
        rogue.publish(topic("uagv", "v2", "agvtwin", "agv-99", "state"),
                      stranger.state(Headers(VERSION, "agvtwin", "agv-99").next("state")).encode(),
                      "state")  # fmt: skip
        liar = Vehicle("agv-1", 30.5, 2.5, 0.0, "e2e")  # where agv-1 holds no zone
        replayed = liar.state(Headers(VERSION, "agvtwin", "agv-1").next("state"))  # headerId 0
        rogue.publish(state_topic, replayed.encode(), "state")
        ahead = Headers(VERSION, "agvtwin", "agv-1", counts={"state": 10**6})
        rogue.publish(state_topic, liar.state(ahead.next("state")).encode(), "state")
        rogue.stop()

        def refused() -> bool:
            f = fleet()
            return (f["refused"] >= 2 and f["unknown"] >= 1 and f["contradicting"] >= 1
                    and f["stale"] >= 1)  # fmt: skip

        _wait("the bad messages refused", refused, 15)
        count = len(delivered())
        _wait("the fleet goes on", lambda: len(delivered()) >= count + 2, 60)
        given = {m["id"] for m in missions() if m["status"] != "waiting"}

        # the broker is down for 10 s: every vehicle falls silent within its limit (agv-sim
        # reports every second: 3 s, and the twin's cycle), then the broker restarts on the
        # same port: both sides reconnect, nothing is lost, all deliver again
        names = ("agv-1", "agv-2", "agv-3")
        first_broker.close()
        down = time.monotonic()

        def all_silent() -> bool:
            return all((agv(n)["fault"] or "").startswith("silent") for n in names)

        _wait("every vehicle marked silent", all_silent, 12)
        silent_after = time.monotonic() - down
        time.sleep(max(0.0, 10.0 - (time.monotonic() - down)))
        before = {n: len(delivered(n)) for n in names}
        with local_broker(port):
            assert all(p.poll() is None for p in procs if p is not sim2), "a process ended"
            _wait("every vehicle heard again",
                  lambda: not any(agv(n)["fault"] for n in names), 30)  # fmt: skip
            _wait("every mission given out before the restart delivered",
                  lambda: given <= set(delivered()), 150)  # fmt: skip
            _wait("every vehicle delivers again",
                  lambda: all(len(delivered(n)) > before[n] for n in names), 150)  # fmt: skip
            assert agv("agv-1")["connected"] and agv("agv-3")["connected"]
    served.close()
    log = (tmp_path / "serve.log").read_text()
    assert "refused" in log and "agv-99" in log and "contradicts" in log  # each one logged
    assert "event rejected" not in log  # the twin took every event the master gave it
    events = list(History(str(db)).events())
    finished = Counter(e.mission for e in events if isinstance(e, MissionFinished))
    assert finished and max(finished.values()) == 1, "a mission was delivered twice"
    assert {e.mission for e in events if isinstance(e, MissionAssigned)} >= given
    # each vehicle marked silent within its own limit (its rhythm, as the master judges it:
    # the longest gap between its recent states, 1 s at least, and a quarter more, 2 s at
    # least), give or take the twin's 1 s cycle; none dispatched to until heard again
    heard: dict[str, list[float]] = {n: [] for n in names}
    silent: set[str] = set()
    delays = {}
    for e in events:
        if isinstance(e, StateReported):
            heard[e.agv].append(e.t)
            silent.discard(e.agv)
        elif isinstance(e, FaultRaised) and e.reason.startswith("silent"):
            times = heard[e.agv][-51:]
            gaps = [b - a for a, b in pairwise(times)]
            delays[e.agv] = e.t - times[-1]
            assert delays[e.agv] <= silence_limit(max([1.0, *gaps])) + 1.5, (e, gaps[-5:])
            silent.add(e.agv)
        elif isinstance(e, MissionAssigned):
            assert e.agv not in silent, f"mission {e.mission} given to {e.agv} while silent"
    assert set(delays) >= set(names)
    print(
        f"all 3 marked silent {silent_after:.1f} s after the broker went down, each "
        + ", ".join(f"{n} {d:.1f} s" for n, d in sorted(delays.items()))
        + " after its last state"
    )
