"""Space-time A* against a table of the other AGVs' paths: the single-agent step of prioritised
planning and of the large-neighbourhood-search (LNS) refiner.

The table ``occ[t, v]`` holds the AGV at vertex v at step t (-1: none) for every step of the
horizon; AGVs that have arrived rest on their goals to the end of it. A path may enter v at
t + 1 only when ``occ[t + 1, v]`` is empty and no AGV comes the other way (a swap); it ends at
the goal at a step from which no other AGV uses the goal again.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

NIL = -1


@njit(cache=True, nogil=True)
def _heap_push(
    keys: NDArray[np.int64], vals: NDArray[np.int64], size: int, key: int, val: int
) -> int:
    k = size
    keys[k] = key
    vals[k] = val
    while k > 0:
        p = (k - 1) >> 1
        if keys[p] <= keys[k]:
            break
        keys[p], keys[k] = keys[k], keys[p]
        vals[p], vals[k] = vals[k], vals[p]
        k = p
    return size + 1


@njit(cache=True, nogil=True)
def _heap_pop(keys: NDArray[np.int64], vals: NDArray[np.int64], size: int) -> tuple[int, int]:
    val = vals[0]
    size -= 1
    keys[0] = keys[size]
    vals[0] = vals[size]
    k = 0
    while True:
        a, b = 2 * k + 1, 2 * k + 2
        m = k
        if a < size and keys[a] < keys[m]:
            m = a
        if b < size and keys[b] < keys[m]:
            m = b
        if m == k:
            break
        keys[m], keys[k] = keys[k], keys[m]
        vals[m], vals[k] = vals[k], vals[m]
        k = m
    return int(val), size


@njit(cache=True, nogil=True)
def space_time_astar(
    nbr: NDArray[np.int32],
    dist_to_goal: NDArray[np.int32],
    start: int,
    goal: int,
    occ: NDArray[np.int32],
    stamp: NDArray[np.int32],
    search_id: int,
    came: NDArray[np.int32],
    out: NDArray[np.int32],
) -> int:
    """The earliest-arriving path from ``start`` to ``goal`` that avoids ``occ``.

    ``stamp`` and ``came`` are (T, V) work arrays (``stamp`` marks states closed in search
    ``search_id``). The path is written to ``out[0..T-1]`` (resting at the goal after arrival);
    returns the arrival step, or -1 when there is none within the horizon.
    """
    horizon, v_count = occ.shape
    free_from = 0  # first step from which no other AGV uses the goal
    for t in range(horizon - 1, -1, -1):
        if occ[t, goal] != NIL:
            free_from = t + 1
            break
    if free_from >= horizon or occ[0, start] != NIL:
        return -1
    keys = np.empty(1024, dtype=np.int64)
    vals = np.empty(1024, dtype=np.int64)
    size = 0
    # key: f * 2^20 - t (prefer deeper on ties), value: t * V + v
    size = _heap_push(keys, vals, size, int(dist_to_goal[start]) << 20, start)
    stamp[0, start] = search_id
    came[0, start] = NIL
    arrival = -1
    while size > 0:
        state, size = _heap_pop(keys, vals, size)
        t, v = state // v_count, state % v_count
        if v == goal and t >= free_from:
            arrival = t
            break
        if t + 1 >= horizon:
            continue
        for d in range(5):
            u = nbr[v, d] if d < 4 else v
            if u < 0 or occ[t + 1, u] != NIL or stamp[t + 1, u] == search_id:
                continue
            k = occ[t, u]
            if k != NIL and u != v and occ[t + 1, v] == k:  # would swap with k
                continue
            stamp[t + 1, u] = search_id
            came[t + 1, u] = v
            f = t + 1 + dist_to_goal[u]
            if size + 1 >= keys.size:  # grow the heap
                keys = np.concatenate((keys, np.empty_like(keys)))
                vals = np.concatenate((vals, np.empty_like(vals)))
            size = _heap_push(
                keys, vals, size, (np.int64(f) << 20) - (t + 1), (t + 1) * v_count + u
            )
    if arrival < 0:
        return -1
    v = goal
    for t in range(arrival, -1, -1):
        out[t] = v
        v = came[t, v]
    for t in range(arrival + 1, horizon):
        out[t] = goal
    return arrival
