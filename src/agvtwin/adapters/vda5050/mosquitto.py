"""A local Eclipse Mosquitto for tests and benchmarks: Debian's broker on a free port of
127.0.0.1, with a configuration of its own, stopped by its process id.

``set_tcp_nodelay true`` matters: without it a QoS 1 round trip costs about 40 ms (Nagle's
algorithm holding the small packets back).
"""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from agvtwin.errors import AgvtwinError

MOSQUITTO = "/usr/sbin/mosquitto"


class BrokerError(AgvtwinError):
    """The broker cannot be started."""


def mosquitto_binary() -> str | None:
    """Where Mosquitto is installed (None: it is not)."""
    return MOSQUITTO if Path(MOSQUITTO).exists() else shutil.which("mosquitto")


def free_port() -> int:
    """A TCP port nothing listens on now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextmanager
def local_broker(
    port: int | None = None,
    users: dict[str, str] | None = None,
    acl: str | None = None,
    tls: tuple[str, str] | None = None,
) -> Iterator[tuple[str, int]]:
    """Run Mosquitto on 127.0.0.1 (a free port unless given) while the block runs; yields
    (host, port). With ``users`` (name: password) only they may connect; ``acl`` is the
    text of a Mosquitto ACL file (which user may read and write which topics); ``tls``
    (certificate file, key file) makes the listener speak TLS only.

    Raises:
        BrokerError: when Mosquitto is missing or does not start within 10 s.
    """
    binary = mosquitto_binary()
    if binary is None:
        raise BrokerError("mosquitto is missing: install it (Debian: apt-get install mosquitto)")
    port = port or free_port()
    with tempfile.TemporaryDirectory(prefix="agvtwin-mosquitto-") as folder:
        conf = Path(folder) / "mosquitto.conf"
        lines = [f"listener {port} 127.0.0.1", "set_tcp_nodelay true", "persistence false",
                 "max_queued_messages 100000", "log_dest stderr", "log_type error"]  # fmt: skip
        if tls is not None:
            lines += [f"certfile {tls[0]}", f"keyfile {tls[1]}"]
        if os.geteuid() == 0:  # as root it would turn into user mosquitto, who cannot read
            lines.append("user root")  # this folder's files
        if users:
            passwords = Path(folder) / "passwords"
            passwords.touch(mode=0o600)
            for name, password in users.items():
                subprocess.run([shutil.which("mosquitto_passwd") or "mosquitto_passwd", "-b",
                                str(passwords), name, password], check=True)  # fmt: skip
            lines += ["allow_anonymous false", f"password_file {passwords}"]
        else:
            lines.append("allow_anonymous true")
        if acl is not None:
            (Path(folder) / "acl").write_text(acl)
            lines.append(f"acl_file {Path(folder) / 'acl'}")
        conf.write_text("\n".join(lines) + "\n")
        proc = subprocess.Popen([binary, "-c", str(conf)], stderr=subprocess.PIPE)
        try:
            deadline = time.monotonic() + 10
            while True:
                try:
                    socket.create_connection(("127.0.0.1", port), timeout=0.2).close()
                    break
                except OSError as exc:
                    if proc.poll() is not None or time.monotonic() > deadline:
                        err = proc.stderr.read().decode() if proc.stderr else ""
                        raise BrokerError(f"mosquitto did not start: {err.strip()}") from exc
                    time.sleep(0.05)
            yield ("127.0.0.1", port)
        finally:
            proc.terminate()
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                proc.kill()
