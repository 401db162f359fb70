"""The REST API and the stream, over real HTTP on 127.0.0.1: what it shows, what it does, and
every bad request answered with a 4xx that says why and changes nothing."""

from __future__ import annotations

import asyncio
import json
import math
import time

import httpx
import pytest
from websockets.sync.client import connect

from agvtwin.gui.server import create_app
from agvtwin.twin.events import StateReported
from tests.conftest import strict_json
from tests.gui.conftest import TOKEN, Served, serve, small_live, wait_for

AUTH = {"Authorization": f"Bearer {TOKEN}"}


def _client(served: Served) -> httpx.Client:
    return httpx.Client(base_url=served.url, timeout=10)


def test_the_page_the_openapi_document_and_the_readings_are_served(served: Served) -> None:
    with _client(served) as c:
        assert "<canvas" in c.get("/").text
        assert c.get("/static/app.js").status_code == 200
        paths = c.get("/openapi.json").json()["paths"]
        for p in ("/api/floor", "/api/agvs", "/api/missions", "/api/kpis", "/api/events",
                  "/api/zones/block", "/api/clock", "/api/agvs/{agv}/charge"):  # fmt: skip
            assert p in paths
        floor = c.get("/api/floor").json()
        assert floor["rows"] == len(floor["free"]) and floor["cols"] == len(floor["free"][0])
        png = c.get("/api/floor/map.png")
        assert png.headers["content-type"] == "image/png" and png.content[:4] == b"\x89PNG"
        agvs = wait_for(lambda: c.get("/api/agvs").json())
        assert len(agvs) == 4 and {"status", "state_of_charge", "path"} <= agvs[0].keys()
        assert c.get(f"/api/agvs/{agvs[0]['id']}").json()["id"] == agvs[0]["id"]
        kpis = c.get("/api/kpis").json()
        assert {"missions_done", "throughput_per_hour", "alarms"} <= kpis.keys()
        assert c.get("/api/clock").json()["live"] is True
        assert "zones" in c.get("/api/heatmap").json()
        graph = c.get("/api/floor/graph").json()
        assert graph["edges"] and graph["blocked"] == []
        assert "/openapi.json" in c.get("/api").text  # the routes, without a CDN
        assert c.get("/api/token", headers=AUTH).status_code == 200
        assert c.get("/api/token").status_code == 401


def test_blocking_a_zone_closes_it_in_the_twin_and_unblocking_opens_it(served: Served) -> None:
    with _client(served) as c:
        zone = [2, 2]
        assert c.post("/api/zones/block", json={"zone": zone}, headers=AUTH).status_code == 200
        assert tuple(zone) in served.source.twin.snapshot.blocked
        graph = c.get("/api/floor/graph").json()
        assert zone in graph["blocked"] and all(zone not in e for e in graph["edges"])
        events = wait_for(
            lambda: [e for e in c.get("/api/events").json() if e["type"] == "ZoneBlocked"]
        )
        assert "blocked by an operator" in events[0]["text"]
        assert c.post("/api/zones/unblock", json={"zone": zone}, headers=AUTH).status_code == 200
        assert tuple(zone) not in served.source.twin.snapshot.blocked


def test_a_mission_added_is_assigned_and_delivered(served: Served) -> None:
    with _client(served) as c:
        r = c.post("/api/missions", json={"origin": "ws-1", "destination": "dock-1"}, headers=AUTH)
        assert r.status_code == 201
        mid = r.json()["id"]
        done = wait_for(lambda: [m for m in c.get("/api/missions").json()
                              if m["id"] == mid and m["status"] == "delivered"], 60)  # fmt: skip
        assert done[0]["origin"] == "ws-1" and done[0]["agv"].startswith("agv-")


def test_an_agv_paused_stands_still_and_goes_on_when_resumed(served: Served) -> None:
    source = served.source
    with _client(served) as c:
        agv = wait_for(lambda: c.get("/api/agvs").json())[0]["id"]
        i = source.names.index(agv)
        assert c.post(f"/api/agvs/{agv}/pause", headers=AUTH).json()["paused"] is True
        assert c.get(f"/api/agvs/{agv}").json()["status"] == "paused"
        wait_for(lambda: c.get(f"/api/agvs/{agv}").json()["speed"] < 0.01 or None, 20)
        time.sleep(0.5)  # braked to a stand: from now on it neither drives nor turns
        before = source.view()[1][i]
        time.sleep(1.0)  # 20 s of the twin's time at 20x
        after = source.view()[1][i]
        assert (after.x, after.y, after.yaw) == pytest.approx((before.x, before.y, before.yaw))
        assert c.post(f"/api/agvs/{agv}/resume", headers=AUTH).status_code == 200
        assert c.get(f"/api/agvs/{agv}").json()["status"] != "paused"


