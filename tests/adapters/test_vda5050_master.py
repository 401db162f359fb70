"""The master's order sender against ``agvtwin agv-sim`` on a real Mosquitto: an order sent
before the AGV listens is resent until its state acknowledges it, updates extend it to its
end, and an order the AGV rejects is known as rejected."""

from __future__ import annotations

import contextlib
import queue
import subprocess
import sys
import time

from agvtwin.adapters.vda5050.master import OrderSender
from agvtwin.adapters.vda5050.mqtt import Broker, Client
from agvtwin.adapters.vda5050.orders import Headers, OrderTrack, topic
from agvtwin.adapters.vda5050.v2_1.state import State
from agvtwin.sim.scenario import find_scenario, load_scenario, resolve
from tests.adapters.conftest import need_mosquitto


def _floor():
    path = find_scenario("example-factory")
    setup, _, floor = resolve(load_scenario(path), path.parent, agvs=1)
    return setup, floor


def _route(setup, floor, length: int) -> list[tuple[int, int]]:
    a, b = setup.starts[0]
    free = floor.graph.free
    step = 1 if all(free[a, b + k] for k in range(1, length)) else -1
    return [(a, b + step * k) for k in range(length)]


def _agv_sim(b: Broker) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        [sys.executable, "-m", "agvtwin", "agv-sim", "--broker", f"mqtt://{b.host}:{b.port}",
         "--count", "1", "--scenario", "example-factory", "--seconds", "120"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip


def _master(b: Broker) -> tuple[Client, queue.Queue[bytes]]:
    """The master's connection, hearing agv-1's states."""
    states: queue.Queue[bytes] = queue.Queue()
    client = Client(b, "master", lambda t, p: states.put(p),
                    subscriptions=(topic("uagv", "v2", "agvtwin", "agv-1", "state"),))  # fmt: skip
    client.start()
    return client, states


def _sender(client: Client, floor, order_id: str, start) -> OrderSender:
    """An order sender for agv-1 on the example floor."""
    return OrderSender(client, topic("uagv", "v2", "agvtwin", "agv-1", "order"),
                       Headers("2.1.0", "agvtwin", "agv-1"), OrderTrack(order_id, start),
                       "example-factory",
                       lambda z: tuple(float(c) for c in floor.graph.geometry.centres(*z)),
                       resend_after=0.5)  # fmt: skip


def _run(sender: OrderSender, states: queue.Queue[bytes], until, seconds: float = 30.0) -> None:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        sender.tick(time.monotonic())
        with contextlib.suppress(queue.Empty):
            sender.heard(State.decode(states.get(timeout=0.1)))
        if until():
            return
    raise AssertionError("not in time")


def test_an_order_is_resent_until_acknowledged_and_updates_take_the_agv_to_its_end(broker) -> None:
    b = Broker(*broker)
    setup, floor = _floor()
    client, states = _master(b)
    route = _route(setup, floor, 5)
    sender = _sender(client, floor, "o-1", route[0])
    sender.send(route, released=2, now=time.monotonic())  # nobody listens yet: lost
    time.sleep(1.0)
    proc = _agv_sim(b)
    try:
        _run(sender, states, lambda: sender.acknowledged)
        assert sender.resends >= 1 and sender.rejected is None
        _run(sender, states, lambda: sender.reached(route[2]))
        sender.send(route[2:], released=2, now=time.monotonic())  # the rest, stitched
        _run(sender, states, lambda: sender.reached(route[4]))
        assert sender.traversed[-1] == f"zone-{route[4][0]}-{route[4][1]}"
    finally:
        proc.terminate()
        proc.wait()
        client.stop()


def test_an_order_the_agv_rejects_is_known_as_rejected(broker) -> None:
    b = Broker(*broker)
    setup, floor = _floor()
    client, states = _master(b)
    proc = _agv_sim(b)
    try:
        far = _route(setup, floor, 8)[5:]  # begins three zones away from the AGV
        sender = _sender(client, floor, "o-far", far[0])
        time.sleep(2.0)  # the AGV is up
        sender.send(far, released=1, now=time.monotonic())
        _run(sender, states, lambda: sender.rejected is not None)
        assert sender.rejected is not None and sender.rejected.startswith("orderError")
    finally:
        proc.terminate()
        proc.wait()
        client.stop()


def test_after_a_broker_restart_both_sides_reconnect_and_the_order_completes_once() -> None:
    from agvtwin.adapters.vda5050.mosquitto import free_port, local_broker

    need_mosquitto()
    port = free_port()
    setup, floor = _floor()
    states: queue.Queue[bytes] = queue.Queue()
    online: list[bytes] = []
    b = Broker("127.0.0.1", port)

    def received(t: str, p: bytes) -> None:
        if t.endswith("/connection"):
            online.append(p)
        else:
            states.put(p)

    watched = tuple(topic("uagv", "v2", "agvtwin", "agv-1", k) for k in ("state", "connection"))
    client = Client(b, "master", received, subscriptions=watched)
    route = _route(setup, floor, 7)
    sender = _sender(client, floor, "o-1", route[0])
    with local_broker(port):
        client.start()
        proc = _agv_sim(b)
        time.sleep(2.0)
        sender.send(route, released=4, now=time.monotonic())
        _run(sender, states, lambda: sender.reached(route[1]))
    try:  # the broker is gone: the AGV drives on to its base's end, the clients retry
        time.sleep(2.0)
        with local_broker(port):
            assert client.connected.wait(15), "the master did not reconnect"
            _run(sender, states, lambda: sender.last_node == f"zone-{route[4][0]}-{route[4][1]}")
            sender.send(route[4:], released=2, now=time.monotonic())
            _run(sender, states, lambda: sender.reached(route[6]))
            assert sender.rejected is None
            assert len(sender.traversed) == len(set(sender.traversed))  # no node twice
            assert sum(b'"ONLINE"' in p for p in online) >= 2  # announced again after restart
    finally:
        proc.terminate()
        proc.wait()
        client.stop()
