"""Prioritised planning and the LNS refiner, both built on space-time A*.

Prioritised planning plans the AGVs one after another, each around the paths of those before
it, and restarts with another random order when one cannot be planned. The refiner improves a
complete plan (MAPF-LNS, Li et al. 2021; LaCAM3's refiner): it repeatedly takes a small group of
AGVs out, replans them in random order around everyone else, and keeps the new paths only when
their sum of costs is lower. The plan stays valid at every step, so it can be stopped any time.
"""

from __future__ import annotations

import time

import numpy as np
from numpy.typing import NDArray

from agvtwin.planning.spacetime import NIL, space_time_astar


class PathTable:
    """Paths of all AGVs over a fixed horizon, with the occupancy table ``occ[t, v]``."""

    def __init__(
        self,
        nbr: NDArray[np.int32],
        dist: NDArray[np.int32],
        goals: NDArray[np.int32],
        horizon: int,
    ) -> None:
        self.nbr, self.dist, self.goals = nbr, dist, goals
        n, v_count = goals.size, nbr.shape[0]
        self.horizon = horizon
        self.occ = np.full((horizon, v_count), NIL, dtype=np.int32)
        self.paths = np.full((n, horizon), NIL, dtype=np.int32)
        self.arrival = np.zeros(n, dtype=np.int64)
        self.stamp = np.zeros((horizon, v_count), dtype=np.int32)
        self.came = np.empty((horizon, v_count), dtype=np.int32)
        self.search_id = 0
        self._steps = np.arange(horizon)

    def place(self, i: int, path: NDArray[np.int32], arrival: int) -> None:
        self.paths[i] = path
        self.arrival[i] = arrival
        self.occ[self._steps, path] = i

    def remove(self, i: int) -> None:
        self.occ[self._steps, self.paths[i]] = NIL

    def replan(self, i: int, start: int) -> tuple[NDArray[np.int32], int] | None:
        """A shortest path for AGV i around all placed paths, or None."""
        self.search_id += 1
        out = np.empty(self.horizon, dtype=np.int32)
        arrival = space_time_astar(
            self.nbr,
            self.dist[i],
            start,
            int(self.goals[i]),
            self.occ,
            self.stamp,
            self.search_id,
            self.came,
            out,
        )
        return (out, arrival) if arrival >= 0 else None


def plan_prioritized(
    nbr: NDArray[np.int32],
    dist: NDArray[np.int32],
    starts: NDArray[np.int32],
    goals: NDArray[np.int32],
    time_limit: float,
    seed: int,
) -> NDArray[np.int32] | None:
    """Prioritised planning with random restarts; configurations over time, or None."""
    rng = np.random.default_rng(seed)
    deadline = time.perf_counter() + time_limit
    n = starts.size
    longest = int(dist[np.arange(n), starts].max(initial=0))
    horizon = 2 * longest + n // 4 + 16
    order = np.argsort(-dist[np.arange(n), starts], kind="stable")  # longest first, then random
    while time.perf_counter() < deadline:
        table = PathTable(nbr, dist, goals, horizon)
        for i in range(n):  # everyone else stands on their start until planned
            table.occ[0, starts[i]] = i
        ok = True
        for i in order:
            if time.perf_counter() > deadline:
                ok = False
                break
            table.occ[0, starts[i]] = NIL
            found = table.replan(int(i), int(starts[i]))
            if found is None:
                ok = False
                break
            table.place(int(i), *found)
            _keep_starts_reserved(table, starts, order, i)
        if ok:
            return _configs(table)
        order = rng.permutation(n)
    return None


def _keep_starts_reserved(
    table: PathTable, starts: NDArray[np.int32], order: NDArray[np.int64], done: int
) -> None:
    """Unplanned AGVs still stand on their starts at step 0 (their later steps are unknown)."""
    seen = False
    for j in order:
        if seen:
            table.occ[0, starts[j]] = j
        if j == done:
            seen = True


def _configs(table: PathTable) -> NDArray[np.int32]:
    end = int(table.arrival.max(initial=0))
    return np.ascontiguousarray(table.paths[:, : end + 1].T)


def refine(
    nbr: NDArray[np.int32],
    dist: NDArray[np.int32],
    configs: NDArray[np.int32],
    goals: NDArray[np.int32],
    deadline: float,
    seed: int,
    group: int = 8,
) -> tuple[NDArray[np.int32], int]:
    """Improve a valid plan by LNS until ``deadline``; returns (plan, accepted moves)."""
    rng = np.random.default_rng(seed)
    n = configs.shape[1]
    if n < 2:
        return configs, 0
    makespan = configs.shape[0] - 1
    horizon = makespan + max(16, makespan // 2) + 1
    table = PathTable(nbr, dist, goals, horizon)
    padded = np.concatenate([configs, np.repeat(configs[-1:], horizon - configs.shape[0], 0)])
    at_goal = padded == goals
    for i in range(n):
        away = np.flatnonzero(~at_goal[:, i])
        table.place(i, padded[:, i].copy(), int(away[-1]) + 1 if away.size else 0)
    starts = configs[0]
    accepted = 0
    size = min(group, n)
    while time.perf_counter() < deadline:
        chosen = _neighbourhood(table, rng, size)
        old = [(table.paths[i].copy(), int(table.arrival[i])) for i in chosen]
        before = int(table.arrival[chosen].sum())
        for i in chosen:
            table.remove(int(i))
        new: list[tuple[NDArray[np.int32], int]] = []
        for i in rng.permutation(chosen):
            if time.perf_counter() >= deadline:  # a group of 1,000 AGVs' searches can take
                break  # half a second: the deadline is kept within one search (undone below)
            found = table.replan(int(i), int(starts[i]))
            if found is None:
                break
            table.place(int(i), *found)
            new.append((found[0], int(i)))
        if len(new) == len(chosen) and int(table.arrival[chosen].sum()) < before:
            accepted += 1
            continue
        for _, i in new:  # undo
            table.remove(i)
        for i, (path, arrival) in zip(chosen, old, strict=True):
            table.place(int(i), path, arrival)
    return _configs(table), accepted


def _neighbourhood(table: PathTable, rng: np.random.Generator, size: int) -> NDArray[np.int64]:
    """A group of AGVs to replan: the most delayed one and those its path runs into (found by a
    random walk along its path), topped up at random."""
    delay = table.arrival - table.dist[np.arange(table.goals.size), table.paths[:, 0]]
    weights = delay.astype(np.float64) + 1.0
    first = int(rng.choice(table.goals.size, p=weights / weights.sum()))
    chosen = {first}
    path = table.paths[first]
    steps = rng.permutation(int(table.arrival[first]) + 1)
    for t in steps:
        if len(chosen) >= size:
            break
        v = int(path[t])
        for d in range(4):
            u = int(table.nbr[v, d])
            if u >= 0 and t + 1 < table.horizon:
                k = int(table.occ[t + 1, u])
                if k != NIL:
                    chosen.add(k)
    while len(chosen) < size:
        chosen.add(int(rng.integers(table.goals.size)))
    others = sorted(chosen - {first})[: size - 1]  # the most delayed AGV always stays in
    return np.array(sorted([first, *others]), dtype=np.int64)
