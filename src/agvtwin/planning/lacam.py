"""LaCAM* (Okumura, AAAI 2023 and IJCAI 2023): complete, anytime multi-agent planning.

LaCAM searches depth-first over whole configurations. A high-level node (HNode) holds a
configuration; its successors are generated lazily by PIBT under a growing tree of low-level
constraints ("agent i goes to v"), one successor per visit, so that every successor is
eventually tried (complete). A table of explored configurations stops cycles. LaCAM* goes on
after the first solution: edge costs count the agents not resting at their goals, known nodes
are re-linked to cheaper parents (a Dijkstra-style rewrite), and nodes whose f = g + h cannot
beat the best solution are pruned, so the solution improves until the time limit and is optimal
once the search runs out.

The search is one numba kernel over preallocated arrays, run in chunks of iterations so that
Python can watch the clock: nodes are rows of ``C``, ``prio``, ``order``; each node's low-level
queue is a linked list in an LNode pool; the explored table is open addressing on a 64-bit hash.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import NDArray

from agvtwin.planning.pibt import NIL, pibt_step, pibt_workspace

# kernel status codes
RUNNING, FOUND, EXHAUSTED, FULL, GROW_L, GROW_E, GROW_T, GROW_O = 0, 1, 2, 3, 4, 5, 6, 7
FIRST_CHUNK = 64  # iterations of the first call of the kernel; later calls adapt to ~20 ms
ADAPT_CHUNKS = True
RESTART_RATE = 0.001  # LaCAM3: re-insert the start node instead of a revisited one
MEMORY_BUDGET = 1.5 * 2**30  # bytes for the node arrays


@njit(cache=True, nogil=True)
def _splitmix(x: np.uint64) -> np.uint64:
    x = (x + np.uint64(0x9E3779B97F4A7C15)) & np.uint64(0xFFFFFFFFFFFFFFFF)
    x = ((x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)) & np.uint64(0xFFFFFFFFFFFFFFFF)
    x = ((x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)) & np.uint64(0xFFFFFFFFFFFFFFFF)
    return x ^ (x >> np.uint64(31))


@njit(cache=True, nogil=True)
def _hash(Q: NDArray[np.int32], v_count: int) -> np.uint64:
    h = np.uint64(0)
    for i in range(Q.size):
        h ^= _splitmix(np.uint64(i * v_count + Q[i]))
    return h | np.uint64(1)  # 0 marks an empty slot


@njit(cache=True, nogil=True)
def _lookup(
    ht_key: NDArray[np.uint64],
    ht_val: NDArray[np.int32],
    key: np.uint64,
    Q: NDArray[np.int32],
    C: NDArray[np.int32],
) -> tuple[int, int]:
    """(node id or -1, slot) for a configuration; the slot is where to insert when absent."""
    mask = ht_key.size - 1
    slot = np.int64(key & np.uint64(mask))
    while True:
        k = ht_key[slot]
        if k == np.uint64(0):
            return -1, int(slot)
        if k == key:
            node = ht_val[slot]
            same = True
            for i in range(Q.size):
                if C[node, i] != Q[i]:
                    same = False
                    break
            if same:
                return int(node), int(slot)
        slot = (slot + 1) & mask


@njit(cache=True, nogil=True)
def rehash(
    ht_key: NDArray[np.uint64],
    ht_val: NDArray[np.int32],
    new_key: NDArray[np.uint64],
    new_val: NDArray[np.int32],
) -> None:
    """Move every entry of a full explored table into a larger one."""
    mask = new_key.size - 1
    for s in range(ht_key.size):
        k = ht_key[s]
        if k != np.uint64(0):
            slot = np.int64(k & np.uint64(mask))
            while new_key[slot] != np.uint64(0):
                slot = (slot + 1) & mask
            new_key[slot] = k
            new_val[slot] = ht_val[s]


@njit(cache=True, nogil=True)
def rotates(C: NDArray[np.int32], Q: NDArray[np.int32], occ: NDArray[np.int32]) -> bool:
    """Whether some AGVs move from ``C`` to ``Q`` in a cycle, each into the vertex the next
    leaves (``occ``: all NIL on entry and on return)."""
    n = C.size
    for i in range(n):
        occ[C[i]] = i
    found = False
    for i in range(n):
        j = i
        for _ in range(n):  # follow who stands where j goes
            if Q[j] == C[j]:
                break
            j = occ[Q[j]]
            if j == NIL:
                break
            if j == i:
                found = True
                break
        if found:
            break
    for i in range(n):
        occ[C[i]] = NIL
    return found


@njit(cache=True, nogil=True)
def _edge_cost(a: NDArray[np.int32], b: NDArray[np.int32], goals: NDArray[np.int32]) -> int:
    """Agents that are not resting at their goal along a transition (LaCAM*'s sum of loss)."""
    cost = 0
    for i in range(goals.size):
        if not (a[i] == goals[i] and b[i] == goals[i]):
            cost += 1
    return cost


@njit(cache=True, nogil=True)
def _set_order(prio: NDArray[np.float32], order: NDArray[np.int32]) -> None:
    order[:] = np.argsort(-prio, kind="mergesort").astype(np.int32)


@njit(cache=True, nogil=True)
def _add_edge(
    a: int,
    b: int,
    cost: int,
    nb_head: NDArray[np.int32],
    e_to: NDArray[np.int32],
    e_next: NDArray[np.int32],
    e_cost: NDArray[np.int64],
    counters: NDArray[np.int64],
) -> None:
    e = nb_head[a]
    while e != NIL:
        if e_to[e] == b:
            return
        e = e_next[e]
    e = counters[2]
    counters[2] += 1
    e_to[e] = b
    e_cost[e] = cost
    e_next[e] = nb_head[a]
    nb_head[a] = e


@njit(cache=True, nogil=True)
def search(
    nbr: NDArray[np.int32],
    dist: NDArray[np.int32],
    goals: NDArray[np.int32],
    C: NDArray[np.int32],
    prio: NDArray[np.float32],
    order: NDArray[np.int32],
    parent: NDArray[np.int32],
    g: NDArray[np.int64],
    h: NDArray[np.int64],
    l_head: NDArray[np.int32],
    l_tail: NDArray[np.int32],
    l_parent: NDArray[np.int32],
    l_who: NDArray[np.int32],
    l_where: NDArray[np.int32],
    l_depth: NDArray[np.int32],
    l_next: NDArray[np.int32],
    nb_head: NDArray[np.int32],
    e_to: NDArray[np.int32],
    e_next: NDArray[np.int32],
    e_cost: NDArray[np.int64],
    ht_key: NDArray[np.uint64],
    ht_val: NDArray[np.int32],
    open_stack: NDArray[np.int32],
    queue: NDArray[np.int32],
    in_queue: NDArray[np.uint8],
    counters: NDArray[np.int64],
    ws_Q: NDArray[np.int32],
    occ_now: NDArray[np.int32],
    occ_next: NDArray[np.int32],
    touched: NDArray[np.int32],
    agent: NDArray[np.int32],
    cursor: NDArray[np.int32],
    count: NDArray[np.int32],
    cand: NDArray[np.int32],
    partner: NDArray[np.int32],
    fixed_who: NDArray[np.int32],
    fixed_where: NDArray[np.int32],
    max_iters: int,
    star: bool,
    seed: int,
    acyclic: bool,
) -> int:
    """Run up to ``max_iters`` iterations of LaCAM(*); returns a status code.

    counters: [nodes, lnodes, edges, open size, goal node, iterations, table entries, rng state]
    """
    if counters[5] == 0:  # numba's generator keeps its state between calls: seed once, so that
        np.random.seed(seed)  # the result does not depend on how the run was cut into chunks
    n = goals.size
    v_count = nbr.shape[0]
    cap_h = C.shape[0]
    for _ in range(max_iters):
        n_open = counters[3]
        if n_open == 0:
            return EXHAUSTED
        if counters[0] + 1 > cap_h:
            return FULL
        if counters[1] + 6 > l_parent.size:
            return GROW_L
        if counters[2] + 1 > e_to.size:
            return GROW_E
        if 2 * (counters[6] + 1) > ht_key.size:
            return GROW_T
        if counters[3] + counters[0] + 2 > open_stack.size:  # room for a rewrite's pushes
            return GROW_O
        counters[5] += 1
        goal = counters[4]
        H = open_stack[n_open - 1]
        if l_head[H] == NIL:
            counters[3] -= 1
            continue
        if goal != NIL and g[H] + h[H] >= g[goal] + h[goal]:
            counters[3] -= 1
            continue
        if goal == NIL:
            at_goal = True
            for i in range(n):
                if C[H, i] != goals[i]:
                    at_goal = False
                    break
            if at_goal:
                counters[4] = H
                return FOUND
        # take the next low-level node and grow its constraint tree by one agent
        L = l_head[H]
        l_head[H] = l_next[L]
        if l_head[H] == NIL:
            l_tail[H] = NIL
        depth = l_depth[L]
        if depth < n:
            i = order[H, depth]
            v = C[H, i]
            k = 0
            for d in range(4):
                if nbr[v, d] >= 0:
                    cand[0, k] = nbr[v, d]
                    k += 1
            cand[0, k] = v
            k += 1
            for a in range(k - 1, 0, -1):
                b = np.random.randint(0, a + 1)
                cand[0, a], cand[0, b] = cand[0, b], cand[0, a]
            for a in range(k):
                x = counters[1]
                counters[1] += 1
                l_parent[x] = L
                l_who[x] = i
                l_where[x] = cand[0, a]
                l_depth[x] = depth + 1
                l_next[x] = NIL
                if l_tail[H] == NIL:
                    l_head[H] = x
                else:
                    l_next[l_tail[H]] = x
                l_tail[H] = x
        # the constraints of L, then PIBT for everyone else
        n_fixed = 0
        x = L
        while l_depth[x] > 0:
            fixed_who[n_fixed] = l_who[x]
            fixed_where[n_fixed] = l_where[x]
            n_fixed += 1
            x = l_parent[x]
        if not pibt_step(
            nbr,
            dist,
            goals,
            C[H],
            order[H],
            fixed_who,
            fixed_where,
            n_fixed,
            ws_Q,
            occ_now,
            occ_next,
            touched,
            agent,
            cursor,
            count,
            cand,
            partner,
            True,
        ):
            continue
        if acyclic and rotates(C[H], ws_Q, occ_now):
            continue  # AGVs that move into each other's zones all at once: not for real AGVs
        key = _hash(ws_Q, v_count)
        known, slot = _lookup(ht_key, ht_val, key, ws_Q, C)
        cost = _edge_cost(C[H], ws_Q, goals)
        if known != NIL:
            _add_edge(H, known, cost, nb_head, e_to, e_next, e_cost, counters)
            if star:
                _rewrite(
                    H,
                    g,
                    h,
                    parent,
                    nb_head,
                    e_to,
                    e_next,
                    e_cost,
                    open_stack,
                    queue,
                    in_queue,
                    counters,
                )
            insert = known
            if np.random.random() < RESTART_RATE:
                insert = 0
            goal = counters[4]
            if (goal == NIL or g[insert] + h[insert] < g[goal] + h[goal]) and counters[
                3
            ] < open_stack.size:
                open_stack[counters[3]] = insert
                counters[3] += 1
        else:
            new = counters[0]
            counters[0] += 1
            C[new] = ws_Q
            parent[new] = H
            g[new] = g[H] + cost
            hv = 0
            for i in range(n):
                hv += dist[i, ws_Q[i]]
                if dist[i, ws_Q[i]] != 0:
                    prio[new, i] = prio[H, i] + 1.0
                else:
                    prio[new, i] = prio[H, i] - np.floor(prio[H, i])
            h[new] = hv
            _set_order(prio[new], order[new])
            nb_head[new] = NIL
            root = counters[1]
            counters[1] += 1
            l_parent[root] = NIL
            l_depth[root] = 0
            l_next[root] = NIL
            l_head[new] = root
            l_tail[new] = root
            _add_edge(H, new, cost, nb_head, e_to, e_next, e_cost, counters)
            ht_key[slot] = key
            ht_val[slot] = new
            counters[6] += 1
            goal = counters[4]
            if (goal == NIL or g[new] + h[new] < g[goal] + h[goal]) and counters[
                3
            ] < open_stack.size:
                open_stack[counters[3]] = new
                counters[3] += 1
    return RUNNING


@njit(cache=True, nogil=True)
def _rewrite(
    start: int,
    g: NDArray[np.int64],
    h: NDArray[np.int64],
    parent: NDArray[np.int32],
    nb_head: NDArray[np.int32],
    e_to: NDArray[np.int32],
    e_next: NDArray[np.int32],
    e_cost: NDArray[np.int64],
    open_stack: NDArray[np.int32],
    queue: NDArray[np.int32],
    in_queue: NDArray[np.uint8],
    counters: NDArray[np.int64],
) -> None:
    """Relax costs from ``start`` over the known node graph (LaCAM*'s rewrite)."""
    size = queue.size
    head, tail, filled = 0, 0, 0
    queue[tail] = start
    tail = (tail + 1) % size
    filled += 1
    in_queue[start] = 1
    while filled > 0:
        a = queue[head]
        head = (head + 1) % size
        filled -= 1
        in_queue[a] = 0
        e = nb_head[a]
        while e != NIL:
            b = e_to[e]
            gv = g[a] + e_cost[e]
            if gv < g[b]:
                g[b] = gv
                parent[b] = a
                goal = counters[4]
                if (
                    goal != NIL
                    and g[b] + h[b] < g[goal] + h[goal]
                    and counters[3] < open_stack.size
                ):
                    open_stack[counters[3]] = b
                    counters[3] += 1
                if in_queue[b] == 0 and filled < size:
                    queue[tail] = b
                    tail = (tail + 1) % size
                    filled += 1
                    in_queue[b] = 1
            e = e_next[e]


@dataclass
class LacamOutcome:
    """What a LaCAM run found, in vertex ids."""

    configs: NDArray[np.int32] | None
    solved: bool
    optimal: bool
    time_to_first: float
    comp_time: float
    nodes: int
    iterations: int


def plan_lacam(
    nbr: NDArray[np.int32],
    dist: NDArray[np.int32],
    starts: NDArray[np.int32],
    goals: NDArray[np.int32],
    time_limit: float,
    seed: int,
    star: bool = True,
    improve_for: float | None = None,
    acyclic: bool = False,
    max_iters: int | None = None,
) -> LacamOutcome:
    """Run LaCAM* (or plain LaCAM with ``star=False``) until the time limit, or until
    ``improve_for`` seconds after the first solution. With ``acyclic``, no step moves AGVs
    in a cycle (each into the vertex the next leaves): real AGVs, which must wait for a zone
    to be released, cannot do that; following one another stays allowed. ``max_iters``
    bounds the search by its own count of iterations, which (with ``star=False`` and no time
    limit) makes the result the same on any machine."""
    t0 = time.perf_counter()
    n = int(starts.size)
    v_count = int(nbr.shape[0])
    cap_h = int(max(1024, min(1_000_000, MEMORY_BUDGET // max(1, n * 12))))
    C = np.empty((cap_h, n), dtype=np.int32)
    prio = np.empty((cap_h, n), dtype=np.float32)
    order = np.empty((cap_h, n), dtype=np.int32)
    parent = np.full(cap_h, NIL, dtype=np.int32)
    g = np.zeros(cap_h, dtype=np.int64)
    h = np.zeros(cap_h, dtype=np.int64)
    l_head = np.full(cap_h, NIL, dtype=np.int32)
    l_tail = np.full(cap_h, NIL, dtype=np.int32)
    nb_head = np.full(cap_h, NIL, dtype=np.int32)
    cap_l, cap_e, cap_t = 1 << 14, 1 << 14, 1 << 14
    lnodes = [np.empty(cap_l, dtype=np.int32) for _ in range(5)]
    edges: list[NDArray[Any]] = [
        np.empty(cap_e, dtype=np.int32),
        np.empty(cap_e, dtype=np.int32),
        np.empty(cap_e, dtype=np.int64),
    ]
    ht_key = np.zeros(cap_t, dtype=np.uint64)
    ht_val = np.full(cap_t, NIL, dtype=np.int32)
    open_stack = np.empty(1 << 14, dtype=np.int32)
    queue = np.empty(cap_h, dtype=np.int32)
    in_queue = np.zeros(cap_h, dtype=np.uint8)
    counters = np.zeros(8, dtype=np.int64)
    ws = pibt_workspace(n, v_count)
    ws.update(
        ws_Q=np.empty(n, dtype=np.int32),
        fixed_who=np.empty(n + 1, np.int32),
        fixed_where=np.empty(n + 1, np.int32),
    )
    # the start node
    starts32 = starts.astype(np.int32)
    goals32 = goals.astype(np.int32)
    C[0] = starts32
    prio[0] = (dist[np.arange(n), starts32] / max(n, 1)).astype(np.float32)
    order[0] = np.argsort(-prio[0], kind="mergesort").astype(np.int32)
    h[0] = int(dist[np.arange(n), starts32].astype(np.int64).sum())
    for arr in lnodes:
        arr[0] = 0
    lnodes[0][0] = NIL  # parent
    lnodes[3][0] = 0  # depth
    lnodes[4][0] = NIL  # next
    l_head[0] = l_tail[0] = 0
    counters[:] = [1, 1, 0, 1, NIL, 0, 1, 0]
    open_stack[0] = 0
    slot = int(_hash(starts32, v_count) & np.uint64(cap_t - 1))
    ht_key[slot] = _hash(starts32, v_count)
    ht_val[slot] = 0
    deadline = t0 + time_limit
    time_to_first = float("nan")
    chunk = FIRST_CHUNK
    status = RUNNING
    while True:
        t_chunk = time.perf_counter()
        status = search(
            nbr,
            dist,
            goals32,
            C,
            prio,
            order,
            parent,
            g,
            h,
            l_head,
            l_tail,
            lnodes[0],
            lnodes[1],
            lnodes[2],
            lnodes[3],
            lnodes[4],
            nb_head,
            edges[0],
            edges[1],
            edges[2],
            ht_key,
            ht_val,
            open_stack,
            queue,
            in_queue,
            counters,
            max_iters=chunk
            if max_iters is None
            else max(1, min(chunk, max_iters - int(counters[5]))),
            star=star,
            seed=seed,
            acyclic=acyclic,
            **ws,
        )
        now = time.perf_counter()
        if status == FOUND:
            time_to_first = now - t0
            if not star:
                break
            if improve_for is not None:
                deadline = min(deadline, now + improve_for)
        elif status == GROW_L:
            lnodes = [np.concatenate([a, np.empty_like(a)]) for a in lnodes]
        elif status == GROW_E:
            edges = [np.concatenate([a, np.empty_like(a)]) for a in edges]
        elif status == GROW_T:
            new_key = np.zeros(ht_key.size * 2, dtype=np.uint64)
            new_val = np.full(ht_key.size * 2, NIL, dtype=np.int32)
            rehash(ht_key, ht_val, new_key, new_val)
            ht_key, ht_val = new_key, new_val
        elif status == GROW_O:
            open_stack = np.concatenate([open_stack, np.empty_like(open_stack)])
        elif status in (EXHAUSTED, FULL):
            break
        if now >= deadline or (max_iters is not None and counters[5] >= max_iters):
            break
        # aim at about 20 ms a chunk, so that the deadline is kept
        spent = now - t_chunk
        if ADAPT_CHUNKS and status == RUNNING and spent < 0.01:
            chunk = min(chunk * 2, 1 << 20)
        elif ADAPT_CHUNKS and spent > 0.04:
            chunk = max(8, chunk // 2)
    goal = int(counters[4])
    comp_time = time.perf_counter() - t0
    if goal == NIL:
        return LacamOutcome(
            None,
            False,
            status == EXHAUSTED,
            comp_time,
            comp_time,
            int(counters[0]),
            int(counters[5]),
        )
    path = [goal]
    while parent[path[-1]] != NIL:
        path.append(int(parent[path[-1]]))
    configs = C[np.array(path[::-1])]
    return LacamOutcome(
        configs.copy(),
        True,
        star and status == EXHAUSTED,
        time_to_first,
        comp_time,
        int(counters[0]),
        int(counters[5]),
    )
