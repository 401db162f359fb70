"""Plans as text in the format of Kei18's LaCAM tools, which mapf-visualizer replays.

Header lines ``key=value`` (``agents``, ``map_file``, ``solver``, ``solved``, ``soc``,
``soc_lb``, ``makespan``, ``makespan_lb``, ``comp_time`` in milliseconds, ``starts``, ``goals``),
then ``solution=`` and one line per step ``t:(x,y),(x,y),...`` with x the column and y the row.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from agvtwin.planning.domain import Instance, PlanResult


def header(instance: Instance, result: PlanResult, map_file: str, seed: int) -> dict[str, Any]:
    """The header fields (also what ``agvtwin plan --json`` prints)."""
    return {
        "agents": instance.n_agents,
        "map_file": map_file,
        "solver": result.planner,
        "solved": int(result.solved),
        "soc": result.sum_of_costs,
        "soc_lb": result.info["soc_lb"],
        "makespan": result.makespan,
        "makespan_lb": result.info["makespan_lb"],
        "comp_time": round(result.comp_time * 1000.0, 1),
        "time_to_first": round(result.time_to_first * 1000.0, 1),
        "deadlock": int(result.deadlock),
        "seed": seed,
    }


def _coords(zones: NDArray[np.int64], cols: int) -> str:
    rows, columns = np.divmod(np.asarray(zones, dtype=np.int64), cols)
    return "".join(f"({x},{y})," for x, y in zip(columns.tolist(), rows.tolist(), strict=True))


def format_solution(instance: Instance, result: PlanResult, map_file: str, seed: int) -> str:
    """The whole solution file."""
    cols = instance.graph.shape[1]
    lines = [f"{k}={v}" for k, v in header(instance, result, map_file, seed).items()]
    lines.append(f"starts={_coords(instance.starts, cols)}")
    lines.append(f"goals={_coords(instance.goals, cols)}")
    lines.append("solution=")
    lines.extend(f"{t}:{_coords(row, cols)}" for t, row in enumerate(result.plan))
    return "\n".join(lines) + "\n"


def write_solution(
    path: Path, instance: Instance, result: PlanResult, map_file: str, seed: int
) -> None:
    """Write the solution file."""
    Path(path).write_text(format_solution(instance, result, map_file, seed))


def read_solution_plan(path: Path, cols: int) -> NDArray[np.int64]:
    """The ``(T+1, N)`` zones of a solution file's ``solution=`` block (for checks and replay)."""
    text = Path(path).read_text().split("solution=", 1)[1]
    rows = []
    for line in text.strip().splitlines():
        body = line.split(":", 1)[1]
        pairs = [p for p in body.replace("(", "").split("),") if p]
        xy = np.array([[int(v) for v in p.split(",")] for p in pairs], dtype=np.int64)
        rows.append(xy[:, 1] * cols + xy[:, 0])
    return np.array(rows, dtype=np.int64)
