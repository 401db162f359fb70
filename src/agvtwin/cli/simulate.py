"""``agvtwin simulate`` and ``agvtwin scenarios``: run the whole stack on a scenario."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from agvtwin.app import build
from agvtwin.cli.output import console as make_console
from agvtwin.cli.output import step_progress
from agvtwin.errors import ParameterError
from agvtwin.sim.engine import SIM_PLANNERS
from agvtwin.sim.report import report, write_heatmap, write_record
from agvtwin.sim.scenario import find_scenario, load_scenario, shipped_scenarios
from agvtwin.strict_json import dumps
from agvtwin.twin.history import History

DEFAULT_SCENARIO = "example-factory"


def simulate_command(
    scenario: Annotated[
        str,
        typer.Argument(
            metavar="[SCENARIO]",
            help="A scenario YAML file, or the name of a shipped one (see `agvtwin scenarios`).",
        ),
    ] = DEFAULT_SCENARIO,
    duration: Annotated[
        float | None,
        typer.Option(help="Simulated seconds (default: the scenario's).", show_default=False),
    ] = None,
    planner: Annotated[
        str | None,
        typer.Option(
            help=f"Fleet planner: {', '.join(SIM_PLANNERS)} (default: the scenario's).",
            show_default=False,
        ),
    ] = None,
    agvs: Annotated[
        int | None,
        typer.Option(
            help="Number of AGVs, spread over free zones (default: the scenario's fleet).",
            show_default=False,
        ),
    ] = None,
    seed: Annotated[
        int | None, typer.Option(help="Seed (default: the scenario's).", show_default=False)
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option("--out", "-o", help="Write the figures as JSON.", show_default=False),
    ] = None,
    record: Annotated[
        Path | None,
        typer.Option(
            help="Write every AGV's trajectory as CSV (world frame) for replay.",
            show_default=False,
        ),
    ] = None,
    record_every: Annotated[float, typer.Option(help="Seconds between recorded poses.")] = 0.5,
    heatmap: Annotated[
        Path | None,
        typer.Option(help="Draw the time AGVs spent in each zone as a PNG.", show_default=False),
    ] = None,
    db: Annotated[
        str | None,
        typer.Option(
            help="Store the twin's history in this SQLite file (or a postgresql:// URL); "
            "a history with events is continued from where it ends.",
            show_default=False,
        ),
    ] = None,
    layers: Annotated[
        str | None,
        typer.Option(
            help="Control layers in the twin: 'second' (the AGVs do their maneuvers on board) "
            "or 'first,second' (the twin sends trajectories); default: the scenario's.",
            show_default=False,
        ),
    ] = None,
    latency: Annotated[
        float | None,
        typer.Option(
            help="Seconds each message between twin and AGVs takes (default: the scenario's).",
            show_default=False,
        ),
    ] = None,
) -> None:
    """Simulate the fleet on a scenario through its digital twin: planner, maneuvers, AGV
    physics, sensors, map updates and the twin's services together."""
    if duration is not None and not duration > 0:
        raise ParameterError(f"--duration must be > 0 seconds, got {duration}")
    if agvs is not None and agvs < 1:
        raise ParameterError(f"--agvs must be at least 1, got {agvs}")
    if planner is not None and planner not in SIM_PLANNERS:
        raise ParameterError(f"unknown --planner {planner!r}; choose {', '.join(SIM_PLANNERS)}")
    if latency is not None and not 0 <= latency <= 10:
        raise ParameterError(f"--latency must be between 0 and 10 seconds, got {latency}")
    in_twin = None if layers is None else [x.strip() for x in layers.split(",") if x.strip()]
    if not record_every > 0:
        raise ParameterError(f"--record-every must be > 0 seconds, got {record_every}")
    for name, target in (("--out", out), ("--record", record), ("--heatmap", heatmap)):
        if target is not None and not target.parent.is_dir():
            raise ParameterError(
                f"{name} {target}: the folder {target.parent} does not exist; create it first"
            )
    path = find_scenario(scenario)
    spec = load_scenario(path)
    history = History(db) if db is not None else None
    wired = build(spec, path.parent, agvs, duration, seed, planner, history,
                  record_every if record is not None else None, in_twin, latency)  # fmt: skip
    sim, twin, options = wired.sim, wired.twin, wired.options
    assert sim is not None  # build() always simulates
    console = make_console()
    if twin.resumed:
        console.print(f"continuing the history in {db} from t = {options.start:.1f} s")
    total = round(options.duration)
    t0 = time.perf_counter()
    description = f"{spec.name}: {sim.n} AGVs, {options.planner}"
    with step_progress(console, description, total, unit="simulated seconds") as update:
        update(int(options.start), "")
        wired.run(lambda t: update(int(t), f"{sim.metrics.missions_completed} missions done"))
    wall = time.perf_counter() - t0
    figures = report(sim, wall)
    # the simulation's figures cover this run, from start_seconds on: its distance too (the
    # odometers went on from the history's); twin.kpis covers the whole run
    figures["distance_m"] = float(sim.state.odometer.sum() - sum(sim.setup.odometers or ()))
    summary = twin.summary()
    figures["map_updates"] = summary["map_updates"]
    figures["alarms"] = summary["monitor"]["alarms"]  # type: ignore[index]
    figures["twin"] = summary
    if out is not None:
        out.write_text(dumps(figures, indent=1) + "\n")
    rows = write_record(sim, str(record)) if record is not None else 0
    if heatmap is not None:
        write_heatmap(sim, str(heatmap), f"{spec.name}: {sim.n} AGVs, {sim.t:.0f} s")
    if history is not None:
        history.close()
    _print_summary(console, spec.name, figures, out, record, rows)
    if heatmap is not None:
        console.print(f"zone occupancy drawn into {heatmap}")