def test_an_agv_sent_to_charge_goes_to_a_charger(served: Served) -> None:
    with _client(served) as c:
        agv = wait_for(lambda: c.get("/api/agvs").json())[-1]["id"]
        assert c.post(f"/api/agvs/{agv}/charge", headers=AUTH).status_code == 202
        wait_for(lambda: [e for e in c.get("/api/events").json()
                          if e["type"] == "ChargingStarted" and e["agv"] == agv], 60)  # fmt: skip


def test_an_action_that_changes_nothing_answers_409_with_the_state_and_stores_nothing(
    served: Served,
) -> None:
    operator_events = ("ZoneBlocked", "ZoneUnblocked", "PauseChanged")
    stored: list[str] = []
    with served.source.lock:  # not while the twin steps
        served.source.twin.subscribe(
            lambda _s, events: stored.extend(type(e).__name__ for e in events)
        )
    with _client(served) as c:
        agv = wait_for(lambda: c.get("/api/agvs").json())[0]["id"]
        steps = [
            ("/api/zones/block", {"zone": [2, 2]}, 200, None),
            ("/api/zones/block", {"zone": [2, 2]}, 409, "zone (2, 2) is blocked already"),
            ("/api/zones/unblock", {"zone": [2, 2]}, 200, None),
            ("/api/zones/unblock", {"zone": [2, 2]}, 409, "zone (2, 2) is not blocked"),
            (f"/api/agvs/{agv}/pause", None, 200, None),
            (f"/api/agvs/{agv}/pause", None, 409, f"{agv} is paused already"),
            (f"/api/agvs/{agv}/resume", None, 200, None),
            (f"/api/agvs/{agv}/resume", None, 409, f"{agv} is not paused"),
            (f"/api/agvs/{agv}/charge", None, 202, None),
            (f"/api/agvs/{agv}/charge", None, 409, "already"),
        ]
        for path, body, status, says in steps:
            r = c.post(path, json=body, headers=AUTH)
            assert r.status_code == status, (path, r.text)
            if says is not None:
                assert says in r.json()["detail"]
        kept = [k for k in stored if k in operator_events]
        assert kept == ["ZoneBlocked", "ZoneUnblocked", "PauseChanged", "PauseChanged"]
        log = [e["type"] for e in c.get("/api/events").json() if e["type"] in operator_events]
        assert log == kept  # the log holds the four that changed something, once each


def test_the_clock_pauses_and_changes_speed(served: Served) -> None:
    with _client(served) as c:
        assert c.post("/api/clock", json={"paused": True}, headers=AUTH).json()["paused"] is True
        t = c.get("/api/clock").json()["t"]
        time.sleep(0.5)
        assert c.get("/api/clock").json()["t"] == t
        clock = c.post("/api/clock", json={"paused": False, "speed": 5}, headers=AUTH).json()
        assert clock["speed"] == 5 and clock["paused"] is False


