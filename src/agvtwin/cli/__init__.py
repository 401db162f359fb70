"""The ``agvtwin`` command.

Each subcommand lives in a module of its own, imported only when that subcommand runs or shows
its help (:data:`COMMANDS`): ``agvtwin --help`` loads none of them, so it answers at once
instead of after every subcommand's imports (numba kernels, matplotlib, the VDA 5050 stack).
This module assembles them and turns the project's own errors into one line on stderr and exit
status 2, without a traceback.
"""

from __future__ import annotations

import importlib
import os
import sys
import time
from pathlib import Path

import typer
import typer.main
from typer import _click as click  # the click typer carries (its types are typer's)
from typer.core import TyperCommand, TyperGroup

from agvtwin.errors import AgvtwinError

COMMANDS: dict[str, tuple[str, str, str]] = {
    "floor": ("floor", "floor_command", "Cut a floor map into zones and build its graph model "
              "(the adjacency matrix H of eq. 1)."),
    "plan": ("plan", "plan_command", "Plan collision-free paths for the AGVs of a scenario "
             "(second control layer)."),
    "lorr": ("lorr", "lorr_command", "Simulate lifelong planning with turning on a LoRR "
             "instance; the result is replayed."),
    "simulate": ("simulate", "simulate_command", "Simulate the fleet on a scenario through its "
                 "digital twin: planner, maneuvers, AGV physics, sensors, map updates and the "
                 "twin's services together."),
    "scenarios": ("simulate", "scenarios_command", "List the scenarios that ship with agvtwin."),
    "replay": ("replay", "replay_command", "Show the digital twin as it was at time --at, "
               "rebuilt from its stored events."),
    "serve": ("serve", "serve_command", "Run the digital twin with its fleet and watch and steer "
              "it in a browser."),
    "render": ("render", "render_command", "Turn a recorded run into a video of the floor and "
               "the AGVs."),
    "agv-sim": ("agv_sim", "agv_sim_command", "Run simulated AGVs as VDA 5050 2.0, 2.1 or 3.0 "
                "clients: they announce themselves, take orders and instant actions (and 3.0 "
                "zone sets and grants), drive, and report their state."),
    "uml": ("uml", "uml_command", "Print the class diagram of the digital twin's model (the "
            "paper's Fig. 1)."),
    "experiment": ("experiment", "experiment_command", "Run a what-if study: every combination "
                   "of its scenarios, planners, fleet sizes, parameter values and seeds, "
                   "written as it comes (started again, it resumes), then the tables and a "
                   "report with plots."),
    "bench": ("bench", "app", "Measure speed and quality on public maps and benchmarks "
              "(../shared by default, or $AGVTWIN_SHARED)."),
}  # fmt: skip
"""Each subcommand: its module in ``agvtwin.cli``, the function (or Typer app) in it, and the
first paragraph of its help, which ``agvtwin --help`` lists without importing the module (a
test keeps it equal to the command's own)."""


def load_command(name: str) -> click.Command:
    """Subcommand ``name`` as click runs it (its module imported now)."""
    module_name, attribute, _ = COMMANDS[name]
    target = getattr(importlib.import_module(f"agvtwin.cli.{module_name}"), attribute)
    if isinstance(target, typer.Typer):
        command = typer.main.get_command(target)
    else:
        single = typer.Typer(add_completion=False, pretty_exceptions_enable=False)
        single.command(name=name)(target)
        command = typer.main.get_command(single)
    command.name = name
    return command


class LazyGroup(TyperGroup):
    """The subcommands of :data:`COMMANDS`, each imported when it is used; the list in
    ``--help`` comes from the table."""

    listing = False

    def list_commands(self, ctx: click.Context) -> list[str]:
        return list(COMMANDS)

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        if cmd_name not in COMMANDS:
            return None
        if self.listing:  # for the list in --help: its name and help, nothing imported
            return TyperCommand(cmd_name, help=COMMANDS[cmd_name][2])
        return load_command(cmd_name)

    def format_help(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        self.listing = True
        try:
            super().format_help(ctx, formatter)
        finally:
            self.listing = False


app = typer.Typer(
    name="agvtwin",
    help="Digital-twin-assisted fleet controller for AGVs: floor graphs from map images, "
    "collision-free plans for the fleet, and the simulated fleet that carries them out.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    cls=LazyGroup,
)


@app.callback()
def _group() -> None:
    # a callback makes the app a group of subcommands (they come from LazyGroup)
    pass


_begun = time.monotonic()


def since_start() -> float:
    """Seconds since the process began (the interpreter's start and the imports before
    :func:`main` included, where the system says: Linux's ``/proc``; else since :func:`main`
    was entered): what a time limit of the whole command has spent before its own work."""
    return max(time.monotonic() - _begun, _process_age())


def _process_age() -> float:
    """Seconds since this process was started, from ``/proc`` (0 where there is none)."""
    try:
        stat = Path("/proc/self/stat").read_text()
        uptime = float(Path("/proc/uptime").read_text().split()[0])
        started = int(stat[stat.rindex(")") + 2 :].split()[19])  # field 22, in clock ticks
        return max(0.0, uptime - started / os.sysconf("SC_CLK_TCK"))
    except (OSError, ValueError, IndexError):
        return 0.0


def main() -> None:
    """Run the CLI; user errors exit with status 2 and one line on stderr.

    Usage errors (an unknown option, a value of the wrong type) are typer's, also status 2.
    """
    global _begun
    _begun = time.monotonic()
    try:
        app()
    except AgvtwinError as exc:
        print(f"agvtwin: error: {exc}", file=sys.stderr)
        sys.exit(2)