def _print_summary(
    console: object,
    name: str,
    f: dict[str, object],
    out: Path | None,
    record: Path | None,
    rows: int,
) -> None:
    start = float(f["start_seconds"])  # type: ignore[arg-type]
    part = f", from {start:.0f} s on (continuing a history)" if start > 0 else ""
    table = Table(title=f"{name}: {f['sim_seconds']:.0f} s simulated{part}", show_header=False,
                  title_justify="left")  # fmt: skip
    table.add_column(style="bold")
    table.add_column()
    mean, p95 = f["mean_mission_seconds"], f["p95_mission_seconds"]
    table.add_row("AGVs, planner", f"{f['agvs']}, {f['planner']} (seed {f['seed']})")
    table.add_row(
        "missions",
        f"{f['missions_completed']} done of {f['missions_released']} released, "
        f"{f['throughput_per_hour']:.1f} per hour",
    )
    if mean is not None:
        table.add_row("mission time", f"mean {mean:.0f} s, p95 {p95:.0f} s (release to delivery)")
    table.add_row("driven", f"{f['distance_m']:.0f} m, {f['energy_wh']:.0f} Wh")
    table.add_row(
        "collisions", f"{f['collisions']} between AGVs, {f['obstacle_contacts']} with obstacles"
    )
    table.add_row("safety stops", str(f["safety_stops"]))
    table.add_row(
        "deadlocks", f"{f['deadlocks']} (no progress for {f['deadlock_after_seconds']:g} s)"
    )
    table.add_row(
        "batteries",
        f"{f['charging_events']} charges, lowest charge {100 * float(f['min_soc']):.1f} %",  # type: ignore[arg-type]
    )
    twin = f["twin"]
    assert isinstance(twin, dict)
    if start > 0:  # the figures above are of this part; the twin's KPIs of the whole run
        k = twin["kpis"]
        table.add_row(
            "whole run",
            f"{k['missions_delivered']} missions delivered from {k['from_seconds']:.0f} s to "
            f"{k['to_seconds']:.0f} s, {k['throughput_per_hour']:.1f} per hour (twin.kpis)",
        )
    table.add_row(
        "map",
        f"{f['map_updates']} updates, {twin['replans']} AGVs replanned, slowest replan "
        f"{twin['max_replan_latency_seconds']:.1f} s after an obstacle was seen "
        f"(recalculation every {twin['recalculation_seconds']:g} s)",
    )
    table.add_row("alarms, faults", f"{f['alarms']}, {twin['faults']['faults'] or 'none'}")
    link = f["link"]
    assert isinstance(link, dict)
    table.add_row(
        "link",
        f"layers {'+'.join(link['layers_in_twin'])} in the twin, "
        f"{link['latency_seconds']:g} s latency: {link['messages_down']} messages down, "
        f"{link['messages_up']} up, {link['bytes_per_agv_second']:.0f} B/s per AGV",
    )
    table.add_row(
        "speed",
        f"{f['wall_seconds']:.1f} s wall, {f['real_time_factor']:.0f}x real time",
    )
    if out is not None:
        table.add_row("figures", str(out))
    if record is not None:
        table.add_row("trajectories", f"{record} ({rows} rows)")
    console.print(table)  # type: ignore[attr-defined]


def scenarios_command() -> None:
    """List the scenarios that ship with agvtwin."""
    console = make_console()
    table = Table(title="shipped scenarios (agvtwin simulate NAME)")
    table.add_column("name")
    table.add_column("AGVs", justify="right")
    table.add_column("description")
    for name, path in shipped_scenarios().items():
        spec = load_scenario(path)
        table.add_row(name, str(spec.fleet.count), spec.description)
    console.print(table)