@pytest.mark.parametrize(
    ("method", "path", "body", "headers", "status", "says"),
    [
        ("post", "/api/zones/block", {"zone": [2, 2]}, {}, 401, "token"),
        (
            "post",
            "/api/zones/block",
            {"zone": [2, 2]},
            {"Authorization": "Bearer nope"},
            401,
            "token",
        ),
        ("post", "/api/zones/block", {"zone": [0, 25]}, AUTH, 400, "not a free zone"),
        ("post", "/api/zones/block", {"zone": [999, 2]}, AUTH, 400, "not a free zone"),
        ("post", "/api/zones/block", {"zone": [-1, 2]}, AUTH, 422, "greater than or equal"),
        ("post", "/api/zones/block", {"zone": [1, 2], "why": "x"}, AUTH, 422, "Extra inputs"),
        (
            "post",
            "/api/missions",
            {"origin": "ws-1", "destination": "nowhere"},
            AUTH,
            400,
            "unknown station",
        ),
        (
            "post",
            "/api/missions",
            {"origin": "ws-1", "destination": "ws-1"},
            AUTH,
            400,
            "two stations",
        ),
        ("post", "/api/missions", {"origin": "ws-1"}, AUTH, 422, "Field required"),
        (
            "post",
            "/api/missions",
            {"origin": "charger-1", "destination": "ws-1"},
            AUTH,
            400,
            "charging station",
        ),
        ("post", "/api/clock", '{"speed": NaN}', AUTH, 422, "finite"),
        ("post", "/api/clock", {"speed": 2, "t": 5}, AUTH, 409, "cannot seek"),
        ("post", "/api/clock?token=%C3%A9", {"paused": True}, {}, 401, "token"),
        ("get", "/api/agvs", None, {"Host": "evil.example"}, 401, "token"),
        ("post", "/api/agvs/agv-99/pause", None, AUTH, 404, "unknown AGV"),
        ("get", "/api/agvs/agv-99", None, {}, 404, "unknown AGV"),
        ("post", "/api/clock", {"speed": 500}, AUTH, 400, "between"),
        ("post", "/api/clock", {}, AUTH, 400, "give speed"),
        ("post", "/api/clock", {"t": 10}, AUTH, 409, "cannot seek"),
        ("get", "/api/events?after=-1", None, {}, 422, "greater than or equal"),
    ],
)
def test_a_bad_request_gets_a_4xx_that_says_why_and_changes_nothing(
    served: Served, method, path, body, headers, status, says
) -> None:
    with _client(served) as c:
        source = served.source
        before = (
            source.twin.snapshot.blocked,
            len(source.app.sim.control.by_id),
            source.clock()["speed"],
        )
        if isinstance(body, str):  # as sent, not as Python's JSON would write it
            headers = {**headers, "Content-Type": "application/json"}
            r = c.request(method.upper(), path, content=body, headers=headers)
        else:
            r = c.request(method.upper(), path, json=body, headers=headers)
        assert r.status_code == status, r.text
        assert says in json.dumps(r.json()["detail"])
        after = (
            source.twin.snapshot.blocked,
            len(source.app.sim.control.by_id),
            source.clock()["speed"],
        )
        assert after == before  # no zone blocked, no mission added, no speed changed


def test_viewing_from_another_machine_needs_the_token_and_no_token_means_no_actions() -> None:
    source = small_live()  # not started: the requests only read

    async def ask(app, path: str, method: str = "GET", **kw):
        transport = httpx.ASGITransport(app=app, client=("10.1.2.3", 5000))
        async with httpx.AsyncClient(transport=transport, base_url="http://twin") as c:
            return await c.request(method, path, **kw)

    app = create_app(source, TOKEN)
    assert asyncio.run(ask(app, "/api/agvs")).status_code == 401
    assert asyncio.run(ask(app, f"/api/agvs?token={TOKEN}")).status_code == 200
    assert asyncio.run(ask(app, "/api/agvs", headers=AUTH)).status_code == 200
    closed = create_app(source, None)
    r = asyncio.run(ask(closed, "/api/zones/block", "POST", json={"zone": [2, 2]}, headers=AUTH))
    assert r.status_code == 403 and "without a token" in r.json()["detail"]


def test_the_stream_says_hello_then_sends_frames_with_deltas(served: Served) -> None:
    ws_url = served.url.replace("http", "ws") + "/api/stream"
    with connect(ws_url) as ws:
        hello = json.loads(ws.recv(timeout=10))
        assert hello["type"] == "hello" and len(hello["names"]) == 4
        frames = [json.loads(ws.recv(timeout=10)) for _ in range(15)]
    first = frames[0]
    assert first["order"] == hello["names"] and len(first["agvs"]) == 4
    assert len(first["agvs"][0]) == 5 and "kpis" in first and "blocked" in first
    assert all("order" not in f for f in frames[1:])
    assert sum("blocked" in f for f in frames) == 1  # sent again only when it changes
    times = [f["clock"]["t"] for f in frames]
    assert times[-1] > times[0]  # the twin runs on


