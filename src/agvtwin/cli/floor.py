"""``agvtwin floor``: build the zone graph of a map and show or export it."""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.table import Table

from agvtwin.cli.output import console as make_console
from agvtwin.errors import ParameterError
from agvtwin.floor.domain import Pose
from agvtwin.strict_json import dumps

if TYPE_CHECKING:
    from agvtwin.floor.model import FloorModel


def parse_origin(text: str | None) -> Pose | None:
    """``"x,y"`` or ``"x,y,yaw"`` (metres, radians) as a pose."""
    if text is None:
        return None
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) not in (2, 3):
        raise ParameterError(f"--origin must be 'x,y' or 'x,y,yaw' (metres, radians), got {text!r}")
    return Pose(*values)


def floor_command(
    map_path: Annotated[
        Path | None,
        typer.Argument(
            metavar="MAP",
            help="ROS map YAML, MovingAI .map, or PGM/PNG image (with --resolution). "
            "Default: the built-in example factory.",
            show_default=False,
        ),
    ] = None,
    zone_size: Annotated[
        float, typer.Option("--zone-size", "-z", help="Zone side in metres.")
    ] = 1.0,
    free_fraction: Annotated[
        float,
        typer.Option(
            help="Share of a zone's pixels that must be free (unknown counts as occupied)."
        ),
    ] = 1.0,
    wait: Annotated[
        float, typer.Option("--wait", "-w", help="Wait parameter W on H's diagonal.")
    ] = 1.0,
    align: Annotated[
        bool,
        typer.Option(
            help="Turn the zone grid to the dominant wall direction and shift it for whole aisles."
        ),
    ] = False,
    largest_component: Annotated[
        bool, typer.Option(help="Keep only the biggest connected part of the floor.")
    ] = False,
    crop: Annotated[
        bool | None,
        typer.Option(
            "--crop/--no-crop",
            help="Crop to the free zones (default: yes, except for MovingAI maps).",
            show_default=False,
        ),
    ] = None,
    resolution: Annotated[
        float | None,
        typer.Option(
            help="Metres per pixel of a plain image (or per cell of a MovingAI map).",
            show_default=False,
        ),
    ] = None,
    origin: Annotated[
        str | None,
        typer.Option(
            help="World pose 'x,y[,yaw]' of the lower-left corner of a plain image.",
            show_default=False,
        ),
    ] = None,
    out: Annotated[
        list[Path] | None,
        typer.Option(
            "--out",
            "-o",
            help="Write the model; the suffix picks the format: .npz .mtx .graphml "
            ".json .map .png. Repeat for several.",
            show_default=False,
        ),
    ] = None,
    png: Annotated[
        Path | None,
        typer.Option(help="Draw the zone grid over the map into a PNG file.", show_default=False),
    ] = None,
    as_json: Annotated[
        bool,
        typer.Option(
            "--json", help="Print one JSON object with the figures instead of the summary."
        ),
    ] = False,
) -> None:
    """Cut a floor map into zones and build its graph model (the adjacency matrix H of eq. 1)."""
    from agvtwin.floor.example import example_map_path  # here: --help need not load them
    from agvtwin.floor.model import FloorOptions, build_floor
    from agvtwin.floor.readers import read_map

    path = map_path if map_path is not None else example_map_path()
    grid = read_map(path, resolution=resolution, origin=parse_origin(origin))
    options = FloorOptions(
        zone_size=zone_size,
        free_fraction=free_fraction,
        wait=wait,
        align=align,
        largest_component=largest_component,
        crop=crop,
    )
    model = build_floor(grid, options)
    exact = zone_size / grid.resolution
    if grid.cells_are_zones and model.zones.zone_px > 1:
        print(
            f"agvtwin: note: {model.zones.zone_px}x{model.zones.zone_px} map cells make one zone; "
            f"use --zone-size {grid.resolution:g} for one zone per cell",
            file=sys.stderr,
        )
    elif not math.isclose(exact, round(exact), rel_tol=1e-6):
        print(
            f"agvtwin: note: zone size {zone_size:g} m is {exact:.2f} pixels at "
            f"{grid.resolution:g} m/px; using {model.zones.zone_px} px = "
            f"{model.zones.zone_size:g} m",
            file=sys.stderr,
        )
    targets = [*(out or []), *([png] if png else [])]
    if targets:
        from agvtwin.floor.export import write_floor  # only then: its formats load scipy.io

        for target in targets:
            write_floor(model, target)
    if as_json:
        print(dumps(model.summary()))
    else:
        _print_summary(model, [*(out or []), *([png] if png else [])])


def _print_summary(model: FloorModel, written: list[Path]) -> None:
    s = model.summary()
    console = make_console()
    table = Table(title=f"Floor model of {s['map']}", show_header=False, title_justify="left")
    table.add_column(style="bold")
    table.add_column()
    table.add_row(
        "zone grid",
        f"{s['rows']} rows x {s['cols']} columns = {s['zones']} zones "
        f"of {s['zone_size']:g} m ({s['zone_px']} px at {s['resolution']:g} m/px)",
    )
    table.add_row(
        "free zones",
        f"{s['zones_free']} ({100 * s['zones_free'] / s['zones']:.0f} %), "
        f"at least {100 * s['free_fraction']:g} % of their pixels free",
    )
    table.add_row("edges", f"{s['edges']} between neighbouring zones, wait W = {s['wait']:g}")
    comps = f"{s['components']}"
    if s["components"] > 1:
        comps += f" (largest {s['largest_component']} zones; --largest-component keeps it alone)"
    table.add_row("components", comps)
    table.add_row(
        "alignment",
        f"turned {s['angle_deg']:g} degrees"
        if s["angle_deg"]
        else (
            "square to the walls"
            if model.options.align
            else "image axes (use --align for a map scanned at an angle)"
        ),
    )
    corner = s["corner"]
    table.add_row("zone (0, 0)", f"top-left corner at x = {corner[0]:.3f} m, y = {corner[1]:.3f} m")
    for path in written:
        table.add_row("written", str(path))
    console.print(table)
