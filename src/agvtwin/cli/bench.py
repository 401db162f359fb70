"""``agvtwin bench ...``: benchmark commands that print a table and write JSON or CSV."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from agvtwin.bench.data import shared_dir
from agvtwin.bench.floor import GOAL_RATIO, as_rows, run_floor_bench
from agvtwin.bench.machine import describe_machine, machine_info
from agvtwin.cli.output import console as make_console
from agvtwin.errors import ExportError, ParameterError

app = typer.Typer(
    help="Measure speed and quality on public maps and benchmarks (../shared by default, or "
    "$AGVTWIN_SHARED).",
    no_args_is_help=True,
)

AWS_MAP = "maps/aws_small_warehouse/002/map.yaml"


def write_rows(path: Path, rows: list[dict[str, object]], meta: dict[str, object]) -> None:
    """Results as JSON (with the machine) or CSV, by the file's suffix."""
    if path.suffix.lower() == ".csv":
        with open(path, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
    elif path.suffix.lower() == ".json":
        path.write_text(json.dumps({"machine": meta, "results": rows}, indent=2) + "\n")
    else:
        raise ExportError(f"{path}: benchmark results are written as .json or .csv")


@app.command("floor")
def floor_bench(
    aws_map: Annotated[
        Path | None,
        typer.Option(
            help=f"The AWS warehouse map YAML (default: SHARED/{AWS_MAP}; skipped when missing).",
            show_default=False,
        ),
    ] = None,
    size: Annotated[int, typer.Option(help="Side in pixels of the generated map.")] = 8000,
    repeat: Annotated[int, typer.Option(help="Runs per map; the best is reported.")] = 5,
    out: Annotated[
        Path | None,
        typer.Option(
            help="Also write the figures: .json (with the machine) or .csv.", show_default=False
        ),
    ] = None,
) -> None:
    """Time reading, zoning and graph building against a raw numpy.fromfile of the same file."""
    if size < 100 or repeat < 1:
        raise ParameterError("--size must be at least 100 pixels and --repeat at least 1")
    console = make_console()
    console.print(f"machine: {describe_machine()}")
    aws_map = aws_map if aws_map is not None else shared_dir() / AWS_MAP
    found = aws_map if aws_map.is_file() else None
    if found is None:
        console.print(f"[yellow]{aws_map} not found: benchmarking the generated map only[/]")
    with console.status("benchmarking ..."):
        results = run_floor_bench(found, size, repeat)
    table = Table(title=f"agvtwin bench floor (best of {repeat}, milliseconds)")
    for col in (
        "map",
        "pixels",
        "zones",
        "raw read",
        "read",
        "zone",
        "components",
        "graph",
        "total",
        f"total / raw (goal <= {GOAL_RATIO:g})",
    ):
        table.add_column(col, justify="left" if col in ("map", "pixels") else "right")
    for r in results:
        table.add_row(
            r.name,
            r.pixels,
            f"{r.zones} ({r.zone_size:g} m)",
            f"{r.raw_read_ms:.1f}",
            f"{r.read_ms:.1f}",
            f"{r.zone_ms:.1f}",
            f"{r.components_ms:.1f}",
            f"{r.graph_ms:.1f}",
            f"{r.total_ms:.1f}",
            f"{r.ratio:.2f}",
        )
    console.print(table)
    if out is not None:
        write_rows(out, as_rows(results), dict(machine_info()))
        console.print(f"written {out}")