def test_the_api_and_the_stream_send_null_for_a_number_that_is_not_finite(served: Served) -> None:
    source = served.source
    with _client(served) as c:
        agv = wait_for(lambda: c.get("/api/agvs").json())[0]["id"]
        assert c.post("/api/clock", json={"paused": True}, headers=AUTH).status_code == 200
        with source.lock:  # an infinite charge and speed got into the twin (defence in depth)
            twin = source.twin
            a = twin.snapshot.agvs[agv]
            twin.record([StateReported(twin.snapshot.t, agv, a.x, a.y, a.yaw, math.inf,
                                       math.inf, a.odometer_m, a.zone, a.released)])  # fmt: skip
            twin.latencies.append(math.nan)
        for path in ("/api/agvs", "/api/kpis", "/api/events", "/api/heatmap", "/api/clock"):
            strict_json(c.get(path).text)
        detail = strict_json(c.get(f"/api/agvs/{agv}").text)
        assert (detail["charge_wh"], detail["speed"], detail["state_of_charge"]) == (None,) * 3
        assert strict_json(c.get("/api/summary").text)["max_map_latency_seconds"] is None
    with connect(served.url.replace("http", "ws") + "/api/stream") as ws:
        assert strict_json(ws.recv(timeout=10))["type"] == "hello"
        frame = strict_json(ws.recv(timeout=10))
    assert frame["agvs"][source.names.index(agv)][4] is None  # its state of charge


def test_a_replay_shows_the_history_and_refuses_actions(tmp_path) -> None:
    from agvtwin.app import build
    from agvtwin.gui.replay import replay_run
    from agvtwin.sim.scenario import find_scenario, load_scenario
    from agvtwin.twin.history import History

    db = str(tmp_path / "twin.db")
    path = find_scenario("example-factory")
    history = History(db)
    build(load_scenario(path), path.parent, agvs=3, duration=30.0, history=history).run()
    history.close()
    replay = replay_run(db, "example-factory", speed=10.0)
    assert replay.end_t == pytest.approx(30.0, abs=1.0) and len(replay.names) == 3
    replay.seek(20.0)
    snap, poses, _ = replay.view()
    assert snap.t <= 20.0 and len(poses) == 3
    replay.seek(5.0)  # back in time: from the checkpoint before
    assert replay.view()[0].t <= 5.0 and replay.clock()["rewound"] == 1
    served = serve(replay)  # type: ignore[arg-type]
    s = next(served)
    try:
        with _client(s) as c:
            r = c.post("/api/zones/block", json={"zone": [2, 2]}, headers=AUTH)
            assert r.status_code == 409 and "replay" in r.json()["detail"]
            assert c.post("/api/clock", json={"t": 12.0}, headers=AUTH).json()["t"] == 12.0
            assert c.get("/api/clock").json()["live"] is False
    finally:
        next(served, None)


def test_serve_refuses_a_port_in_use_before_it_prints_an_address(monkeypatch, capsys) -> None:
    import socket

    from tests.cli.test_floor_cli import run as cli

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        code, out, err = cli(monkeypatch, capsys, "serve", "--port", str(port))
    assert code == 2 and "cannot listen" in err and "--port" in err and "token=" not in out


def test_the_stream_refuses_other_machines_and_other_origins_without_the_token(
    served: Served,
) -> None:
    ws_url = served.url.replace("http", "ws") + "/api/stream"
    with pytest.raises(Exception, match="403"):  # a web page elsewhere the operator has open
        connect(ws_url, origin="http://evil.example").close()  # type: ignore[arg-type]
    with connect(ws_url + f"?token={TOKEN}", origin="http://evil.example") as ws:  # type: ignore[arg-type]
        assert json.loads(ws.recv(timeout=10))["type"] == "hello"


def test_a_run_that_crashed_says_so_and_refuses_to_go_on(served: Served, monkeypatch) -> None:
    def broken() -> None:
        raise RuntimeError("the fleet fell over")

    monkeypatch.setattr(served.source.twin, "step", broken)
    with _client(served) as c:
        clock = wait_for(lambda: c.get("/api/clock").json()["error"] and c.get("/api/clock").json())
        assert "fell over" in clock["error"] and clock["paused"] is True
        r = c.post("/api/clock", json={"paused": False}, headers=AUTH)
        assert r.status_code == 409 and "restart" in r.json()["detail"]
        assert c.get("/api/clock").json()["paused"] is True


