"""League of Robot Runners 2024 instances: a map, the AGVs' start locations and a task list.

An instance JSON names ``mapFile``, ``agentFile``, ``teamSize``, ``taskFile`` and
``numTasksReveal`` (paths relative to the JSON). Locations are ``row * width + col``, which is
exactly the zone index of the map's zone grid. ``.agents`` and ``.tasks`` files start with an
optional ``#`` comment line and a count; a task is a comma-separated list of errand locations,
visited in order. ``simulation_time.json`` beside the domain folders gives the steps to simulate.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from agvtwin.errors import PlanError
from agvtwin.floor.graph import FloorGraph
from agvtwin.floor.model import load_floor

DEFAULT_STEPS = 1000


@dataclass(frozen=True, eq=False)
class LorrInstance:
    """A lifelong instance.

    Attributes:
        name: the instance file's stem (``RANDOM-01``).
        graph: the floor (one zone per map cell).
        starts: ``(teamSize,)`` start locations; every AGV starts facing east.
        task_offsets: ``(T + 1,)`` where each task's errands begin in ``errands``.
        errands: all errand locations, task after task.
        reveal: ``numTasksReveal``; ``int(reveal * teamSize)`` unfinished tasks are revealed.
        steps: steps to simulate (from ``simulation_time.json``, else 1000).
    """

    name: str
    graph: FloorGraph
    starts: NDArray[np.int64]
    task_offsets: NDArray[np.int64]
    errands: NDArray[np.int64]
    reveal: float
    steps: int

    @property
    def team_size(self) -> int:
        """Number of AGVs."""
        return int(self.starts.size)

    @property
    def n_tasks(self) -> int:
        """Number of tasks in the file."""
        return int(self.task_offsets.size - 1)

    def task(self, k: int) -> NDArray[np.int64]:
        """The errand locations of task k, in order. Task ids go on past the file's end and
        reuse its tasks (id modulo their number), as the competition's simulator does."""
        k %= self.n_tasks
        return self.errands[self.task_offsets[k] : self.task_offsets[k + 1]]

    @property
    def revealed_target(self) -> int:
        """How many revealed, unfinished tasks the simulation keeps."""
        return int(self.reveal * self.team_size)


def _numbers_file(path: Path) -> list[str]:
    """The non-comment lines of an .agents or .tasks file after its count, checked."""
    if not path.is_file():
        raise PlanError(f"{path}: no such file")
    try:
        lines = [ln.strip() for ln in path.read_text(encoding="utf-8").splitlines()]
    except UnicodeDecodeError:
        raise PlanError(f"{path}: not a text file") from None
    lines = [ln for ln in lines if ln and not ln.startswith("#")]
    try:
        count = int(lines[0])
    except (IndexError, ValueError):
        raise PlanError(f"{path}: the first line must be the number of entries") from None
    if count < 1:
        raise PlanError(f"{path}: the number of entries must be at least 1, got {count}")
    if len(lines) - 1 < count:
        raise PlanError(f"{path}: says {count} entries but holds {len(lines) - 1}")
    return lines[1 : count + 1]


def read_lorr(path: Path, steps: int | None = None) -> LorrInstance:
    """Read a LoRR 2024 instance JSON and the files it names.

    Raises:
        PlanError: for a missing or malformed file, or a location off the free floor.
    """
    path = Path(path)
    if not path.is_file():
        raise PlanError(f"{path}: no such file")
    try:
        spec = json.loads(path.read_text())
        map_file, agent_file = spec["mapFile"], spec["agentFile"]
        task_file, team = spec["taskFile"], spec["teamSize"]
        reveal = float(spec.get("numTasksReveal", 1.5))
        if not all(isinstance(f, str) for f in (map_file, agent_file, task_file)):
            raise TypeError("mapFile, agentFile and taskFile must be file names")
        if not isinstance(team, int) or isinstance(team, bool) or team < 1:
            raise ValueError(f"teamSize must be a whole number >= 1, got {team!r}")
        if not (math.isfinite(reveal) and reveal > 0):
            raise ValueError(f"numTasksReveal must be a number > 0, got {reveal}")
    except (json.JSONDecodeError, KeyError, TypeError, ValueError, AttributeError) as exc:
        raise PlanError(
            f"{path}: not a LoRR instance ({exc}); it needs mapFile, agentFile, "
            "teamSize and taskFile"
        ) from None
    graph = load_floor(path.parent / map_file).graph
    try:
        starts = np.array([int(v) for v in _numbers_file(path.parent / agent_file)], dtype=np.int64)
        tasks = [
            [int(v) for v in line.split(",")] for line in _numbers_file(path.parent / task_file)
        ]
    except (ValueError, OverflowError):
        raise PlanError(
            f"{path}: an .agents or .tasks line holds something that is not a location (a "
            "whole number, or whole numbers separated by commas)"
        ) from None
    if starts.size < team:
        raise PlanError(f"{path}: teamSize {team} but {agent_file} has {starts.size} agents")
    starts = starts[:team]
    if np.unique(starts).size != team:
        raise PlanError(f"{path}: two AGVs start on one location")
    lengths = np.array([len(t) for t in tasks], dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)
    errands = np.fromiter((v for t in tasks for v in t), dtype=np.int64, count=int(offsets[-1]))
    free = graph.free.ravel()
    for name, locations in (("start", starts), ("errand", errands)):
        bad = (locations < 0) | (locations >= free.size)
        bad[~bad] = ~free[locations[~bad]]
        if bad.any():
            raise PlanError(
                f"{path}: {name} location {int(locations[bad.argmax()])} is not a "
                "free cell of the map"
            )
    if steps is None:
        table = path.parent.parent / "simulation_time.json"
        steps = DEFAULT_STEPS
        if table.is_file():
            try:
                steps = int(json.loads(table.read_text()).get(path.stem, DEFAULT_STEPS))
            except (ValueError, TypeError, AttributeError):
                raise PlanError(
                    f"{table}: expected an object of instance names and step counts"
                ) from None
    return LorrInstance(path.stem, graph, starts, offsets, errands, reveal, steps)
