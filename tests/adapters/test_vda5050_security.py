"""A broker with passwords and an ACL, as the README shows: the right credentials connect, a
wrong password is refused with a message that does not show it, and agv-sim runs with a
password file."""

from __future__ import annotations

import json
import logging
import queue
import subprocess
import sys

import pytest
import trustme

from agvtwin.adapters.vda5050.mosquitto import local_broker
from agvtwin.adapters.vda5050.mqtt import Broker, Client
from agvtwin.errors import ParameterError
from tests.adapters.conftest import need_mosquitto

USERS = {"master": "m-Secret-1", "fleet": "f-Secret-2"}
ACL = """\
user master
topic readwrite uagv/#

user fleet
topic write uagv/v2/+/+/state
topic write uagv/v2/+/+/visualization
topic write uagv/v2/+/+/connection
topic write uagv/v2/+/+/factsheet
topic read uagv/v2/+/+/order
topic read uagv/v2/+/+/instantActions
"""


def _agv_sim_is_heard(as_master: Broker, url: str, *extra: str) -> tuple[bytes, bytes]:
    """Run ``agv-sim`` with one AGV on ``url`` and wait until a master on ``as_master``
    hears it announce itself ONLINE; returns what the process printed."""
    got: queue.Queue[tuple[str, bytes]] = queue.Queue()
    master = Client(as_master, "master", lambda t, p: got.put((t, p)),
                    subscriptions=("uagv/v2/+/+/connection",))  # fmt: skip
    master.start()
    proc = subprocess.Popen(
        [sys.executable, "-m", "agvtwin", "agv-sim", "--broker", url, "--count", "1",
         "--scenario", "example-factory", "--seconds", "30", *extra],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE,
    )  # fmt: skip
    try:
        topic_name, payload = got.get(timeout=20)
        assert topic_name.endswith("agv-1/connection")
        assert json.loads(payload)["connectionState"] == "ONLINE"
    finally:
        proc.terminate()
        out, err = proc.communicate(timeout=20)
        master.stop()
    return out, err


@pytest.fixture
def secured():
    need_mosquitto()
    with local_broker(users=USERS, acl=ACL) as address:
        yield address


def test_a_wrong_password_is_refused_without_showing_it(secured, caplog) -> None:
    host, port = secured
    caplog.set_level(logging.DEBUG)
    with pytest.raises(ParameterError, match="refused") as refused:
        Client(Broker(host, port, username="master", password="guessed-9"), "m").start(timeout=5)
    assert "guessed-9" not in str(refused.value) and "guessed-9" not in caplog.text
    with pytest.raises(ParameterError, match="refused"):
        Client(Broker(host, port), "anonymous").start(timeout=5)


def test_agv_sim_runs_with_a_password_file_and_the_master_hears_it(secured, tmp_path) -> None:
    host, port = secured
    as_master = Broker(host, port, username="master", password=USERS["master"])
    secret = tmp_path / "fleet.password"
    secret.write_text(USERS["fleet"] + "\n")
    out, err = _agv_sim_is_heard(as_master, f"mqtt://{host}:{port}", "--username", "fleet",
                                 "--password-file", str(secret))  # fmt: skip
    assert USERS["fleet"] not in (out + err).decode()  # nor printed


@pytest.fixture
def over_tls(tmp_path):
    """A broker that speaks TLS only, its certificate signed by a CA of the test's own; yields
    (host, port, the CA's certificate file)."""
    need_mosquitto()
    ca = trustme.CA()
    cert = ca.issue_cert("127.0.0.1")
    chain, key, ca_file = tmp_path / "broker.pem", tmp_path / "broker.key", tmp_path / "ca.pem"
    chain.write_bytes(b"".join(blob.bytes() for blob in cert.cert_chain_pems))
    key.write_bytes(cert.private_key_pem.bytes())
    ca.cert_pem.write_to_path(str(ca_file))
    with local_broker(tls=(str(chain), str(key))) as (host, port):
        yield host, port, ca_file


def test_agv_sim_and_the_master_talk_over_tls_to_a_broker_they_trust(over_tls) -> None:
    host, port, ca_file = over_tls
    trusting = Broker(host, port, tls=True, ca_file=str(ca_file))
    _agv_sim_is_heard(trusting, f"mqtts://{host}:{port}", "--ca-file", str(ca_file))


def test_a_broker_whose_certificate_is_not_trusted_is_refused_with_what_to_do(over_tls) -> None:
    host, port, _ = over_tls
    with pytest.raises(ParameterError, match=r"not trusted.*--ca-file"):
        Client(Broker(host, port, tls=True), "master").start(timeout=5)
    with pytest.raises(ParameterError, match=r"refused|cannot reach"):  # plain MQTT: no answer
        Client(Broker(host, port), "plain").start(timeout=3)
