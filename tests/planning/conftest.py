"""Small planning instances drawn as text: '.' free, '#' blocked."""

from __future__ import annotations

import heapq

import numpy as np

from agvtwin.floor.domain import Pose, ZoneGeometry
from agvtwin.floor.graph import FloorGraph, build_graph
from agvtwin.planning import Instance


def floor(layout: list[str]) -> FloorGraph:
    free = np.array([[c != "#" for c in row] for row in layout])
    return build_graph(free, ZoneGeometry(free.shape[0], free.shape[1], 1.0, Pose()))


def instance(
    layout: list[str], starts: list[tuple[int, int]], goals: list[tuple[int, int]]
) -> Instance:
    g = floor(layout)
    return Instance(g, [g.index(*s) for s in starts], [g.index(*z) for z in goals])


def optimal_sum_of_loss(inst: Instance) -> int | None:
    """The optimum of LaCAM*'s objective by Dijkstra over joint configurations (tiny cases)."""
    g = inst.graph
    goals = tuple(int(z) for z in inst.goals)
    start = tuple(int(z) for z in inst.starts)
    moves = {z: [z, *g.neighbours(z).tolist()] for z in range(g.n_zones) if g.is_free(z)}
    best = {start: 0}
    heap = [(0, start)]
    while heap:
        cost, config = heapq.heappop(heap)
        if config == goals:
            return cost
        if cost > best[config]:
            continue
        for nxt in _successors(config, moves):
            step = sum(not (a == b == goal) for a, b, goal in zip(config, nxt, goals, strict=True))
            if cost + step < best.get(nxt, 1 << 30):
                best[nxt] = cost + step
                heapq.heappush(heap, (cost + step, nxt))
    return None


def _successors(config: tuple[int, ...], moves: dict[int, list[int]]) -> list[tuple[int, ...]]:
    out: list[tuple[int, ...]] = [()]
    for v in config:
        out = [(*c, u) for c in out for u in moves[v]]
    valid = []
    for nxt in out:
        if len(set(nxt)) < len(nxt):
            continue
        if any(
            nxt[i] == config[j] and nxt[j] == config[i]
            for i in range(len(config))
            for j in range(i + 1, len(config))
            if config[i] != nxt[i]
        ):
            continue
        valid.append(nxt)
    return valid
