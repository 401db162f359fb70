"""``agvtwin bench cli``: the command as a user runs it, process start included.

Three figures, each timed on whole processes (``python -m agvtwin ...``, as the installed
``agvtwin`` script runs it):

- ``agvtwin --help`` and ``agvtwin floor --help``, best of five (goal: under 0.5 s);
- ``agvtwin floor`` on a generated 64-megapixel map against a process that only reads the
  map's bytes (``numpy.fromfile``), best of three each (goal: within 3x);
- ``agvtwin plan --time-limit T`` on every instance of a MAPF suite: the wall time of each
  run against the limit (goal: within T + 0.2 s).
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from agvtwin.bench.floor import write_synthetic_map
from agvtwin.bench.mapf import Case

FLOOR_SIDE = 8000
"""Pixels per side of the generated map (64 megapixels)."""
SLACK = 0.2
"""Seconds past ``--time-limit`` a plan run may end (the goal)."""


def wall(args: Sequence[str]) -> float:
    """Seconds a process takes from start to exit (its output thrown away).

    Raises:
        RuntimeError: when it fails.
    """
    t0 = time.perf_counter()
    done = subprocess.run(list(args), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    seconds = time.perf_counter() - t0
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(args)} failed: {done.stderr.decode()[-400:]}")
    return seconds


def agvtwin(*args: str) -> list[str]:
    """The command line of ``agvtwin ARGS`` in this Python."""
    return [sys.executable, "-m", "agvtwin", *args]


def best_of(runs: int, args: Sequence[str]) -> float:
    """The fastest of ``runs`` runs of a command."""
    return min(wall(args) for _ in range(runs))


@dataclass(frozen=True)
class FloorFigures:
    """``agvtwin floor`` on the generated map against reading its bytes (seconds)."""

    pixels: str
    read_bytes_s: float
    floor_s: float
    ratio: float


def floor_figures(workdir: Path, side: int = FLOOR_SIDE, runs: int = 3) -> FloorFigures:
    """Write a ``side`` x ``side`` warehouse map into ``workdir`` and time both processes."""
    spec, image = write_synthetic_map(workdir, side)
    read = [sys.executable, "-c", f"import numpy; numpy.fromfile({str(image)!r}, numpy.uint8)"]
    command = agvtwin("floor", str(spec), "--zone-size", "0.5")
    wall(command)  # the page cache and the kernels' cache, for both
    read_s, floor_s = best_of(runs, read), best_of(runs, command)
    return FloorFigures(f"{side}x{side}", read_s, floor_s, floor_s / read_s)


@dataclass(frozen=True)
class PlanFigures:
    """One ``agvtwin plan`` run."""

    map_name: str
    scen_name: str
    agents: int
    time_limit: float
    wall_s: float
    within: bool


def plan_figures(
    shared: Path,
    cases: list[Case],
    time_limit: float,
    planner: str = "lacam",
    progress: Callable[[PlanFigures], None] | None = None,
) -> list[PlanFigures]:
    """Time ``agvtwin plan`` (writing its solution) on each case."""
    bench = shared / "benchmarks" / "movingai"
    out = []
    with tempfile.TemporaryDirectory(prefix="agvtwin-bench-") as tmp:
        for case in cases:
            args = agvtwin(
                "plan", str(bench / "maps" / f"{case.map_name}.map"),
                str(bench / "scen" / f"{case.scen_name}.scen"), "--agents", str(case.agents),
                "--planner", planner, "--time-limit", str(time_limit),
                "--out", str(Path(tmp) / "solution.txt"), "--json",
            )  # fmt: skip
            seconds = wall(args)
            row = PlanFigures(case.map_name, case.scen_name, case.agents, time_limit, seconds,
                              seconds <= time_limit + SLACK)  # fmt: skip
            out.append(row)
            if progress is not None:
                progress(row)
    return out
