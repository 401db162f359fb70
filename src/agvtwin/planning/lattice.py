"""The planners' view of the floor: free zones as compact vertex ids with 4-neighbour lists.

Planner kernels (numba) work on vertex ids ``0..V-1`` of the free zones only and a table
``nbr[V, 4]`` of neighbours in heading order E, S, W, N (-1 where there is none); distances to a
goal come from one breadth-first search each. The H of eq. (1) is the source: its off-diagonal
entries are exactly these neighbour pairs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray

from agvtwin.floor.graph import FloorGraph

UNREACHABLE = np.int32(2**30)
"""Distance of a vertex that cannot reach the goal (large, but sums of many stay in int64)."""


@dataclass(frozen=True, eq=False)
class Lattice:
    """Free zones as vertices.

    Attributes:
        vertex_of_zone: ``(n*m,)`` int32, the vertex id of each zone or -1 when not free.
        zone_of_vertex: ``(V,)`` int64, the zone of each vertex.
        nbr: ``(V, 4)`` int32, neighbours east, south, west, north (-1: none).
    """

    vertex_of_zone: NDArray[np.int32]
    zone_of_vertex: NDArray[np.int64]
    nbr: NDArray[np.int32]

    @property
    def n_vertices(self) -> int:
        """Number of free zones V."""
        return int(self.zone_of_vertex.size)

    def vertices(self, zones: NDArray[np.int64]) -> NDArray[np.int32]:
        """Vertex ids of free zones."""
        return self.vertex_of_zone[np.asarray(zones, dtype=np.int64)]

    def zones(self, vertices: NDArray[np.int32]) -> NDArray[np.int64]:
        """Zones of vertex ids."""
        return self.zone_of_vertex[np.asarray(vertices, dtype=np.int64)]


def lattice_of(graph: FloorGraph) -> Lattice:
    """The vertex view of a floor graph."""
    n, m = graph.shape
    free = graph.free
    zone_of_vertex = np.flatnonzero(free.ravel()).astype(np.int64)
    vertex_of_zone = np.full(n * m, -1, dtype=np.int32)
    vertex_of_zone[zone_of_vertex] = np.arange(zone_of_vertex.size, dtype=np.int32)
    grid = vertex_of_zone.reshape(n, m)
    padded = np.full((n + 2, m + 2), -1, dtype=np.int32)
    padded[1:-1, 1:-1] = grid
    a, b = np.divmod(zone_of_vertex, m)
    a, b = a + 1, b + 1
    nbr = np.stack(
        [padded[a, b + 1], padded[a + 1, b], padded[a, b - 1], padded[a - 1, b]], axis=1
    ).astype(np.int32)
    return Lattice(vertex_of_zone, zone_of_vertex, np.ascontiguousarray(nbr))


@njit(cache=True, nogil=True)
def bfs_avoiding(
    nbr: NDArray[np.int32], source: int, blocked: NDArray[np.bool_]
) -> NDArray[np.int32]:
    """Hop distance from every vertex to ``source`` without passing ``blocked`` vertices
    (UNREACHABLE where there is no path): Dijkstra on H's unit weights."""
    v_count = nbr.shape[0]
    dist = np.full(v_count, UNREACHABLE, dtype=np.int32)
    queue = np.empty(v_count, dtype=np.int32)
    dist[source] = 0
    queue[0] = source
    head, tail = 0, 1
    while head < tail:
        v = queue[head]
        head += 1
        for k in range(4):
            u = nbr[v, k]
            if u >= 0 and not blocked[u] and dist[u] == UNREACHABLE:
                dist[u] = dist[v] + 1
                queue[tail] = u
                tail += 1
    return dist


def bfs_distances(nbr: NDArray[np.int32], source: int) -> NDArray[np.int32]:
    """Hop distance from every vertex to ``source`` (UNREACHABLE where there is no path)."""
    return bfs_avoiding(nbr, source, np.zeros(nbr.shape[0], dtype=np.bool_))


def distance_table(lattice: Lattice, goals: NDArray[np.int32]) -> NDArray[np.int32]:
    """``(N, V)`` distances from every vertex to each agent's goal; one BFS per distinct goal."""
    unique, inverse = np.unique(goals, return_inverse=True)
    rows = np.empty((unique.size, lattice.n_vertices), dtype=np.int32)
    for k, g in enumerate(unique):
        rows[k] = bfs_distances(lattice.nbr, int(g))
    return rows[inverse]


