"""VDA 5050 over a real Mosquitto: the connection topic is retained with QoS 1, and the broker
announces CONNECTIONBROKEN (the AGV's last will) when an AGV process dies."""

from __future__ import annotations

import queue
import subprocess
import sys
import textwrap

import pytest

from agvtwin.adapters.vda5050.mqtt import Broker, Client
from agvtwin.adapters.vda5050.orders import Headers, topic
from agvtwin.adapters.vda5050.v2_1.connection import Connection
from agvtwin.errors import ParameterError
from tests.adapters.test_vda5050_messages import _valid

TOPIC = topic("uagv", "v2", "agvtwin", "agv-1", "connection")


def _listen(broker: Broker, name: str) -> tuple[Client, queue.Queue[tuple[str, bytes]]]:
    got: queue.Queue[tuple[str, bytes]] = queue.Queue()
    client = Client(
        broker, name, lambda t, p: got.put((t, p)), subscriptions=("uagv/v2/+/+/connection",)
    )
    client.start()
    return client, got


def test_a_connection_message_is_retained_for_a_master_that_comes_later(broker) -> None:
    b = Broker(*broker)
    agv = Client(b, "agv-1")
    agv.start()
    online = Connection(
        **Headers("2.1.0", "agvtwin", "agv-1").next("connection"), connection_state="ONLINE"
    )
    agv.publish(TOPIC, online.encode(), "connection")
    master, got = _listen(b, "master")  # subscribes after the message was sent
    t, payload = got.get(timeout=5)
    assert t == TOPIC and Connection.decode(payload) == online
    _valid("2.1.0", "connection", Connection.decode(payload).wire())
    master.stop()
    agv.stop()


def test_an_agv_process_killed_is_announced_as_connection_broken(broker) -> None:
    b = Broker(*broker)
    master, got = _listen(b, "master")
    will = Connection(
        **Headers("2.1.0", "agvtwin", "agv-1").next("connection"),
        connection_state="CONNECTIONBROKEN",
    )
    script = textwrap.dedent(f"""
        import sys, time
        from agvtwin.adapters.vda5050.mqtt import Broker, Client
        c = Client(Broker({b.host!r}, {b.port}), "agv-1", will=({TOPIC!r}, {will.encode()!r}))
        c.start()
        print("up", flush=True)
        time.sleep(60)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE)
    assert proc.stdout is not None and proc.stdout.readline().strip() == b"up"
    proc.kill()  # no clean disconnect: the broker sends the will
    proc.wait()
    t, payload = got.get(timeout=20)
    assert t == TOPIC and Connection.decode(payload).connection_state == "CONNECTIONBROKEN"
    master.stop()


def test_broker_addresses_are_read_and_shown_without_the_password() -> None:
    b = Broker.parse("mqtts://fleet:secret@broker.factory:8884")
    assert (b.host, b.port, b.tls, b.username, b.password) == (
        "broker.factory",
        8884,
        True,
        "fleet",
        "secret",
    )
    assert "secret" not in str(b) and str(b) == "mqtts://fleet@broker.factory:8884"
    assert Broker.parse("mqtt://127.0.0.1").port == 1883
    with pytest.raises(ParameterError, match="mqtt://HOST:PORT"):
        Broker.parse("http://127.0.0.1:1883")


def test_a_broker_that_is_not_there_is_reported() -> None:
    with pytest.raises(ParameterError, match="cannot reach"):
        Client(Broker("127.0.0.1", 1), "nobody").start(timeout=2)
