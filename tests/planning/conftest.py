"""Small planning instances drawn as text: '.' free, '#' blocked."""

from __future__ import annotations

import heapq
import json
from pathlib import Path

import numpy as np

from agvtwin.floor.domain import Pose, ZoneGeometry
from agvtwin.floor.graph import FloorGraph, build_graph
from agvtwin.planning import Instance


def floor(layout: list[str]) -> FloorGraph:
    free = np.array([[c != "#" for c in row] for row in layout])
    return build_graph(free, ZoneGeometry(free.shape[0], free.shape[1], 1.0, Pose()))


def lorr_files(
    tmp: Path,
    layout: list[str],
    agents: list[tuple[int, int]],
    tasks: list[list[tuple[int, int]]],
    reveal: float = 1.0,
) -> Path:
    """A LoRR 2024 instance drawn as text ('.' free, '#' blocked) with agents at (row, col)
    and tasks as lists of errand (row, col); returns the instance JSON's path."""
    width = len(layout[0])
    (tmp / "maps").mkdir(exist_ok=True)
    rows = "\n".join(row.replace("#", "@") for row in layout)
    (tmp / "maps/m.map").write_text(
        f"type octile\nheight {len(layout)}\nwidth {width}\nmap\n{rows}\n"
    )
    locs = [str(a * width + b) for a, b in agents]
    (tmp / "a.agents").write_text(f"# version for LoRR 2024\n{len(locs)}\n" + "\n".join(locs))
    lines = [",".join(str(a * width + b) for a, b in task) for task in tasks]
    (tmp / "t.tasks").write_text(f"# version for LoRR 2024\n{len(lines)}\n" + "\n".join(lines))
    spec = {
        "mapFile": "maps/m.map",
        "agentFile": "a.agents",
        "teamSize": len(agents),
        "taskFile": "t.tasks",
        "numTasksReveal": reveal,
    }
    (tmp / "I.json").write_text(json.dumps(spec))
    return tmp / "I.json"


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
