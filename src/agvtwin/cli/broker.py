"""The broker options ``serve --vda5050`` and ``agv-sim --broker`` share."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from agvtwin.adapters.vda5050.mqtt import Broker
from agvtwin.errors import ParameterError


def fleet_broker(
    url: str,
    username: str | None,
    password_file: Path | None,
    tls: bool = False,
    ca_file: Path | None = None,
) -> Broker:
    """The broker of ``--vda5050`` (or ``--broker``) with its credentials: the password is
    read from a file, so that it is in no command line and no log."""
    password = None
    if password_file is not None:
        if not password_file.is_file():
            raise ParameterError(f"--password-file {password_file}: no such file")
        password = password_file.read_text().strip()
    if ca_file is not None and not ca_file.is_file():
        raise ParameterError(f"--ca-file {ca_file}: no such file")
    broker = Broker.parse(url, username, password)
    if tls or ca_file is not None:
        broker = replace(broker, tls=True, ca_file=str(ca_file) if ca_file else None)
    return broker
