"""The ``agvtwin`` command.

Each subcommand lives in a module of its own; this one assembles them and turns the project's
own errors into one line on stderr and exit status 2, without a traceback.
"""

from __future__ import annotations

import sys

import typer

from agvtwin.cli import (
    agv_sim,
    bench,
    experiment,
    floor,
    lorr,
    plan,
    render,
    replay,
    serve,
    simulate,
    uml,
)
from agvtwin.errors import AgvtwinError

app = typer.Typer(
    name="agvtwin",
    help="Digital-twin-assisted fleet controller for AGVs: floor graphs from map images, "
    "collision-free plans for the fleet, and the simulated fleet that carries them out.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
app.command(name="floor")(floor.floor_command)
app.command(name="plan")(plan.plan_command)
app.command(name="lorr")(lorr.lorr_command)
app.command(name="simulate")(simulate.simulate_command)
app.command(name="scenarios")(simulate.scenarios_command)
app.command(name="replay")(replay.replay_command)
app.command(name="serve")(serve.serve_command)
app.command(name="render")(render.render_command)
app.command(name="agv-sim")(agv_sim.agv_sim_command)
app.command(name="uml")(uml.uml_command)
app.command(name="experiment")(experiment.experiment_command)
app.add_typer(bench.app, name="bench")


def main() -> None:
    """Run the CLI; user errors exit with status 2 and one line on stderr.

    Usage errors (an unknown option, a value of the wrong type) are typer's, also status 2.
    """
    try:
        app()
    except AgvtwinError as exc:
        print(f"agvtwin: error: {exc}", file=sys.stderr)
        sys.exit(2)
