"""The MQTT edge of VDA 5050: broker addresses and clients (paho-mqtt), for the master control
and the simulated AGVs alike.

A :class:`Client` keeps its connection in paho's network thread, reconnects by itself when
the broker goes away, and hands every message it receives to one callback as ``(topic,
payload)``; what the message means is for the caller. Credentials never reach the log.
"""

from __future__ import annotations

import logging
import ssl
import threading
from collections.abc import Callable
from dataclasses import dataclass
from urllib.parse import urlsplit

import paho.mqtt.client as paho
from paho.mqtt.enums import CallbackAPIVersion

from agvtwin.adapters.vda5050.orders import QOS, RETAINED
from agvtwin.errors import ParameterError

log = logging.getLogger(__name__)
Receiver = Callable[[str, bytes], None]


@dataclass(frozen=True)
class Broker:
    """Where the broker is: ``mqtt://HOST:PORT`` (or ``mqtts://`` for TLS), with optional
    credentials (the password is never shown)."""

    host: str
    port: int = 1883
    tls: bool = False
    username: str | None = None
    password: str | None = None
    ca_file: str | None = None
    """The CA certificate that signed the broker's (TLS; None: the system's)."""

    @classmethod
    def parse(cls, url: str, username: str | None = None, password: str | None = None) -> Broker:
        """A broker from ``mqtt://HOST[:PORT]`` (1883; ``mqtts://`` 8883).

        Raises:
            ParameterError: for another scheme or no host.
        """
        parts = urlsplit(url)
        if parts.scheme not in ("mqtt", "mqtts") or not parts.hostname:
            raise ParameterError(f"{url!r} is no broker address: write mqtt://HOST:PORT")
        tls = parts.scheme == "mqtts"
        port = parts.port or (8883 if tls else 1883)
        return cls(
            parts.hostname, port, tls, username or parts.username, password or parts.password
        )

    def __repr__(self) -> str:  # the password stays out of every log and traceback
        return f"Broker({self})"

    def __str__(self) -> str:
        user = f"{self.username}@" if self.username else ""
        return f"{'mqtts' if self.tls else 'mqtt'}://{user}{self.host}:{self.port}"


class Client:
    """One MQTT connection.

    Args:
        broker: where to connect.
        client_id: the MQTT client id (unique on the broker).
        on_message: called with ``(topic, payload)`` for each message received, in paho's
            thread.
        will: ``(topic, payload)`` the broker publishes (retained, QoS 1) if the connection
            breaks: VDA 5050's CONNECTIONBROKEN.
        subscriptions: topic filters to subscribe to, again after each reconnection.
        on_connect: called after each (re)connection, in paho's thread (an AGV announces
            itself again: a restarted broker has lost its retained messages).
    """

    def __init__(
        self,
        broker: Broker,
        client_id: str,
        on_message: Receiver | None = None,
        will: tuple[str, bytes] | None = None,
        subscriptions: tuple[str, ...] = (),
        on_connect: Callable[[], None] | None = None,
    ) -> None:
        self.broker = broker
        self.on_connect = on_connect
        self.subscriptions = subscriptions
        self.connected = threading.Event()
        self.refused: str | None = None
        """Why the broker refused the connection (bad credentials, not authorised)."""
        self._answered = threading.Event()
        self._receiver = on_message
        self._paho = paho.Client(CallbackAPIVersion.VERSION2, client_id=client_id)
        if broker.username is not None:
            self._paho.username_pw_set(broker.username, broker.password)
        if broker.tls:
            self._paho.tls_set(ca_certs=broker.ca_file)
        if will is not None:
            self._paho.will_set(will[0], will[1], qos=1, retain=True)
        self._paho.on_connect = self._connected
        self._paho.on_disconnect = self._disconnected
        self._paho.on_message = self._message
        self._paho.reconnect_delay_set(min_delay=1, max_delay=5)

    def start(self, timeout: float = 10.0) -> None:
        """Connect and start the network thread; waits until connected.

        Raises:
            ParameterError: when the broker cannot be reached in ``timeout`` seconds.
        """
        try:
            self._paho.connect(self.broker.host, self.broker.port, keepalive=10)
        except ssl.SSLCertVerificationError as exc:
            raise ParameterError(
                f"the MQTT broker {self.broker} is not trusted: {exc.verify_message}; name the "
                "CA that signed its certificate with --ca-file"
            ) from exc
        except OSError as exc:
            raise ParameterError(f"cannot reach the MQTT broker {self.broker}: {exc}") from exc
        self._paho.loop_start()
        self._answered.wait(timeout)
        if not self.connected.is_set():
            self.stop()
            why = self.refused or f"no answer within {timeout:g} s"
            raise ParameterError(f"the MQTT broker {self.broker} refused the connection: {why}")

    def stop(self) -> None:
        """Disconnect cleanly (the broker does not send the will) and stop the thread."""
        self._paho.disconnect()
        self._paho.loop_stop()

    def publish(self, topic: str, payload: bytes, name: str) -> None:
        """Send ``payload`` on ``topic`` with the QoS and retained flag VDA 5050 gives the
        topic kind ``name`` (``state``, ``connection``, ...)."""
        self._paho.publish(topic, payload, qos=QOS.get(name, 0), retain=name in RETAINED)

    def _connected(self, client: object, userdata: object, flags: object, reason: object,
                   properties: object) -> None:  # fmt: skip
        if getattr(reason, "is_failure", False):
            self.refused = str(reason)
            log.warning("MQTT broker %s refused the connection: %s", self.broker, reason)
            if not self._answered.is_set():  # at start: no retrying with credentials that fail
                self._paho.disconnect()
                self._answered.set()
            return  # later (a broker restarting, say): paho keeps trying
        for topic in self.subscriptions:
            self._paho.subscribe(topic, qos=1)
        self.connected.set()
        self._answered.set()
        if self.on_connect is not None:
            self.on_connect()

    def _disconnected(self, client: object, userdata: object, flags: object, reason: object,
                      properties: object) -> None:  # fmt: skip
        self.connected.clear()
        log.info("MQTT connection to %s lost (%s); reconnecting", self.broker, reason)

    def _message(self, client: object, userdata: object, message: paho.MQTTMessage) -> None:
        if self._receiver is None:
            return
        try:
            self._receiver(message.topic, bytes(message.payload))
        except Exception:  # one bad message must not end the connection's thread
            log.exception("a message on %s could not be handled", message.topic)
