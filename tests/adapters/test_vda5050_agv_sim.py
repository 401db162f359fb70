"""``agvtwin agv-sim`` as its own process on a real Mosquitto, met by a master the test plays:
the AGVs announce themselves, take an order and drive it, refuse what breaks the schema, and
are announced CONNECTIONBROKEN when their process is killed."""

from __future__ import annotations

import json
import queue
import subprocess
import sys
import time

from agvtwin.adapters.vda5050.mqtt import Broker, Client
from agvtwin.adapters.vda5050.orders import Headers, OrderTrack, topic
from agvtwin.adapters.vda5050.v2_1.state import State
from agvtwin.sim.scenario import find_scenario, load_scenario, resolve
from tests.adapters.test_vda5050_messages import _valid


def _messages(broker: Broker) -> tuple[Client, queue.Queue[tuple[str, bytes]]]:
    got: queue.Queue[tuple[str, bytes]] = queue.Queue()
    master = Client(broker, "master", lambda t, p: got.put((t, p)),
                    subscriptions=("uagv/v2/+/+/state", "uagv/v2/+/+/connection",
                                   "uagv/v2/+/+/factsheet"))  # fmt: skip
    master.start()
    return master, got


def _until(got: queue.Queue[tuple[str, bytes]], check, seconds: float = 20.0):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        try:
            t, payload = got.get(timeout=0.5)
        except queue.Empty:
            continue
        out = check(t, payload)
        if out:
            return out
    raise AssertionError("no such message in time")


def test_simulated_agvs_on_a_broker_take_an_order_drive_it_and_refuse_bad_messages(broker) -> None:
    b = Broker(*broker)
    master, got = _messages(b)
    proc = subprocess.Popen(
        [sys.executable, "-m", "agvtwin", "agv-sim", "--broker", f"mqtt://{b.host}:{b.port}",
         "--count", "2", "--scenario", "example-factory"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE,
    )  # fmt: skip
    try:
        online = set()

        def announced(t: str, p: bytes) -> bool:
            if t.endswith("/connection") and json.loads(p)["connectionState"] == "ONLINE":
                online.add(t.split("/")[3])
            if t.endswith("/factsheet"):
                _valid("2.1.0", "factsheet", json.loads(p))
            return online == {"agv-1", "agv-2"}

        _until(got, announced)
        path = find_scenario("example-factory")
        setup, _, floor = resolve(load_scenario(path), path.parent, agvs=2)
        start = setup.starts[0]
        free = floor.graph.free
        a, b0 = start
        route = [start] + [(a, b0 + k) for k in range(1, 4) if free[a, b0 + k]]
        if len(route) < 3:  # no room east of it: go west
            route = [start] + [(a, b0 - k) for k in range(1, 4) if free[a, b0 - k]]
        centres = [tuple(float(c) for c in floor.graph.geometry.centres(*z)) for z in route]
        track = OrderTrack("o-1", start)
        header = Headers("2.1.0", "agvtwin", "agv-1").next("order")
        order = track.message(header, route, centres, len(route) - 1, "example-factory")
        order_topic = topic("uagv", "v2", "agvtwin", "agv-1", "order")
        master.publish(order_topic, order.encode(), "order")
        end = f"zone-{route[-1][0]}-{route[-1][1]}"

        def arrived(t: str, p: bytes) -> State | None:
            if not t.endswith("agv-1/state"):
                return None
            _valid("2.1.0", "state", json.loads(p))
            s = State.decode(p)
            return s if s.last_node_id == end and not s.driving else None

        done = _until(got, arrived, 30)
        assert done.order_id == "o-1" and done.node_states == [] and done.errors == []
        master.publish(order_topic, b"{not json", "order")

        def refused(t: str, p: bytes) -> State | None:
            s = State.decode(p) if t.endswith("agv-1/state") else None
            return (
                s
                if s is not None and any(e.error_type == "validationError" for e in s.errors)
                else None
            )

        assert _until(got, refused).order_id == "o-1"  # it keeps its order
        master.publish(order_topic, b" " * 1_500_000, "order")  # too big to read

        def too_big(t: str, p: bytes) -> bool:
            s = State.decode(p) if t.endswith("agv-1/state") else None
            return s is not None and any("msgLen" in (e.error_description or "") for e in s.errors)

        _until(got, too_big)
        proc.kill()  # no goodbye: the broker sends the will

        def broken(t: str, p: bytes) -> bool:
            return (
                t.endswith("/connection") and json.loads(p)["connectionState"] == "CONNECTIONBROKEN"
            )

        _until(got, broken)
    finally:
        proc.kill()
        proc.wait()
        master.stop()
