"""The LoRR runner: simulate a lifelong instance step by step under the 2024 rules.

Each step: AGVs without a task get the nearest revealed, unassigned task (greedy, by distance
to its first errand); the step planner chooses every AGV's action; planning that takes longer
than the step time makes every AGV wait that step (the competition's rule, so the throughput
is honest); errands count when an AGV stands on them at the end of the step; finished tasks
are replaced by newly revealed ones in file order. The result is the competition's output JSON,
which :func:`agvtwin.planning.lorr_replay.replay` re-checks independently.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from agvtwin.planning.actions import apply_action
from agvtwin.planning.lattice import UNREACHABLE, lattice_of
from agvtwin.planning.lifelong import DistanceCache, StepPlanner
from agvtwin.planning.lorr import LorrInstance

Progress = Callable[[int, int], None]


def run_lorr(
    instance: LorrInstance,
    steps: int | None = None,
    step_time: float = 1.0,
    seed: int = 0,
    progress: Progress | None = None,
) -> dict[str, Any]:
    """Simulate ``steps`` steps (default: the instance's) and return the output JSON."""
    steps = instance.steps if steps is None else steps
    graph = instance.graph
    m = graph.shape[1]
    lattice = lattice_of(graph)
    n = instance.team_size
    planner = StepPlanner(lattice, n, seed)
    task_dist = DistanceCache(lattice)
    pos = instance.starts.copy()
    heading = np.zeros(n, dtype=np.int64)
    task_of = np.full(n, -1, dtype=np.int64)
    progress_of: dict[int, int] = {}
    unassigned: list[int] = list(range(instance.revealed_target))
    revealed = len(unassigned)
    finished_count = 0
    paths: list[list[str]] = [[] for _ in range(n)]
    schedule: list[list[int]] = []
    finished: list[list[int]] = []
    planner_times: list[float] = []
    errors = 0
    for s in range(steps):
        _assign_free(instance, lattice, task_dist, pos, task_of, unassigned, schedule, s)
        targets = pos.copy()
        busy = np.flatnonzero(task_of >= 0).tolist()
        for i in busy:
            t = int(task_of[i])
            targets[i] = instance.task(t)[progress_of.get(t, 0)]
        t0 = time.perf_counter()
        actions = planner.step(lattice.vertices(pos), heading, lattice.vertices(targets))
        spent = time.perf_counter() - t0
        planner_times.append(spent)
        if spent > step_time:  # too late: everyone waits this step
            actions = ["W"] * n
            errors += 1
        for i, action in enumerate(actions):
            moved = apply_action(graph, int(pos[i]), int(heading[i]), action)
            if moved is None:
                raise RuntimeError(f"the step planner moved AGV {i} off the floor at step {s}")
            pos[i], heading[i] = moved
            paths[i].append(action)
        for i in busy:
            t = int(task_of[i])
            errands = instance.task(t)
            if pos[i] == errands[progress_of.get(t, 0)]:
                progress_of[t] = progress_of.get(t, 0) + 1
                if progress_of[t] == errands.size:
                    finished.append([s + 1, int(i), t])
                    finished_count += 1
                    task_of[i] = -1
        while revealed - finished_count < instance.revealed_target:  # task ids go on
            unassigned.append(revealed)
            revealed += 1
        if progress is not None:
            progress(s + 1, finished_count)
    a, b = np.divmod(instance.starts, m)
    return {
        "actionModel": "MAPF_T",
        "version": "2024 LoRR",
        "teamSize": n,
        "numTaskFinished": finished_count,
        "makespan": steps,
        "numPlannerErrors": errors,
        "start": [[int(r), int(c), "E"] for r, c in zip(a, b, strict=True)],
        "actualPaths": [",".join(p) for p in paths],
        "plannerTimes": planner_times,
        "schedule": schedule,
        "tasksFinished": finished,
    }


def _assign_free(
    instance: LorrInstance,
    lattice: Any,
    task_dist: DistanceCache,
    pos: np.ndarray,
    task_of: np.ndarray,
    unassigned: list[int],
    schedule: list[list[int]],
    s: int,
) -> None:
    """Give each AGV without a task the nearest unassigned task (by its first errand)."""
    free = np.flatnonzero(task_of < 0)
    if not free.size or not unassigned:
        return
    firsts = [int(lattice.vertex_of_zone[instance.task(t)[0]]) for t in unassigned]
    costs = np.stack([task_dist.row(f)[lattice.vertices(pos[free])] for f in firsts])
    taken = np.zeros(len(unassigned), dtype=bool)
    for k, agent in enumerate(free):
        column = np.where(taken | (costs[:, k] >= UNREACHABLE), np.iinfo(np.int32).max, costs[:, k])
        best = int(np.argmin(column))
        if column[best] == np.iinfo(np.int32).max:  # nothing left that this AGV can reach
            continue
        taken[best] = True
        task_of[agent] = unassigned[best]
        schedule.append([s, int(agent), unassigned[best]])
    for idx in sorted(np.flatnonzero(taken).tolist(), reverse=True):
        unassigned.pop(idx)
