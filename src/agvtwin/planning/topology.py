"""The shape of a floor's graph where traffic can lock: dead ends and the places to pass.

Real floors have alcoves, aisles closed at one end and rooms behind a door: parts of the graph
that are reached through one vertex only (an articulation point). AGVs that go in must come out
the same way, so an AGV heading in meets those coming out head-on; when more go in than the part
can turn round, none gets out. These rules are derived from the graph itself, for any floor:

- :func:`dead_ends`: every part cut off from the floor's main block by one vertex, with how many
  AGVs it holds at once without locking (its *capacity*): one per leaf where the part is a tree
  (an alcove or a one-lane aisle: one; a T-shaped pocket: two), and half its vertices beyond
  the one-lane way in where it has room to pass inside (a room behind a corridor).
- :func:`open_vertices`: where an AGV may stand aside without blocking anyone: vertices of the
  main part (in no dead end) with three or more neighbours.

Pure functions of the neighbour table; computed once per graph (not per step).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True, eq=False)
class DeadEnds:
    """The dead ends of a graph, nested: a room behind a door is a dead end, and an alcove off
    that room is one inside it.

    Attributes:
        part: ``(V,)`` the innermost dead end each vertex belongs to (-1: the main part).
        mouth: ``(P,)`` the vertex each dead end hangs from (outside it).
        capacity: ``(P,)`` AGVs each dead end holds at once without locking.
        parent: ``(P,)`` the dead end each one lies in (-1: the main part).
        lane: ``(P,)`` whether the dead end is one lane from its mouth to its far end (a path:
            AGVs inside can only go in and out in order).
        depth: ``(V,)`` steps from each vertex to the mouth of its innermost dead end (0 in
            the main part).
    """

    part: NDArray[np.int32]
    mouth: NDArray[np.int32]
    capacity: NDArray[np.int32]
    parent: NDArray[np.int32]
    lane: NDArray[np.bool_]
    depth: NDArray[np.int32]

    @property
    def count(self) -> int:
        """Number of dead ends."""
        return int(self.mouth.size)

    def chain(self, v: int) -> list[int]:
        """The dead ends vertex ``v`` lies in, innermost first."""
        out = []
        p = int(self.part[v])
        while p >= 0:
            out.append(p)
            p = int(self.parent[p])
        return out


def dead_ends(nbr: NDArray[np.int32]) -> DeadEnds:
    """The parts of the graph cut off from its main block by one vertex, and within each part
    with room to pass, the parts cut off from its own largest block (nested).

    The main block is the largest biconnected component (where every two vertices lie on a
    cycle: AGVs can pass each other there); each component of the graph without an articulation
    point of that block, other than the block's own side, is a dead end hanging from it. A
    component of the graph with no cycle at all has its most central vertex as the main part.
    """
    v_count = nbr.shape[0]
    part = np.full(v_count, -1, dtype=np.int32)
    found: list[tuple[int, int, int, bool]] = []  # (mouth, capacity, parent, lane)
    if v_count == 0:
        empty = np.empty(0, np.int32)
        return DeadEnds(part, empty, empty, empty, np.empty(0, np.bool_), empty)
    blocks, _ = _blocks(nbr)
    core = np.zeros(v_count, dtype=np.bool_)
    for component in _components(nbr):
        inside = [b for b in blocks if b[0] in component]
        big = max(inside, key=len) if inside else []
        if len(big) >= 3:
            core[big] = True
        else:  # a tree: its centre stands for the main part
            core[_centre(nbr, component)] = True
    _hang(nbr, core, np.ones(v_count, dtype=np.bool_), -1, -1, part, found)
    mouth, capacity, parent = (np.array([f[k] for f in found], np.int32) for k in range(3))
    lane = np.array([f[3] for f in found], dtype=np.bool_)
    depth = np.zeros(v_count, dtype=np.int32)
    for k, a in enumerate(mouth.tolist()):
        inside = part == k
        frontier, step = [a], 0
        while frontier:
            step += 1
            nxt = [int(u) for v in frontier for u in nbr[v] if u >= 0 and inside[u]]
            nxt = [u for u in nxt if not depth[u]]
            depth[nxt] = step
            frontier = list(set(nxt))
    return DeadEnds(part, mouth, capacity, parent, lane, depth)


def _hang(
    nbr: NDArray[np.int32],
    core: NDArray[np.bool_],
    allowed: NDArray[np.bool_],
    way_out: int,
    parent: int,
    part: NDArray[np.int32],
    found: list[tuple[int, int, int, bool]],
) -> None:
    """Record the dead ends hanging off ``core`` within ``allowed`` (the side that leads to
    ``way_out`` is the way out, not a dead end), and recurse into those with room to pass."""
    sub = np.where((nbr >= 0) & allowed[np.maximum(nbr, 0)], nbr, -1).astype(np.int32)
    sub[~allowed] = -1
    _, cuts = _blocks(sub)
    seen = core | ~allowed
    for a in np.flatnonzero(core & cuts).tolist():
        for u in sub[a].tolist():
            if u < 0 or seen[u]:
                continue
            region = _flood(sub, u, seen, a)  # marks what it reaches as seen
            if way_out >= 0 and (nbr[region] == way_out).any():
                continue  # the way back out of this part, not a dead end
            k = len(found)
            part[region] = k
            capacity, tree = _capacity(nbr, region, a)
            found.append((a, capacity, parent, tree and capacity == 1))
            if tree or region.size < 4:
                continue
            inner = np.zeros(nbr.shape[0], dtype=np.bool_)
            inner[region] = True
            keep = inner[:, None] & (sub >= 0) & inner[np.maximum(sub, 0)]
            blocks, _ = _blocks(np.where(keep, sub, -1).astype(np.int32))
            big = max((b for b in blocks if inner[b[0]]), key=len, default=[])
            if len(big) < 3:
                continue
            room = np.zeros(nbr.shape[0], dtype=np.bool_)
            room[big] = True
            _hang(nbr, room, inner, a, k, part, found)


def open_vertices(nbr: NDArray[np.int32], ends: DeadEnds | None = None) -> NDArray[np.bool_]:
    """Vertices of the main part with three or more neighbours: where an AGV can stand aside
    and the others still pass."""
    ends = dead_ends(nbr) if ends is None else ends
    degree = (nbr >= 0).sum(axis=1)
    out: NDArray[np.bool_] = (degree >= 3) & (ends.part < 0)
    return out


def _capacity(nbr: NDArray[np.int32], region: NDArray[np.int32], mouth: int) -> tuple[int, bool]:
    """AGVs a dead end holds without locking (and whether it is a tree): a tree holds one per
    leaf; a part with room to pass holds half of its vertices beyond the one-lane way in."""
    inside = np.zeros(nbr.shape[0], dtype=np.bool_)
    inside[region] = True
    near = nbr[region]
    within = ((near >= 0) & inside[np.maximum(near, 0)]).sum(axis=1)  # neighbours inside
    to_mouth = (near == mouth).sum(axis=1)
    degree = within + to_mouth
    if within.sum() // 2 == region.size - 1 and to_mouth.sum() == 1:  # a tree on one stem
        return max(1, int((degree == 1).sum())), True
    lane = 0  # the one-lane way in: vertices with two neighbours, from the mouth on
    entries = region[to_mouth > 0]
    prev, v = mouth, int(entries[0])
    while entries.size == 1 and degree[np.searchsorted(region, v)] == 2 and lane < region.size:
        lane += 1
        ahead = [int(u) for u in nbr[v] if u >= 0 and u != prev and (inside[u] or u == mouth)]
        prev, v = v, ahead[0]
    return max(1, (int(region.size) - lane) // 2), False


def _flood(
    nbr: NDArray[np.int32], start: int, seen: NDArray[np.bool_], stop: int
) -> NDArray[np.int32]:
    """The vertices reachable from ``start`` without passing ``stop`` or a seen vertex (sorted);
    marks them seen."""
    stack, out = [start], [start]
    seen[start] = True
    while stack:
        v = stack.pop()
        for u in nbr[v].tolist():
            if u >= 0 and u != stop and not seen[u]:
                seen[u] = True
                stack.append(u)
                out.append(u)
    return np.array(sorted(out), dtype=np.int32)


def _components(nbr: NDArray[np.int32]) -> list[set[int]]:
    seen = np.zeros(nbr.shape[0], dtype=np.bool_)
    out = []
    for v in range(nbr.shape[0]):
        if not seen[v]:
            out.append(set(_flood(nbr, v, seen, -1).tolist()))
    return out


def _centre(nbr: NDArray[np.int32], component: set[int]) -> int:
    """A vertex of a tree with the least eccentricity (peel leaves until one or two remain)."""
    left = set(component)
    degree = {v: sum(1 for u in nbr[v] if u >= 0) for v in left}
    leaves = [v for v in left if degree[v] <= 1]
    while len(left) > 2:
        nxt = []
        for v in leaves:
            left.discard(v)
            for u in nbr[v].tolist():
                if u in left:
                    degree[u] -= 1
                    if degree[u] == 1:
                        nxt.append(u)
        leaves = nxt
    return min(left)


def _blocks(nbr: NDArray[np.int32]) -> tuple[list[list[int]], NDArray[np.bool_]]:
    """Biconnected components (as vertex lists) and articulation points (Hopcroft-Tarjan,
    iterative)."""
    v_count = nbr.shape[0]
    disc = np.full(v_count, -1, dtype=np.int64)
    low = np.zeros(v_count, dtype=np.int64)
    cut = np.zeros(v_count, dtype=np.bool_)
    blocks: list[list[int]] = []
    clock = 0
    for root in range(v_count):
        if disc[root] >= 0:
            continue
        disc[root] = low[root] = clock
        clock += 1
        children = 0
        edges: list[tuple[int, int]] = []
        stack = [(root, -1, 0)]  # (vertex, parent, next neighbour index)
        while stack:
            v, parent, k = stack[-1]
            if k < 4:
                stack[-1] = (v, parent, k + 1)
                u = int(nbr[v, k])
                if u < 0 or u == parent:
                    continue
                if disc[u] < 0:
                    edges.append((v, u))
                    disc[u] = low[u] = clock
                    clock += 1
                    if v == root:
                        children += 1
                    stack.append((u, v, 0))
                elif disc[u] < disc[v]:
                    edges.append((v, u))
                    low[v] = min(low[v], disc[u])
                continue
            stack.pop()
            if parent < 0:
                continue
            low[parent] = min(low[parent], low[v])
            if low[v] >= disc[parent]:
                if parent != root:
                    cut[parent] = True
                block: set[int] = set()
                while edges:
                    a, b = edges.pop()
                    block.update((a, b))
                    if (a, b) == (parent, v):
                        break
                blocks.append(sorted(block))
        if children > 1:
            cut[root] = True
        if children == 0:
            blocks.append([root])
    return blocks, cut