def _drive(floor, twin, seconds: float) -> None:
    """Run the in-process VDA 5050 vehicles of ``floor`` with ``twin`` over their master, as
    the live run does: a twin step every other tick, the states taken in between."""
    from tests.adapters.test_vda5050_fleet import DT

    end = floor.t + seconds
    while floor.t < end - 1e-9:
        floor.t += DT
        floor.ticks += 1
        for v in floor.vehicles.values():
            if v.step(DT) or floor.ticks % floor.every == 0:
                floor.say(v, "state")
        twin.step() if floor.ticks % 2 == 0 else twin.take_in()


def test_the_api_the_stream_and_a_replay_show_each_vda5050_vehicles_maker_and_serial(
    tmp_path, monkeypatch, capsys
) -> None:
    from agvtwin.adapters.vda5050.agv_sim import fleet_from_scenario
    from agvtwin.app import App
    from agvtwin.gui.live import LiveRun
    from agvtwin.gui.replay import replay_run
    from agvtwin.sim.scenario import find_scenario, load_scenario, resolve
    from agvtwin.twin.history import History
    from agvtwin.twin.runtime import Twin, TwinConfig
    from tests.adapters.test_vda5050_fleet import _floor
    from tests.cli.test_floor_cli import run

    path = find_scenario("factory-twin")
    vehicles = fleet_from_scenario(path, manufacturer="ACME")
    for k, v in enumerate(vehicles):
        v.serial = f"SN-{40 + k}"
    vehicles[1].manufacturer = "Bolt"
    names = [f"agv-{k + 1}" for k in range(len(vehicles))]  # the twin's readable names
    floor = _floor(vehicles=vehicles, names=names)
    spec = load_scenario(path)
    setup, options, model = resolve(spec, path.parent, duration=3600.0)
    db = str(tmp_path / "twin.db")
    history = History(db)
    chargers = {s.name: setup.stations[s.name] for s in spec.stations if s.kind == "charger"}
    twin = Twin(model, floor.fleet, chargers, setup.params, (), None, history, TwinConfig(0.1, 2.0))
    live = LiveRun(App(spec, model, setup, None, floor.fleet, twin, options))
    _drive(floor, twin, 3.0)
    history.close()
    live.paused = True  # served as it is now: the test drove it
    served = serve(live)
    s = next(served)
    try:
        with _client(s) as c:
            agvs = {a["id"]: a for a in c.get("/api/agvs").json()}
            assert set(agvs) == set(names)
            agv_1 = agvs["agv-1"]
            assert (agv_1["manufacturer"], agv_1["serial_number"]) == ("ACME", "SN-40")
            one = c.get("/api/agvs/agv-2").json()
            assert (one["manufacturer"], one["serial_number"], one["vehicle"]) == (
                "Bolt", "SN-41", "Bolt / SN-41")  # fmt: skip
            lines = [e["text"] for e in c.get("/api/events").json()
                     if e["type"] == "VehicleIdentified"]  # fmt: skip
            assert "agv-1 is ACME / SN-40" in lines
        with connect(s.url.replace("http", "ws") + "/api/stream") as ws:
            assert json.loads(ws.recv(timeout=10))["type"] == "hello"
            frame = json.loads(ws.recv(timeout=10))
        assert frame["vehicles"]["agv-2"] == "Bolt / SN-41"  # the page's tooltips
    finally:
        next(served, None)
    # the history keeps who each AGV was: the page over a replay, and agvtwin replay, show it
    replay = replay_run(db, "factory-twin")
    replay.seek(replay.end_t)
    served = serve(replay)  # type: ignore[arg-type]
    s = next(served)
    try:
        with _client(s) as c:
            assert c.get("/api/agvs/agv-2").json()["vehicle"] == "Bolt / SN-41"
    finally:
        next(served, None)
    code, text, _ = run(monkeypatch, capsys, "replay", db, "--json")
    assert code == 0
    agv = json.loads(text)["agvs"]["agv-1"]
    assert (agv["manufacturer"], agv["serial_number"]) == ("ACME", "SN-40")
    code, text, _ = run(monkeypatch, capsys, "replay", db)
    assert code == 0 and "ACME /" in text and "SN-40" in text  # its table (wrapped at 120)