@njit(cache=True, nogil=True)
def rotation_distances(nbr: NDArray[np.int32], goal: int) -> NDArray[np.int32]:
    """Steps from every state ``4*v + heading`` to ``goal`` (any heading) when a 90-degree turn
    and a move forward each take one step (the MAPF_T action model; headings E, S, W, N)."""
    v_count = nbr.shape[0]
    dist = np.full(4 * v_count, UNREACHABLE, dtype=np.int32)
    queue = np.empty(4 * v_count, dtype=np.int32)
    tail = 0
    for d in range(4):
        dist[4 * goal + d] = 0
        queue[tail] = 4 * goal + d
        tail += 1
    head = 0
    while head < tail:
        s = queue[head]
        head += 1
        v, d = s // 4, s % 4
        # predecessors: turning into heading d from d - 1 (right) or d + 1 (left) ...
        for p in (4 * v + (d + 3) % 4, 4 * v + (d + 1) % 4):
            if dist[p] == UNREACHABLE:
                dist[p] = dist[s] + 1
                queue[tail] = p
                tail += 1
        # ... or moving forward with heading d from the vertex behind v
        u = nbr[v, (d + 2) % 4]
        if u >= 0:
            p = 4 * u + d
            if dist[p] == UNREACHABLE:
                dist[p] = dist[s] + 1
                queue[tail] = p
                tail += 1
    return dist


@njit(cache=True, nogil=True)
def weighted_rotation_distances(
    nbr: NDArray[np.int32], goal: int, forward_cost: NDArray[np.int32], turn_cost: int
) -> NDArray[np.int32]:
    """Cost from every state ``4*v + heading`` to ``goal`` when moving forward from ``v``
    facing ``d`` costs ``forward_cost[v, d]`` and a 90-degree turn ``turn_cost`` (small
    positive integers): Dijkstra with buckets (Dial's algorithm), over the reversed moves."""
    n_states = 4 * nbr.shape[0]
    top = max(int(forward_cost.max()), turn_cost)
    dist = np.full(n_states, UNREACHABLE, dtype=np.int32)
    size = n_states * top + 1
    head = np.full(size, -1, dtype=np.int64)  # per cost: linked list of queued entries
    entry_state = np.empty(3 * n_states + 4, dtype=np.int32)
    entry_next = np.empty(3 * n_states + 4, dtype=np.int64)
    used = 0
    for d in range(4):
        dist[4 * goal + d] = 0
        entry_state[used], entry_next[used] = 4 * goal + d, head[0]
        head[0] = used
        used += 1
    cost = 0
    while cost < size:
        e = head[cost]
        if e < 0:
            cost += 1
            continue
        head[cost] = entry_next[e]
        s = entry_state[e]
        if dist[s] != cost:  # a stale entry: s was settled cheaper
            continue
        v, d = s // 4, s % 4
        for k in range(3):
            if k < 2:  # turning into heading d from d - 1 or d + 1
                p = 4 * v + (d + 3) % 4 if k == 0 else 4 * v + (d + 1) % 4
                c = cost + turn_cost
            else:  # moving forward with heading d from the vertex behind v
                u = nbr[v, (d + 2) % 4]
                if u < 0:
                    continue
                p = 4 * u + d
                c = cost + forward_cost[u, d]
            if c < dist[p]:
                dist[p] = c
                entry_state[used], entry_next[used] = p, head[c]
                head[c] = used
                used += 1
    return dist


@njit(cache=True, nogil=True)
def weighted_distances(
    nbr: NDArray[np.int32], goal: int, forward_cost: NDArray[np.int32]
) -> NDArray[np.int32]:
    """Cost from every vertex to ``goal`` when the move from ``v`` in heading ``d`` costs
    ``forward_cost[v, d]`` (small positive integers), turns not counted: the vertex-level
    table for floors too large for one over states. Dijkstra with buckets (Dial's algorithm),
    over the reversed moves."""
    v_count = nbr.shape[0]
    top = int(forward_cost.max())
    dist = np.full(v_count, UNREACHABLE, dtype=np.int32)
    ring = top + 1  # live costs span at most top + 1 values: buckets by cost modulo ring
    head = np.full(ring, -1, dtype=np.int64)  # per bucket: linked list of queued entries
    entry_vertex = np.empty(4 * v_count + 1, dtype=np.int32)
    entry_next = np.empty(4 * v_count + 1, dtype=np.int64)
    dist[goal] = 0
    entry_vertex[0], entry_next[0] = goal, -1
    head[0] = 0
    used, pending = 1, 1
    cost = 0
    while pending > 0:
        e = head[cost % ring]
        if e < 0:
            cost += 1
            continue
        head[cost % ring] = entry_next[e]
        pending -= 1
        v = entry_vertex[e]
        if dist[v] != cost:  # a stale entry: v was settled cheaper
            continue
        for d in range(4):  # the vertex u behind v moves into it with heading d
            u = nbr[v, (d + 2) % 4]
            if u < 0:
                continue
            c = cost + forward_cost[u, d]
            if c < dist[u]:
                dist[u] = c
                entry_vertex[used], entry_next[used] = u, head[c % ring]
                head[c % ring] = used
                used += 1
                pending += 1
    return dist
