"""MovingAI scenario files (``.scen``): the agents of a MAPF benchmark instance.

``version 1`` then one tab-separated line per agent: bucket, map, width, height, start x, start y,
goal x, goal y, optimal length. x is the column and y the row; the first N lines are N agents.
The length column is an 8-connected (octile) distance, not a bound for 4-connected planning.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from agvtwin.errors import PlanError


@dataclass(frozen=True)
class Scenario:
    """Starts and goals as (row, column) pairs, and the map the file names."""

    map_name: str
    width: int
    height: int
    starts: NDArray[np.int64]
    goals: NDArray[np.int64]

    @property
    def n_agents(self) -> int:
        """Number of agents in the file."""
        return int(self.starts.shape[0])


def read_scen(path: Path) -> Scenario:
    """Read a ``.scen`` file.

    Raises:
        PlanError: if the file is missing or a line is malformed.
    """
    path = Path(path)
    if not path.is_file():
        raise PlanError(f"{path}: no such scenario file")
    lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    if not lines or not lines[0].startswith("version"):
        raise PlanError(f"{path}: not a MovingAI scenario (it must start with 'version 1')")
    starts, goals = [], []
    map_name, width, height = "", 0, 0
    for number, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        fields = line.split("\t")
        if len(fields) < 8:
            fields = line.split()
        try:
            map_name, width, height = fields[1], int(fields[2]), int(fields[3])
            sx, sy, gx, gy = (int(f) for f in fields[4:8])
        except (IndexError, ValueError):
            raise PlanError(
                f"{path}, line {number}: expected bucket, map, width, height, sx, sy, gx, gy, "
                "length"
            ) from None
        starts.append((sy, sx))
        goals.append((gy, gx))
    if not starts:
        raise PlanError(f"{path}: no agents in the scenario")
    return Scenario(
        map_name, width, height, np.array(starts, dtype=np.int64), np.array(goals, dtype=np.int64)
    )
