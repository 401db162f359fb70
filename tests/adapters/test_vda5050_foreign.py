"""The master (``agvtwin serve --vda5050``) against VDA 5050 vehicles that are not ours, every
part its own process on a Mosquitto: coatyio's vda-5050-lib (npm; a 2.0 vehicle, its
VirtualAgvAdapter) and vda5050-sdk (PyPI; a 2.1 vehicle library, driven by a harness of ours
that adds only MQTT and motion), installed at pinned versions by scripts/foreign-vehicles into
.cache/foreign/. Missions are delivered, no order is rejected (for its version, its action
parameters or anything else), a pause and a resume go through, and every message the master
sent validates with a parser not written by us: ajv with the official JSON schemas of
../shared/vda5050 (the vehicles check them too: vda-5050-lib with its own validators,
vda5050-sdk with the schemas it bundles). The harnesses and the bugs of the two libraries they
work round are in tests/adapters/foreign/."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

import httpx
import paho.mqtt.client as mqtt
import pytest
import yaml
from paho.mqtt.enums import CallbackAPIVersion

from agvtwin.adapters.vda5050.agv_sim import fleet_from_scenario
from agvtwin.adapters.vda5050.mosquitto import free_port, local_broker
from tests.adapters.conftest import need_mosquitto
from tests.adapters.test_vda5050_end_to_end import _processes, _wait

ROOT = Path(__file__).resolve().parents[2]
FOREIGN = ROOT / ".cache" / "foreign"
HARNESS = Path(__file__).parent / "foreign"
SCHEMAS = ROOT.parent / "shared" / "vda5050"
PARAMETERS = {"stationType": "floor", "loadType": "EPAL", "loadHandling": "fork"}
"""What every station gives its pick and drop: vda-5050-lib's virtual AGV takes only a
stationType beginning with "floor" and loadType EPAL; loadHandling is in neither vehicle's
factsheet (the master leaves it out for the one whose factsheet lists the parameters)."""
STATIONS = {"ws-1": (4.5, 18.5), "ws-2": (11.5, 18.5), "ws-4": (4.5, 11.5), "ws-5": (11.5, 11.5)}
ORDER_ERRORS = {"validationError", "orderError", "orderUpdateError", "noRouteError"}
"""Error types a vehicle reports for an order it refuses (both libraries' words)."""

IMPLEMENTATIONS = {
    # name: (manufacturer, VDA 5050 version, what runs the vehicles, the package it needs)
    "vda-5050-lib 1.4.0 (npm)": ("coaty", "2.0.0", "node", "node/node_modules/vda-5050-lib"),
    "vda5050-sdk 0.2.0 (PyPI)": ("sdk", "2.1.0", "python", "python/vda5050"),
}


def need_foreign(package: str) -> None:
    """Skip without the foreign vehicles and the validator, or fail where the tools are
    required (CI)."""
    missing = [p for p in (package, "node/node_modules/ajv", "node/node_modules/ajv-formats")
               if not (FOREIGN / p).exists()]  # fmt: skip
    if shutil.which("node") is None:
        missing.append("node")
    why = f"{', '.join(missing)} missing: run bash scripts/foreign-vehicles"
    if not SCHEMAS.is_dir():
        missing.append(str(SCHEMAS))
        why = f"{SCHEMAS} (the official VDA 5050 schemas) missing"
    if missing:
        if os.environ.get("AGVTWIN_REQUIRE_TOOLS"):
            pytest.fail(why)
        pytest.skip(why)


def _scenario(
    folder: Path, manufacturer: str, serials: list[str], more: list[tuple[str, str]] = ()
) -> Path:
    names = list(STATIONS)
    missions = [{"at": 1.0 + 3.0 * k, "origin": names[k % 4], "destination": names[(k + 1) % 4]}
                for k in range(12)]  # fmt: skip
    spec = {
        "name": "foreign",
        "floor": {"map": "example", "zone_size": 1.0},
        "stations": [
            {"name": n, "kind": "workstation", "x": x, "y": y, "parameters": PARAMETERS}
            for n, (x, y) in STATIONS.items()
        ],
        "fleet": {
            "starts": [[8, 6], [8, 10], [8, 14], [8, 2]][: len(serials) + len(more)],
            "vehicles": [
                {"manufacturer": m, "serial_number": s}
                for m, s in [(manufacturer, x) for x in serials] + list(more)
            ],
        },
        "missions": {"dwell": 1.0, "list": missions},
    }
    path = folder / "foreign.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


class Recorder:
    """Every message on the broker's ``uagv`` topics, as sent (a client of our own)."""

    def __init__(self, port: int) -> None:
        self.messages: list[tuple[str, bytes]] = []
        self.lock = threading.Lock()
        self.client = mqtt.Client(CallbackAPIVersion.VERSION2, client_id="recorder")
        self.client.on_connect = lambda c, *_: c.subscribe("uagv/#")
        self.client.on_message = self._message
        self.client.connect("127.0.0.1", port)
        self.client.loop_start()

    def _message(self, client: Any, userdata: Any, message: mqtt.MQTTMessage) -> None:
        with self.lock:
            self.messages.append((message.topic, bytes(message.payload)))

    def of(self, kind: str) -> list[tuple[str, Any]]:
        with self.lock:
            return [(t, json.loads(p)) for t, p in self.messages if t.endswith("/" + kind)]

    def stop(self) -> None:
        self.client.loop_stop()
        self.client.disconnect()


def _vehicles(runner: str, url: str, manufacturer: str, scenario: Path) -> subprocess.Popen[bytes]:
    """The scenario's vehicles of ``manufacturer``, run by the foreign implementation."""
    starts = [{"serial": v.serial, "x": v.x, "y": v.y, "theta": v.theta}
              for v in fleet_from_scenario(scenario) if v.manufacturer == manufacturer]  # fmt: skip
    options = {"broker": url, "interface": "uagv", "manufacturer": manufacturer,
               "mapId": "foreign", "speed": 1.5, "vehicles": starts,
               "factsheet": str(HARNESS / "sdk_factsheet.json")}  # fmt: skip
    if runner == "node":
        command = ["node", str(HARNESS / "lib_agv.js"), json.dumps(options)]
        env = {**os.environ, "NODE_PATH": str(FOREIGN / "node" / "node_modules")}
    else:
        command = [sys.executable, str(HARNESS / "sdk_agv.py"), json.dumps(options)]
        env = {**os.environ, "PYTHONPATH": str(FOREIGN / "python")}
    return subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)


