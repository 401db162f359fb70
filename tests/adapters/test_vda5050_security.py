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

from agvtwin.adapters.vda5050.mosquitto import local_broker, mosquitto_binary
from agvtwin.adapters.vda5050.mqtt import Broker, Client
from agvtwin.errors import ParameterError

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


@pytest.fixture
def secured():
    if mosquitto_binary() is None:
        pytest.skip("mosquitto is missing (scripts/test installs it when run as root on Debian)")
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
    got: queue.Queue[tuple[str, bytes]] = queue.Queue()
    as_master = Broker(host, port, username="master", password=USERS["master"])
    master = Client(as_master, "master", lambda t, p: got.put((t, p)),
                    subscriptions=("uagv/v2/+/+/connection",))  # fmt: skip
    master.start()
    secret = tmp_path / "fleet.password"
    secret.write_text(USERS["fleet"] + "\n")
    proc = subprocess.Popen(
        [sys.executable, "-m", "agvtwin", "agv-sim", "--broker", f"mqtt://{host}:{port}",
         "--count", "1", "--scenario", "example-factory", "--username", "fleet",
         "--password-file", str(secret), "--seconds", "30"],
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
    assert USERS["fleet"] not in (out + err).decode()  # nor printed
