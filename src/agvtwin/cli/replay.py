"""``agvtwin replay``: rebuild the twin from its history as it was at a given time."""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.table import Table

from agvtwin.cli.output import console as make_console
from agvtwin.errors import ParameterError
from agvtwin.gui.view import vehicle_label
from agvtwin.physical.model import AgvParams
from agvtwin.strict_json import dumps
from agvtwin.twin.history import History, HistoryError, database_url
from agvtwin.twin.model import TwinSnapshot, replay
from agvtwin.twin.plots import charge_curves, draw_charge


def replay_command(
    db: Annotated[
        str, typer.Argument(help="The twin's history: a SQLite file or a postgresql:// URL.")
    ],
    at: Annotated[
        float | None,
        typer.Option(help="Seconds on the twin's clock (default: the end).", show_default=False),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the snapshot as JSON.")] = False,
    battery_png: Annotated[
        Path | None,
        typer.Option(
            help="Draw every AGV's state of charge up to --at as a PNG.", show_default=False
        ),
    ] = None,
) -> None:
    """Show the digital twin as it was at time --at, rebuilt from its stored events."""
    if database_url(db).startswith("sqlite") and not Path(db).is_file():
        raise HistoryError(f"{db}: no such history database (agvtwin simulate --db {db} makes one)")
    if at is not None and at < 0:
        raise ParameterError(f"--at must be >= 0 seconds, got {at}")
    if battery_png is not None and not battery_png.parent.is_dir():
        raise ParameterError(f"--battery-png {battery_png}: the folder does not exist")
    history = History(db, create=False)
    try:
        snapshot = replay(history.events(until=at))
        last = history.last_time()
        info = history.info()
        if battery_png is not None:
            curves = charge_curves(history.events(until=at))
            battery = float(info.get("battery_wh", AgvParams.battery_wh))
            title = f"{info.get('scenario', db)}: state of charge"
            draw_charge(curves, battery, info.get("reserve"), title).save(battery_png)
    finally:
        history.close()
    if as_json:
        print(dumps(snapshot_record(snapshot), indent=1))
        return
    _print(snapshot, at, last)


def snapshot_record(s: TwinSnapshot) -> dict[str, Any]:
    """A snapshot as JSON-ready values."""
    return {
        "t": s.t,
        "events": s.events,
        "map_version": s.map_version,
        "blocked": sorted(list(z) for z in s.blocked),
        "closed": sorted(list(z) for z in s.closed),
        "agvs": {
            name: {**asdict(a), "status": str(a.status), "path": [list(z) for z in a.path]}
            for name, a in sorted(s.agvs.items())
        },
    }


def _print(s: TwinSnapshot, at: float | None, last: float | None) -> None:
    console = make_console()
    when = f"t = {s.t:.1f} s" + (f" (asked for {at:g} s)" if at is not None else "")
    table = Table(title=f"the twin at {when}: {s.events} events, history to {last or 0:.1f} s",
                  title_justify="left")  # fmt: skip
    for column in ("AGV", "vehicle", "status", "zone", "x, y (m)", "speed", "charge Wh",
                   "odometer m", "mission", "delivered", "fault / alarm"):  # fmt: skip
        table.add_column(column)
    for name, a in sorted(s.agvs.items()):
        table.add_row(
            name, vehicle_label(a.manufacturer, a.serial_number), str(a.status), str(a.zone),
            f"{a.x:.2f}, {a.y:.2f}", f"{a.speed:.2f}",
            f"{a.charge_wh:.0f}", f"{a.odometer_m:.0f}", str(a.mission), str(a.delivered),
            a.fault or a.alarm or "",
        )  # fmt: skip
    console.print(table)
    console.print(
        f"map version {s.map_version}; closed by the latest map: "
        f"{sorted(s.closed) or 'none'}; blocked by operators: {sorted(s.blocked) or 'none'}"
    )
