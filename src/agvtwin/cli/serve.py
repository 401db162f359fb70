"""``agvtwin serve``: the twin and its fleet live in a browser page (or a recorded history)."""

from __future__ import annotations

import ipaddress
import os
import secrets
import socket
from pathlib import Path
from typing import Annotated

import typer

from agvtwin.adapters.vda5050.orders import INTERFACE
from agvtwin.cli.broker import fleet_broker
from agvtwin.cli.output import console as make_console
from agvtwin.errors import ParameterError
from agvtwin.gui.live import Source, check_speed, live_run
from agvtwin.gui.replay import replay_run
from agvtwin.gui.server import create_app
from agvtwin.sim.engine import SIM_PLANNERS
from agvtwin.sim.scenario import find_scenario
from agvtwin.twin.history import History, HistoryError, database_url

DEFAULT_SCENARIO = "factory-twin"
LIVE_DURATION = 24 * 3600.0
"""Seconds a served run lasts unless told otherwise (missions are drawn over it)."""
TOKEN_VARIABLE = "AGVTWIN_TOKEN"


def serve_command(
    scenario: Annotated[
        str,
        typer.Argument(
            metavar="[SCENARIO]",
            help="A scenario YAML file or the name of a shipped one (default: factory-twin).",
        ),
    ] = DEFAULT_SCENARIO,
    host: Annotated[
        str, typer.Option(help="Address to listen on; anything but loopback needs --token.")
    ] = "127.0.0.1",
    port: Annotated[int, typer.Option(help="Port to listen on.")] = 8765,
    token: Annotated[
        str | None,
        typer.Option(
            help=f"The token actions need (default: ${TOKEN_VARIABLE}, else a new one).",
            show_default=False,
        ),
    ] = None,
    speed: Annotated[float, typer.Option(help="Times real time at the start (0.1 to 50).")] = 1.0,
    duration: Annotated[
        float | None,
        typer.Option(help="Simulated seconds to run (default: 24 hours).", show_default=False),
    ] = None,
    agvs: Annotated[
        int | None,
        typer.Option(help="Number of AGVs (default: the scenario's).", show_default=False),
    ] = None,
    planner: Annotated[
        str | None,
        typer.Option(
            help=f"Fleet planner: {', '.join(SIM_PLANNERS)} (default: the scenario's).",
            show_default=False,
        ),
    ] = None,
    seed: Annotated[
        int | None, typer.Option(help="Seed (default: the scenario's).", show_default=False)
    ] = None,
    db: Annotated[
        str | None,
        typer.Option(
            help="Store the twin's history here (SQLite file or postgresql:// URL).",
            show_default=False,
        ),
    ] = None,
    vda5050: Annotated[
        str | None,
        typer.Option(
            "--vda5050",
            help="Drive the AGVs on this VDA 5050 broker (mqtt://HOST:PORT, mqtts:// for TLS) "
            "instead of simulating them; their serial numbers are agv-1, agv-2, ...",
            show_default=False,
        ),
    ] = None,
    username: Annotated[
        str | None, typer.Option(help="Broker user name.", show_default=False)
    ] = None,
    password_file: Annotated[
        Path | None,
        typer.Option(help="A file holding the broker password (never logged).", show_default=False),
    ] = None,
    tls: Annotated[bool, typer.Option(help="Connect to the broker over TLS.")] = False,
    ca_file: Annotated[
        Path | None,
        typer.Option(
            help="CA certificate to check the broker's (default: the system's).", show_default=False
        ),
    ] = None,
    interface: Annotated[str, typer.Option(help="The VDA 5050 topics' first level.")] = INTERFACE,
    replay: Annotated[
        str | None,
        typer.Option(
            help="Open a recorded history (of `simulate --db`) with a time slider instead of "
            "running the fleet; SCENARIO then names its floor if the history's is not shipped.",
            show_default=False,
        ),
    ] = None,
) -> None:
    """Run the digital twin with its fleet and watch and steer it in a browser."""
    check_speed(speed)
    if not 0 < port < 65536:
        raise ParameterError(f"--port must be between 1 and 65535, got {port}")
    token = token or os.environ.get(TOKEN_VARIABLE) or None
    if not _loopback(host) and token is None:
        raise ParameterError(
            f"--host {host} lets other machines in: give a --token (or set {TOKEN_VARIABLE}) so "
            "that only those who have it can act"
        )
    if token is None:
        token = secrets.token_urlsafe(16)
    _check_port(host, port)
    if replay is not None:
        source = _replay(replay, scenario, speed)
    else:
        broker = None
        if vda5050 is not None:
            if speed != 1.0:
                raise ParameterError("a real fleet runs in real time: leave out --speed")
            broker = fleet_broker(vda5050, username, password_file, tls, ca_file)
        elif username or password_file or tls or ca_file:
            raise ParameterError("--username, --password-file, --tls and --ca-file need --vda5050")
        history = History(db) if db is not None else None
        path = find_scenario(scenario)
        source = live_run(path, speed, duration or LIVE_DURATION, agvs, planner, seed, history,
                          broker, interface)  # fmt: skip
    import uvicorn  # here: the other commands do not need the web server

    app = create_app(source, token)
    console = make_console()
    shown = "127.0.0.1" if host in ("0.0.0.0", "::") else host
    what = f"replay of {replay}" if replay is not None else f"{scenario}, live"
    if vda5050 is not None and replay is None:
        what += f", the VDA 5050 fleet on {broker}"
    console.print(f"agvtwin: {what} at [bold]http://{shown}:{port}/?token={token}[/bold]")
    console.print(f"  API: http://{shown}:{port}/api (OpenAPI: /openapi.json)   Ctrl+C stops")
    source.start()
    try:
        uvicorn.run(app, host=host, port=port, log_level="warning")
    finally:
        source.stop()


def _check_port(host: str, port: int) -> None:
    """Refuse a port something else listens on, before the address is printed."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, port))
        except OSError as exc:
            raise ParameterError(
                f"cannot listen on {host}:{port} ({exc.strerror}): another agvtwin serve may "
                "run there; stop it or give --port N"
            ) from exc


def _loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _replay(db: str, scenario: str, speed: float) -> Source:
    if database_url(db).startswith("sqlite") and not Path(db).is_file():
        raise HistoryError(f"{db}: no such history database (agvtwin simulate --db {db} makes one)")
    return replay_run(db, scenario, speed)
