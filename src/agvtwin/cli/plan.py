"""``agvtwin plan``: plan a MovingAI scenario on a floor and write the solution."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from agvtwin.cli import since_start
from agvtwin.cli.output import console as make_console
from agvtwin.errors import ParameterError, PlanError
from agvtwin.floor.model import FloorOptions, load_floor
from agvtwin.planning import PLANNERS, Instance, PlanOptions, plan
from agvtwin.planning.scen import read_scen
from agvtwin.planning.solution_io import header, write_solution
from agvtwin.strict_json import dumps

FINISHING = 0.5
"""Seconds kept from the time limit for what comes after the planner: validating the plan,
writing it, the interpreter's exit (measured: 0.2 to 0.5 s with 500 to 1,000 AGVs)."""
FINISHING_SHARE = 0.05
"""And this share of the limit on top (the planner's own clock overruns it a little)."""


def plan_command(
    map_path: Annotated[
        Path,
        typer.Argument(metavar="MAP", help="A MovingAI .map, or any floor 'agvtwin floor' reads."),
    ],
    scen_path: Annotated[
        Path,
        typer.Argument(metavar="SCEN", help="A MovingAI .scen; its first N rows are the AGVs."),
    ],
    agents: Annotated[
        int | None,
        typer.Option(
            "-N", "--agents", help="Number of AGVs (default: all rows of SCEN).", show_default=False
        ),
    ] = None,
    planner: Annotated[str, typer.Option(help=f"Planner: {', '.join(PLANNERS)}.")] = "lacam",
    time_limit: Annotated[
        float,
        typer.Option(help="Seconds the command may take (start-up and reading the map included)."),
    ] = 10.0,
    seed: Annotated[int, typer.Option(help="Seed of the planner's random choices.")] = 0,
    zone_size: Annotated[
        float,
        typer.Option(
            "--zone-size", "-z", help="Zone side in metres, for a map that is not MovingAI."
        ),
    ] = 1.0,
    out: Annotated[
        Path | None,
        typer.Option(
            "--out",
            "-o",
            help="Write the solution (LaCAM / mapf-visualizer text format).",
            show_default=False,
        ),
    ] = None,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print the header fields as one JSON object.")
    ] = False,
) -> None:
    """Plan collision-free paths for the AGVs of a scenario (second control layer)."""
    model = load_floor(map_path, FloorOptions(zone_size=zone_size))
    scenario = read_scen(scen_path)
    count = scenario.n_agents if agents is None else agents
    if not 1 <= count <= scenario.n_agents:
        raise ParameterError(
            f"-N must be between 1 and {scenario.n_agents} (the rows of {scen_path}), got {count}"
        )
    graph = model.graph
    n, m = graph.shape
    for name, cells in (("start", scenario.starts[:count]), ("goal", scenario.goals[:count])):
        outside = (cells[:, 0] >= n) | (cells[:, 1] >= m) | (cells < 0).any(axis=1)
        if outside.any():
            i = int(outside.argmax())
            raise PlanError(
                f"{scen_path}: AGV {i}'s {name} (x={cells[i, 1]}, y={cells[i, 0]}) "
                f"lies outside the {m}x{n} zone grid of {map_path}"
            )
    starts = scenario.starts[:count, 0] * m + scenario.starts[:count, 1]
    goals = scenario.goals[:count, 0] * m + scenario.goals[:count, 1]
    instance = Instance(graph, starts, goals)
    console = make_console()
    # the limit holds for the whole command, the interpreter's start and reading the map
    # included: the planner gets what is left of it, less what validating and writing the
    # result take (a tenth of it at least: a limit the start-up took is overrun, not refused)
    finishing = FINISHING + FINISHING_SHARE * time_limit
    left = max(time_limit / 10, time_limit - since_start() - finishing)
    options = PlanOptions(planner=planner, time_limit=left, seed=seed)
    if as_json:
        result = plan(instance, options)
    else:
        with console.status(f"planning {count} AGVs with {planner} ({time_limit:g} s) ..."):
            result = plan(instance, options)
    if out is not None:
        write_solution(out, instance, result, map_path.name, seed)
    fields = header(instance, result, map_path.name, seed)
    if as_json:
        print(dumps(fields))
        return
    table = Table(
        title=f"{planner} on {map_path.name} with {count} AGVs",
        show_header=False,
        title_justify="left",
    )
    table.add_column(style="bold")
    table.add_column()
    state = "solved" if result.solved else ("deadlock" if result.deadlock else "not solved")
    table.add_row("result", state)
    if result.solved:
        table.add_row(
            "sum of costs",
            f"{fields['soc']} (lower bound {fields['soc_lb']}, "
            f"{fields['soc'] / max(1, fields['soc_lb']):.3f}x)",
        )
        table.add_row("makespan", f"{fields['makespan']} (lower bound {fields['makespan_lb']})")
    if result.deadlock and "deadlock_agents" in result.info:
        zones = [graph.zone(z) for z in result.info["collision_area"]]
        table.add_row("deadlock", f"AGVs {result.info['deadlock_agents']} at zones {zones}")
    table.add_row(
        "time",
        f"{fields['comp_time']:.0f} ms (first solution after {fields['time_to_first']:.0f} ms)",
    )
    if out is not None:
        table.add_row("written", str(out))
    console.print(table)