def _validate(sent: list[tuple[str, bytes]], folder: Path) -> str:
    """What ajv says of the messages (raises if one breaks its official schema)."""
    file = folder / "sent.json"
    file.write_text(json.dumps([{"topic": t, "payload": p.decode()} for t, p in sent]))
    env = {**os.environ, "NODE_PATH": str(FOREIGN / "node" / "node_modules")}
    run = subprocess.run(["node", str(HARNESS / "validate.js"), str(SCHEMAS), str(file)],
                         env=env, capture_output=True, text=True, timeout=60)  # fmt: skip
    assert run.returncode == 0, f"ajv refused messages the master sent:\n{run.stdout}{run.stderr}"
    return run.stdout


def _said(procs: list[subprocess.Popen[bytes]], folder: Path) -> str:
    """The ends of what the master and the vehicles printed (for a failure's message)."""
    for p in procs:
        if p.poll() is None:
            p.terminate()
            p.wait(timeout=10)
    vehicles = procs[-1].stdout.read().decode() if procs[-1].stdout else ""
    served = (folder / "serve.log").read_text(errors="replace")
    return f"serve said:\n{served[-3000:]}\nthe vehicles said:\n{vehicles[-3000:]}"


@pytest.mark.parametrize("implementation", list(IMPLEMENTATIONS))
def test_foreign_vehicles_deliver_missions_from_valid_orders(
    implementation: str, tmp_path: Path
) -> None:
    manufacturer, version, runner, package = IMPLEMENTATIONS[implementation]
    need_mosquitto()
    need_foreign(package)
    serials = [f"{manufacturer}-1", f"{manufacturer}-2"]
    scenario = _scenario(tmp_path, manufacturer, serials)
    port, web = free_port(), free_port()
    url = f"mqtt://127.0.0.1:{port}"
    api = f"http://127.0.0.1:{web}/api"
    log = (tmp_path / "serve.log").open("wb")
    with local_broker(port), _processes() as procs:
        recorder = Recorder(port)
        try:
            procs.append(subprocess.Popen(
                [sys.executable, "-m", "agvtwin", "serve", str(scenario), "--vda5050", url,
                 "--port", str(web), "--token", "t0ken"], stdout=log, stderr=subprocess.STDOUT,
            ))  # fmt: skip
            vehicles = _vehicles(runner, url, manufacturer, scenario)
            procs.append(vehicles)

            def delivered() -> list[dict[str, Any]]:
                missions = httpx.get(f"{api}/missions", timeout=5).json()
                return [m for m in missions if m["status"] == "delivered"]

            _wait("a first mission delivered", delivered, 40)
            # a pause and a resume (instantActions startPause, stopPause) go through
            agv = serials[0]
            auth = {"X-Agvtwin-Token": "t0ken"}

            def paused(flag: bool) -> Callable[[], bool]:
                return lambda: any(s["paused"] is flag for t, s in recorder.of("state")[-10:]
                                   if t.split("/")[-2] == agv)  # fmt: skip

            httpx.post(f"{api}/agvs/{agv}/pause", headers=auth, timeout=5).raise_for_status()
            _wait(f"{agv} paused", paused(True), 10)
            httpx.post(f"{api}/agvs/{agv}/resume", headers=auth, timeout=5).raise_for_status()
            _wait(f"{agv} going on", paused(False), 10)
            _wait("three missions delivered", lambda: len(delivered()) >= 3, 40)
            fleet = httpx.get(f"{api}/summary", timeout=5).json()["fleet"]
        except AssertionError as e:
            raise AssertionError(f"{e}\n{_said(procs, tmp_path)}") from None
        finally:
            recorder.stop()
            log.close()
    assert fleet["rejections"] == 0, f"orders rejected\n{_said(procs, tmp_path)}"

    # no order refused, on the vehicles' side either
    errors = [e for _, s in recorder.of("state") for e in s.get("errors", [])]
    refusals = [e for e in errors if e["errorType"] in ORDER_ERRORS or "actionParameter" in str(e)]
    assert not refusals, refusals[:3]
    # what the master sent: in the vehicles' version, every pick and drop with the parameters
    # the vehicle takes, and all of it valid by the official schemas
    sent = [(t, p) for t, p in recorder.messages if t.endswith(("/order", "/instantActions"))]
    orders = [m for _, m in recorder.of("order")]
    assert {t.split("/")[-2] for t, _ in recorder.of("order")} == set(serials)  # both driven
    instant = {a["actionType"] for _, m in recorder.of("instantActions") for a in m["actions"]}
    assert {"startPause", "stopPause"} <= instant
    assert {json.loads(p)["version"] for _, p in sent} == {version}
    visits = [a for o in orders for n in o["nodes"] for a in n["actions"]
              if a["actionType"] in ("pick", "drop")]  # fmt: skip
    assert visits
    keys = {"stationType", "loadType", "duration"}  # the factsheet's (vda5050-sdk's)
    for a in visits:
        given = {p["key"]: p["value"] for p in a["actionParameters"]}
        assert given["stationType"] == "floor" and given["loadType"] == "EPAL"
        if runner == "python":  # the master gives only what its factsheet lists
            assert set(given) <= keys, given
    print(_validate(sent, tmp_path))


