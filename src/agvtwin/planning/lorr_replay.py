"""An independent replay of a LoRR result: the validator of every lifelong run.

It re-simulates ``actualPaths`` and ``schedule`` under the 2024 rules and recounts the finished
tasks, so that a reported throughput can be trusted:

- every AGV starts on its start location facing east; per step, each AGV does F, R, C or W;
- no two AGVs in one cell after a step, and no two swapping cells in one step (following into
  a cell being vacated, and cycles of three or more, are allowed);
- ``schedule`` entries ``[step, agent, task]`` (task -1: none) take effect for the moves of that
  step; a task must be revealed and unfinished; an AGV holds at most one task; a task changes
  AGV (or is dropped) only until its first errand is done;
- an errand counts when its AGV stands on it at the end of a step (one errand a step), errands
  in order; a task is finished when its last errand is, at step ``s + 1`` for the moves of
  step ``s``; then tasks are revealed in file order until ``int(numTasksReveal * teamSize)``
  revealed tasks are unfinished again;
- ``timeouts`` (when given) lists the timeout steps, in which the start kit makes every AGV wait
  for a late plan and updates no task: every action there must be W, and no errand counts.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from agvtwin.errors import AgvtwinError
from agvtwin.planning.lorr import LorrInstance


class LorrValidationError(AgvtwinError):
    """A LoRR result breaks a rule of the competition or misreports its figures."""


@dataclass(frozen=True)
class Replay:
    """What the replay found: the finished tasks as ``(step, agent, task)``."""

    finished: list[tuple[int, int, int]]

    @property
    def num_finished(self) -> int:
        """Number of finished tasks."""
        return len(self.finished)


def replay(
    instance: LorrInstance, result: dict[str, Any], require_steps: int | None = None
) -> Replay:
    """Re-simulate a result and check it against its own figures.

    Args:
        instance: the instance the result claims to solve.
        result: the result JSON, as a dictionary.
        require_steps: when given, the result must cover exactly this many steps.

    Raises:
        LorrValidationError: naming the step, the AGVs and the rule at the first violation,
            or what is malformed in the result.
    """
    try:
        return _replay(instance, result, require_steps)
    except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
        raise LorrValidationError(f"malformed result ({type(exc).__name__}: {exc})") from None


# The replay's own model of the moves (independent of agvtwin.planning.actions).
_MOVES = {0: (0, 1), 1: (1, 0), 2: (0, -1), 3: (-1, 0)}  # heading E, S, W, N -> (d_row, d_col)
_TURNS = {"R": 1, "C": 3, "W": 0, "F": 0}


def _replay(instance: LorrInstance, result: dict[str, Any], require_steps: int | None) -> Replay:
    n = instance.team_size
    graph = instance.graph
    rows, cols = graph.shape
    if result.get("actionModel", "MAPF_T") != "MAPF_T":
        raise LorrValidationError(f"action model {result.get('actionModel')!r}, not MAPF_T")
    if int(result.get("teamSize", n)) != n:
        raise LorrValidationError(f"teamSize {result.get('teamSize')} but the instance has {n}")
    paths = [str(p).split(",") if p else [] for p in result["actualPaths"]]
    if len(paths) != n:
        raise LorrValidationError(f"{len(paths)} paths for {n} AGVs")
    steps = int(result.get("makespan", max((len(p) for p in paths), default=0)))
    if any(len(p) != steps for p in paths):
        raise LorrValidationError(f"every path must hold {steps} actions (the makespan)")
    if require_steps is not None and steps != require_steps:
        raise LorrValidationError(f"the result covers {steps} steps, not {require_steps}")
    if "start" in result:
        starts = result["start"]
        if len(starts) != n:
            raise LorrValidationError(f"{len(starts)} start entries for {n} AGVs")
        for i, entry in enumerate(starts):
            r, c, h = int(entry[0]), int(entry[1]), entry[2]
            if (
                len(entry) != 3
                or not (0 <= c < cols)
                or r * cols + c != instance.starts[i]
                or h != "E"
            ):
                raise LorrValidationError(f"AGV {i} starts at {entry}, not at its start facing E")
    schedule: dict[int, list[tuple[int, int]]] = {}
    for entry in result.get("schedule", []):
        if len(entry) != 3 or not all(isinstance(v, int) for v in entry):
            raise LorrValidationError(f"schedule entry {entry}: expected [step, agent, task]")
        s, agent, task = entry
        if not 0 <= s < max(steps, 1) or task < -1:
            raise LorrValidationError(
                f"schedule entry {entry}: step outside 0..{steps - 1} or task below -1"
            )
        schedule.setdefault(s, []).append((agent, task))
    timeouts = {int(t) for t in result.get("timeouts", [])}
    listed = "timeouts" in result and "numEntryTimeouts" in result
    if listed and int(result["numEntryTimeouts"]) != len(timeouts):
        raise LorrValidationError(
            f"numEntryTimeouts is {result['numEntryTimeouts']} but {len(timeouts)} timeout steps "
            "are listed"
        )
    if np.unique(instance.starts).size != n:
        raise LorrValidationError("two AGVs start in one cell")
    pos = instance.starts.copy()
    heading = np.zeros(n, dtype=np.int64)
    task_of = np.full(n, -1, dtype=np.int64)
    holder: dict[int, int] = {}
    progress: dict[int, int] = {}
    done: set[int] = set()
    revealed = instance.revealed_target
    finished: list[tuple[int, int, int]] = []
    for s in range(steps):
        if s in timeouts:
            if s in schedule or any(p[s] != "W" for p in paths):
                raise LorrValidationError(f"step {s} is a timeout step: every AGV must wait")
            continue
        for agent, task in schedule.get(s, []):
            _assign(instance, s, agent, task, task_of, holder, progress, done, revealed)
        new_pos = pos.copy()
        for i in range(n):
            action = paths[i][s]
            if action not in _TURNS:
                raise LorrValidationError(f"AGV {i}, step {s}: unknown action {action!r}")
            if action == "F":
                dr, dc = _MOVES[int(heading[i])]
                r, c = divmod(int(pos[i]), cols)
                r, c = r + dr, c + dc
                if not (0 <= r < rows and 0 <= c < cols) or not graph.free[r, c]:
                    raise LorrValidationError(f"AGV {i}, step {s}: F leaves the free floor")
                new_pos[i] = r * cols + c
            heading[i] = (heading[i] + _TURNS[action]) % 4
        _check_conflicts(s, pos, new_pos)
        pos = new_pos
        for agent in np.flatnonzero(task_of >= 0).tolist():
            t = int(task_of[agent])
            errands = instance.task(t)
            if pos[agent] == errands[progress.get(t, 0)]:
                progress[t] = progress.get(t, 0) + 1
                if progress[t] == errands.size:
                    finished.append((s + 1, agent, t))
                    done.add(t)
                    del holder[t]
                    task_of[agent] = -1
        while revealed - len(done) < instance.revealed_target:  # ids go on; errands repeat
            revealed += 1
    _check_figures(result, finished)
    return Replay(finished)


def _assign(
    instance: LorrInstance,
    s: int,
    agent: int,
    task: int,
    task_of: np.ndarray,
    holder: dict[int, int],
    progress: dict[int, int],
    done: set[int],
    revealed: int,
) -> None:
    """Apply one schedule entry, checking the assignment rules."""
    if not 0 <= agent < instance.team_size:
        raise LorrValidationError(f"schedule, step {s}: no AGV {agent}")
    old = int(task_of[agent])
    if old == task:
        return
    if old >= 0:
        if progress.get(old, 0) > 0:
            raise LorrValidationError(
                f"schedule, step {s}: AGV {agent} leaves task {old} after its first errand"
            )
        del holder[old]
        task_of[agent] = -1
    if task < 0:
        return
    if task >= revealed or task in done:
        raise LorrValidationError(
            f"schedule, step {s}: task {task} is not a revealed, unfinished task"
        )
    other = holder.get(task)
    if other is not None:
        if progress.get(task, 0) > 0:
            raise LorrValidationError(
                f"schedule, step {s}: task {task} moves from AGV {other} to AGV {agent} after "
                "its first errand"
            )
        task_of[other] = -1
    holder[task] = agent
    task_of[agent] = task


def _check_conflicts(s: int, before: np.ndarray, after: np.ndarray) -> None:
    """Vertex and swap conflicts of one step."""
    values, counts = np.unique(after, return_counts=True)
    if (counts > 1).any():
        cell = int(values[np.argmax(counts > 1)])
        agents = np.flatnonzero(after == cell).tolist()
        raise LorrValidationError(f"step {s}: AGVs {agents} end in one cell ({cell})")
    moved = np.flatnonzero(before != after)
    arrivals = {int(after[i]): int(i) for i in moved}
    for i in moved:
        j = arrivals.get(int(before[i]))
        if j is not None and before[j] == after[i]:
            raise LorrValidationError(f"step {s}: AGVs {sorted([int(i), j])} swap cells")


def _check_figures(result: dict[str, Any], finished: list[tuple[int, int, int]]) -> None:
    if "numTaskFinished" in result and int(result["numTaskFinished"]) != len(finished):
        raise LorrValidationError(
            f"the result reports {result['numTaskFinished']} finished tasks; the replay "
            f"finds {len(finished)}"
        )
    if "tasksFinished" in result:
        reported = sorted(tuple(int(v) for v in e) for e in result["tasksFinished"])
        if reported != sorted(finished):
            raise LorrValidationError("tasksFinished differs from what the replay finds")
