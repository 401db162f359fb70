"""``agvtwin agv-sim``: simulated AGVs that speak VDA 5050 over an MQTT broker."""

from __future__ import annotations

import logging
import signal
from pathlib import Path
from typing import Annotated

import typer

from agvtwin.adapters.vda5050.agv_sim import (
    VERSIONS,
    SimulatedFleet,
    fleet_from_scenario,
)
from agvtwin.adapters.vda5050.orders import INTERFACE, topic_major
from agvtwin.cli.broker import fleet_broker
from agvtwin.cli.output import console as make_console
from agvtwin.errors import ParameterError
from agvtwin.sim.scenario import find_scenario


def agv_sim_command(
    broker: Annotated[
        str, typer.Option(help="The broker: mqtt://HOST:PORT.")
    ] = "mqtt://127.0.0.1:1883",
    count: Annotated[
        int | None,
        typer.Option(help="Number of AGVs (default: the scenario's fleet).", show_default=False),
    ] = None,
    scenario: Annotated[
        str, typer.Option(help="Where they start and what they are (a scenario name or file).")
    ] = "factory-twin",
    interface: Annotated[str, typer.Option(help="The topics' first level.")] = INTERFACE,
    username: Annotated[
        str | None, typer.Option(help="Broker user name.", show_default=False)
    ] = None,
    password_file: Annotated[
        Path | None, typer.Option(help="A file holding the broker password.", show_default=False)
    ] = None,
    seconds: Annotated[
        float | None,
        typer.Option(
            help="Stop after this many seconds (default: run until Ctrl+C).", show_default=False
        ),
    ] = None,
    serials: Annotated[
        str | None,
        typer.Option(
            help="Run only these of the fleet's AGVs (comma-separated serial numbers, e.g. "
            "agv-2): the others may run in other processes.",
            show_default=False,
        ),
    ] = None,
    manufacturer: Annotated[
        str,
        typer.Option(
            help="Their manufacturer (topics and headers), where the scenario lists none."
        ),
    ] = "agvtwin",
    at: Annotated[
        str | None,
        typer.Option(
            help="X,Y,THETA: where the one AGV run stands (map metres, radians): an AGV "
            "restarted where it stopped.",
            show_default=False,
        ),
    ] = None,
    version: Annotated[
        str,
        typer.Option(
            "--version",
            help="The VDA 5050 version they speak: 2.0, 2.1 or 3.0 (3.0: with RELEASE and "
            "BLOCKED zones, topics .../v3/...).",
        ),
    ] = "2.1",
    tls: Annotated[bool, typer.Option(help="Connect to the broker over TLS.")] = False,
    ca_file: Annotated[
        Path | None,
        typer.Option(help="CA certificate to check the broker's.", show_default=False),
    ] = None,
) -> None:
    """Run simulated AGVs as VDA 5050 2.0, 2.1 or 3.0 clients: they announce themselves, take
    orders and instant actions (and 3.0 zone sets and grants), drive, and report their
    state."""
    if count is not None and count < 1:
        raise ParameterError(f"--count must be at least 1, got {count}")
    if version not in VERSIONS:
        raise ParameterError(f"--version {version!r}: one of {', '.join(VERSIONS)}")
    logging.basicConfig(level=logging.WARNING, format="agv-sim: %(message)s")
    target = fleet_broker(broker, username, password_file, tls, ca_file)
    vehicles = fleet_from_scenario(find_scenario(scenario), count, manufacturer)
    if serials is not None:
        wanted = [x.strip() for x in serials.split(",") if x.strip()]
        known = {v.serial for v in vehicles}
        for name in wanted:
            if name not in known:
                raise ParameterError(f"--serials: no AGV {name!r}; the fleet is "
                                     f"{', '.join(v.serial for v in vehicles)}")  # fmt: skip
        vehicles = [v for v in vehicles if v.serial in wanted]
    if at is not None:
        if len(vehicles) != 1:
            raise ParameterError("--at places one AGV: give --serials with one serial number")
        try:
            x, y, theta = (float(p) for p in at.split(","))
        except ValueError:
            raise ParameterError(f"--at {at!r}: write X,Y,THETA (three numbers)") from None
        vehicles[0].x, vehicles[0].y, vehicles[0].theta = x, y, theta
    fleet = SimulatedFleet(target, vehicles, interface, version=VERSIONS[version])
    fleet.start()
    console = make_console()
    names = ", ".join(f"{v.manufacturer}/{v.serial}" for v in vehicles)
    major = topic_major(VERSIONS[version])
    console.print(f"agv-sim: {len(vehicles)} AGVs ({names}) on {target}, VDA 5050 {version}, "
                  f"topics {interface}/{major}/MANUFACTURER/SERIAL/... (Ctrl+C stops)")  # fmt: skip
    signal.signal(signal.SIGTERM, lambda *_: fleet.halt())
    try:
        fleet.run(seconds)
    except KeyboardInterrupt:
        pass
    finally:
        fleet.stop()
