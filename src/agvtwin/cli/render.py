"""``agvtwin render``: a recorded run as a GIF or MP4 video."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer

from agvtwin.cli.output import console as make_console
from agvtwin.cli.output import step_progress
from agvtwin.errors import ParameterError
from agvtwin.gui.video import FORMATS, Run, frames, run_from_csv, run_from_history, write_video
from agvtwin.sim.scenario import ScenarioError, find_scenario, load_scenario, resolve
from agvtwin.twin.history import History


def render_command(
    run: Annotated[
        Path,
        typer.Argument(
            help="A twin history (simulate --db FILE) or a trajectory CSV (simulate --record)."
        ),
    ],
    out: Annotated[Path, typer.Option("--out", "-o", help="The video: .gif or .mp4 (ffmpeg).")],
    scenario: Annotated[
        str | None,
        typer.Option(
            help="The run's scenario (default: the one its history names; a CSV needs it "
            "unless it ran example-factory).",
            show_default=False,
        ),
    ] = None,
    fps: Annotated[float, typer.Option(help="Frames per second of video.")] = 10.0,
    speed: Annotated[float, typer.Option(help="Simulated seconds per second of video.")] = 10.0,
    start: Annotated[
        float | None, typer.Option(help="First simulated second (default: the run's).")
    ] = None,
    end: Annotated[
        float | None, typer.Option(help="Last simulated second (default: the run's).")
    ] = None,
    width: Annotated[int, typer.Option(help="Pixels across, at most.")] = 960,
) -> None:
    """Turn a recorded run into a video of the floor and the AGVs."""
    if not run.is_file():
        raise ParameterError(f"{run}: no such file (agvtwin simulate --db or --record makes one)")
    if out.suffix.lower() not in FORMATS:
        raise ParameterError(f"--out {out}: give a {' or '.join(FORMATS)} file")
    if not out.parent.is_dir():
        raise ParameterError(f"--out {out}: the folder {out.parent} does not exist")
    if not (fps > 0 and speed > 0):
        raise ParameterError("--fps and --speed must be > 0")
    if not 64 <= width <= 4096:
        raise ParameterError(f"--width must be between 64 and 4096 pixels, got {width}")
    recorded, named = _read(run)
    path = find_scenario(scenario or named or "example-factory")
    spec = load_scenario(path)
    setup, _, floor = resolve(spec, path.parent)
    t0 = recorded.start if start is None else start
    t1 = recorded.end if end is None else end
    if not t1 > t0:
        raise ParameterError(f"nothing to show between {t0:g} s and {t1:g} s")
    total = math.floor((t1 - t0) * fps / speed) + 1
    console = make_console()
    pictures = frames(floor, recorded, setup.stations, fps, speed, t0, t1, width)
    with step_progress(console, f"rendering {out.name}", total, unit="frames") as update:
        count = write_video(pictures, out, fps, lambda k: update(k, f"{k}/{total}"))
    console.print(f"{out}: {count} frames, {t0:g} to {t1:g} s at {speed:g}x ({count / fps:.1f} s)")


def _read(path: Path) -> tuple[Run, str | None]:
    """The run in ``path`` and the scenario it names (a history does)."""
    if path.suffix.lower() == ".csv":
        return run_from_csv(path), None
    history = History(str(path), create=False)
    try:
        events = list(history.events())
        name = history.info().get("scenario")
    finally:
        history.close()
    try:
        find_scenario(str(name))
    except ScenarioError:
        name = None
    return run_from_history(events), name