def test_a_fleet_of_foreign_2_0_and_2_1_vehicles_and_3_0_agv_sims_delivers_together(
    tmp_path: Path,
) -> None:
    need_mosquitto()
    for _, _, _, package in IMPLEMENTATIONS.values():
        need_foreign(package)
    ours = [("agvtwin", "sim-3")]
    scenario = _scenario(tmp_path, "coaty", ["coaty-1"], [("sdk", "sdk-2"), *ours])
    port, web = free_port(), free_port()
    url = f"mqtt://127.0.0.1:{port}"
    api = f"http://127.0.0.1:{web}/api"
    log = (tmp_path / "serve.log").open("wb")
    with local_broker(port), _processes() as procs:
        recorder = Recorder(port)
        try:
            procs.append(subprocess.Popen(
                [sys.executable, "-m", "agvtwin", "serve", str(scenario), "--vda5050", url,
                 "--port", str(web)], stdout=log, stderr=subprocess.STDOUT,
            ))  # fmt: skip
            procs.append(subprocess.Popen(
                [sys.executable, "-m", "agvtwin", "agv-sim", "--broker", url, "--scenario",
                 str(scenario), "--serials", "sim-3", "--version", "3.0"],
                stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
            ))  # fmt: skip
            procs.append(_vehicles("python", url, "sdk", scenario))
            procs.append(_vehicles("node", url, "coaty", scenario))

            def carriers() -> set[str]:
                missions = httpx.get(f"{api}/missions", timeout=5).json()
                return {m["agv"] for m in missions if m["status"] == "delivered"}

            _wait("each vehicle delivered a mission",
                  lambda: carriers() >= {"coaty-1", "sdk-2", "sim-3"}, 90)  # fmt: skip
            fleet = httpx.get(f"{api}/summary", timeout=5).json()["fleet"]
        except AssertionError as e:
            raise AssertionError(f"{e}\n{_said(procs, tmp_path)}") from None
        finally:
            recorder.stop()
            log.close()
    assert fleet["rejections"] == 0 and fleet["zone_grants"] > 0, fleet
    sent = [(t, p) for t, p in recorder.messages
            if t.endswith(("/order", "/instantActions", "/zoneSet", "/responses"))]  # fmt: skip
    versions = {t.split("/")[-2]: json.loads(p)["version"] for t, p in sent}
    assert versions == {"coaty-1": "2.0.0", "sdk-2": "2.1.0", "sim-3": "3.0.0"}
    assert all(t.split("/")[1] == ("v3" if "sim-3" in t else "v2") for t, _ in sent)
    print(_validate(sent, tmp_path))
