"""``agvtwin lorr``: run a League of Robot Runners 2024 instance and write the result JSON."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.table import Table

from agvtwin.cli.output import console as make_console
from agvtwin.cli.output import step_progress
from agvtwin.errors import ParameterError
from agvtwin.planning.assign import ASSIGNERS
from agvtwin.planning.lifelong import STEP_PLANNERS
from agvtwin.planning.lorr import read_lorr
from agvtwin.planning.lorr_replay import replay
from agvtwin.planning.lorr_run import run_lorr
from agvtwin.strict_json import dumps


def lorr_command(
    instance_path: Annotated[
        Path,
        typer.Argument(metavar="INSTANCE", help="A LoRR 2024 instance JSON (e.g. RANDOM-01.json)."),
    ],
    steps: Annotated[
        int | None,
        typer.Option(
            help="Steps to simulate (default: simulation_time.json beside the domain, else 1000).",
            show_default=False,
        ),
    ] = None,
    step_time: Annotated[
        float,
        typer.Option(
            help="Seconds the planner may take per step; a late step makes every AGV wait."
        ),
    ] = 1.0,
    planner: Annotated[
        str,
        typer.Option(help=f"Step planner: {', '.join(STEP_PLANNERS)} (paper: the baseline)."),
    ] = "epibt",
    assign: Annotated[
        str,
        typer.Option(
            help="Task assignment: matching (min-cost, re-assigned every step until the first "
            "errand) or greedy (nearest task, never undone)."
        ),
    ] = "matching",
    active: Annotated[
        int | None,
        typer.Option(
            help="Give tasks to at most this many AGVs at a time; the others make way "
            "(default: 60 % of the floor's zones, so all AGVs unless the floor is crowded). "
            "On the densest floors fewer busy AGVs finish more tasks.",
            show_default=False,
        ),
    ] = None,
    seed: Annotated[int, typer.Option(help="Seed of the planner.")] = 0,
    out: Annotated[
        Path | None,
        typer.Option(
            "--out",
            "-o",
            help="Write the result JSON (actualPaths, schedule, ...).",
            show_default=False,
        ),
    ] = None,
) -> None:
    """Simulate lifelong planning with turning on a LoRR instance; the result is replayed."""
    if steps is not None and steps < 1:
        raise ParameterError(f"--steps must be at least 1, got {steps}")
    if not step_time > 0:
        raise ParameterError(f"--step-time must be > 0 seconds, got {step_time}")
    if planner not in STEP_PLANNERS:
        raise ParameterError(f"unknown --planner {planner!r}; choose {', '.join(STEP_PLANNERS)}")
    if assign not in ASSIGNERS:
        raise ParameterError(f"unknown --assign {assign!r}; choose {', '.join(ASSIGNERS)}")
    instance = read_lorr(instance_path, steps=steps)
    if active is not None and not 0 < active <= instance.team_size:
        raise ParameterError(
            f"--active must be between 1 and the team size {instance.team_size}, got {active}"
        )
    console = make_console()
    description = f"{instance.name}, {instance.team_size} AGVs"
    with step_progress(console, description, instance.steps) as update:
        result = run_lorr(
            instance,
            step_time=step_time,
            seed=seed,
            planner=planner,
            assign=assign,
            progress=lambda s, f: update(s, f"{f} tasks"),
            active=active,
        )
    checked = replay(instance, result)  # the independent validator: raises on any violation
    if out is not None:
        out.write_text(dumps(result) + "\n")
    times = np.array(result["plannerTimes"]) if result["plannerTimes"] else np.zeros(1)
    table = Table(
        title=f"{instance.name}: {instance.team_size} AGVs, {instance.steps} steps, "
        f"{planner} with {assign} assignment" + f", {result['active']} active",
        show_header=False,
        title_justify="left",
    )
    table.add_column(style="bold")
    table.add_column()
    table.add_row("tasks finished", f"{checked.num_finished} (replayed and checked)")
    table.add_row("throughput", f"{checked.num_finished / instance.steps:.3f} tasks per step")
    table.add_row(
        "planning per step",
        f"median {1000 * np.median(times):.1f} ms, "
        f"p99 {1000 * np.percentile(times, 99):.1f} ms, max {1000 * times.max():.1f} ms",
    )
    table.add_row("timeout steps (all waited)", str(result["numEntryTimeouts"]))
    table.add_row("escapes / deadlocks", f"{result['escapes']} / {result['deadlocks']}")
    if out is not None:
        table.add_row("written", str(out))
    console.print(table)
