"""PIBT: Priority Inheritance with Backtracking (Okumura et al., AIJ 2022).

One call computes one collision-free next configuration for all AGVs. Agents pick their next
vertex in priority order, nearest to their goal first; an agent that wants a vertex held by an
undecided agent lends it its priority, and that agent must move first (recursively); when it
cannot, the first agent tries its next candidate (backtracking). The recursion is an explicit
stack so that it runs inside numba.

``pibt_step`` also takes constraints ("agent i goes to v"), which is how LaCAM uses it as its
configuration generator. The standalone planner :func:`plan_pibt` runs it step after step with
PIBT's aging priorities; it is fast but incomplete (it can livelock in corridors and dead ends).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

NIL = -1


def pibt_workspace(n_agents: int, n_vertices: int) -> dict[str, NDArray[np.int32]]:
    """The work arrays of :func:`pibt_step` (keyword arguments), allocated once per run:
    occupancy tables (all NIL, as pibt_step requires and leaves them) and the explicit stack."""
    return {
        "occ_now": np.full(n_vertices, NIL, dtype=np.int32),
        "occ_next": np.full(n_vertices, NIL, dtype=np.int32),
        "touched": np.empty(6 * n_agents + 1, dtype=np.int32),
        "agent": np.empty(n_agents + 1, dtype=np.int32),
        "cursor": np.empty(n_agents + 1, dtype=np.int32),
        "count": np.empty(n_agents + 1, dtype=np.int32),
        "cand": np.empty((n_agents + 1, 5), dtype=np.int32),
        "partner": np.empty(n_agents + 1, dtype=np.int32),
    }


@njit(cache=True, nogil=True)
def seed_kernels(seed: int) -> None:
    """Seed numba's random generator, which the kernels' tie-breaking draws from."""
    np.random.seed(seed)


@njit(cache=True, nogil=True)
def _candidates(
    i: int, v: int, nbr: NDArray[np.int32], dist: NDArray[np.int32], out: NDArray[np.int32]
) -> int:
    """Fill ``out`` with v's neighbours and v, nearest to agent i's goal first (random ties)."""
    k = 0
    for d in range(4):
        u = nbr[v, d]
        if u >= 0:
            out[k] = u
            k += 1
    out[k] = v
    k += 1
    for a in range(k - 1, 0, -1):  # shuffle, then a stable sort: ties in random order
        b = np.random.randint(0, a + 1)
        out[a], out[b] = out[b], out[a]
    for a in range(1, k):
        x = out[a]
        key = dist[i, x]
        b = a - 1
        while b >= 0 and dist[i, out[b]] > key:
            out[b + 1] = out[b]
            b -= 1
        out[b + 1] = x
    return k


@njit(cache=True, nogil=True)
def _degree(nbr: NDArray[np.int32], v: int) -> int:
    k = 0
    for d in range(4):
        if nbr[v, d] >= 0:
            k += 1
    return k


@njit(cache=True, nogil=True)
def _exits(
    nbr: NDArray[np.int32],
    goals: NDArray[np.int32],
    occ_now: NDArray[np.int32],
    v: int,
    came_from: int,
) -> tuple[int, int]:
    """Ways on from v, not back to came_from and not into a dead end where an agent rests at
    its goal: (how many, the last one seen)."""
    count, last = 0, NIL
    for d in range(4):
        u = nbr[v, d]
        if u < 0 or u == came_from:
            continue
        a = occ_now[u]
        if _degree(nbr, u) == 1 and a != NIL and goals[a] == u:
            continue
        count += 1
        last = u
    return count, last


@njit(cache=True, nogil=True)
def _swap_required(
    nbr: NDArray[np.int32],
    dist: NDArray[np.int32],
    goals: NDArray[np.int32],
    occ_now: NDArray[np.int32],
    pusher: int,
    puller: int,
    at_pusher: int,
    at_puller: int,
) -> bool:
    """Whether two agents facing each other in a one-lane passage must trade places.

    Walk in the pusher's direction while it gets nearer to its goal; if the passage opens (two
    or more ways on) they can pass each other, so no swap is needed. Otherwise a swap is needed
    when it brings both nearer their goals (or the pusher already sits on its goal).
    """
    v_push, v_pull = at_pusher, at_puller
    while dist[pusher, v_pull] < dist[pusher, v_push]:
        ways, nxt = _exits(nbr, goals, occ_now, v_pull, v_push)
        if ways >= 2:
            return False
        if ways == 0:
            break
        v_push, v_pull = v_pull, nxt
    return bool(dist[puller, v_push] < dist[puller, v_pull]) and (
        dist[pusher, v_push] == 0 or dist[pusher, v_pull] < dist[pusher, v_push]
    )


@njit(cache=True, nogil=True)
def _swap_possible(
    nbr: NDArray[np.int32],
    goals: NDArray[np.int32],
    occ_now: NDArray[np.int32],
    at_pusher: int,
    at_puller: int,
) -> bool:
    """Whether the passage behind the puller opens somewhere, so the two can trade places."""
    v_push, v_pull = at_pusher, at_puller
    while v_pull != at_pusher:
        ways, nxt = _exits(nbr, goals, occ_now, v_pull, v_push)
        if ways >= 2:
            return True
        if ways == 0:
            return False
        v_push, v_pull = v_pull, nxt
    return False


@njit(cache=True, nogil=True)
def _swap_partner(
    i: int,
    nbr: NDArray[np.int32],
    dist: NDArray[np.int32],
    goals: NDArray[np.int32],
    C: NDArray[np.int32],
    Q: NDArray[np.int32],
    occ_now: NDArray[np.int32],
    best: int,
) -> int:
    """The agent that i should swap with (LaCAM3's swap and clear operations), or NIL.

    Swap: the agent j on i's best next vertex is undecided and they must trade places. Clear:
    a neighbour k of i must get past i the other way, towards i's best vertex.
    """
    j = occ_now[best]
    if (
        j != NIL
        and j != i
        and Q[j] == NIL
        and _swap_required(nbr, dist, goals, occ_now, i, j, C[i], C[j])
        and _swap_possible(nbr, goals, occ_now, C[j], C[i])
    ):
        return int(j)
    for d in range(4):
        u = nbr[C[i], d]
        if u < 0:
            continue
        k = occ_now[u]
        if k == NIL or k == i or best == C[k]:  # noqa: SIM109 - numba has no tuple "in"
            continue
        if _swap_required(nbr, dist, goals, occ_now, k, i, C[i], best) and _swap_possible(
            nbr, goals, occ_now, best, C[i]
        ):
            return int(k)
    return NIL


@njit(cache=True, nogil=True)
def _open_level(
    sp: int,
    i: int,
    nbr: NDArray[np.int32],
    dist: NDArray[np.int32],
    goals: NDArray[np.int32],
    C: NDArray[np.int32],
    Q: NDArray[np.int32],
    occ_now: NDArray[np.int32],
    agent: NDArray[np.int32],
    cursor: NDArray[np.int32],
    count: NDArray[np.int32],
    cand: NDArray[np.int32],
    partner: NDArray[np.int32],
    use_swap: bool,
) -> None:
    """Start agent i's turn at stack level sp: its candidates, reversed when it must swap."""
    agent[sp] = i
    k = _candidates(i, C[i], nbr, dist, cand[sp])
    count[sp] = k
    cursor[sp] = 0
    partner[sp] = NIL
    if use_swap:
        j = _swap_partner(i, nbr, dist, goals, C, Q, occ_now, cand[sp, 0])
        if j != NIL:
            partner[sp] = j
            for a in range(k // 2):
                cand[sp, a], cand[sp, k - 1 - a] = cand[sp, k - 1 - a], cand[sp, a]


@njit(cache=True, nogil=True)
def _push(
    root: int,
    nbr: NDArray[np.int32],
    dist: NDArray[np.int32],
    goals: NDArray[np.int32],
    C: NDArray[np.int32],
    Q: NDArray[np.int32],
    occ_now: NDArray[np.int32],
    occ_next: NDArray[np.int32],
    touched: NDArray[np.int32],
    n_touched: NDArray[np.int64],
    agent: NDArray[np.int32],
    cursor: NDArray[np.int32],
    count: NDArray[np.int32],
    cand: NDArray[np.int32],
    partner: NDArray[np.int32],
    use_swap: bool,
) -> bool:
    """PIBT's recursive funcPIBT(root) with an explicit stack; True when root found a vertex.

    With ``use_swap``, an agent that must trade places with another in a one-lane passage
    steps back first and then pulls the other into the vertex it left (LaCAM3's swap).
    """
    sp = 0
    _open_level(
        0, root, nbr, dist, goals, C, Q, occ_now, agent, cursor, count, cand, partner, use_swap
    )
    child_ok = -1  # -1: nothing returned yet, 0: the child failed, 1: the child succeeded
    while True:
        i = agent[sp]
        succeeded = child_ok == 1  # the agent we pushed moved away: i keeps its vertex
        descended = False
        child_ok = -1
        while not succeeded and cursor[sp] < count[sp]:
            v = cand[sp, cursor[sp]]
            cursor[sp] += 1
            if occ_next[v] != NIL:  # vertex conflict
                continue
            j = occ_now[v]
            if j != NIL and Q[j] == C[i]:  # swap conflict
                continue
            Q[i] = v
            occ_next[v] = i
            touched[n_touched[0]] = v
            n_touched[0] += 1
            if j != NIL and j != i and Q[j] == NIL:  # priority inheritance
                sp += 1
                _open_level(
                    sp,
                    j,
                    nbr,
                    dist,
                    goals,
                    C,
                    Q,
                    occ_now,
                    agent,
                    cursor,
                    count,
                    cand,
                    partner,
                    use_swap,
                )
                descended = True
                break
            succeeded = True
        if descended:
            continue
        if succeeded:
            j = partner[sp]
            if cursor[sp] == 1 and j != NIL and Q[j] == NIL and occ_next[C[i]] == NIL:
                Q[j] = C[i]  # pull the swap partner into the vertex i left
                occ_next[C[i]] = j
                touched[n_touched[0]] = C[i]
                n_touched[0] += 1
            if sp == 0:
                return True
            sp -= 1
            child_ok = 1
            continue
        # no vertex left: stay (the caller sees the failure)
        Q[i] = C[i]
        occ_next[C[i]] = i
        touched[n_touched[0]] = C[i]
        n_touched[0] += 1
        if sp == 0:
            return False
        sp -= 1
        child_ok = 0


@njit(cache=True, nogil=True)
def pibt_step(
    nbr: NDArray[np.int32],
    dist: NDArray[np.int32],
    goals: NDArray[np.int32],
    C: NDArray[np.int32],
    order: NDArray[np.int32],
    fixed_who: NDArray[np.int32],
    fixed_where: NDArray[np.int32],
    n_fixed: int,
    Q: NDArray[np.int32],
    occ_now: NDArray[np.int32],
    occ_next: NDArray[np.int32],
    touched: NDArray[np.int32],
    agent: NDArray[np.int32],
    cursor: NDArray[np.int32],
    count: NDArray[np.int32],
    cand: NDArray[np.int32],
    partner: NDArray[np.int32],
    use_swap: bool,
) -> bool:
    """Next configuration ``Q`` from ``C``: constrained agents first, then PIBT in ``order``.

    ``occ_now`` and ``occ_next`` must be all NIL on entry and are all NIL again on return.
    Returns False when the constraints conflict or an agent finds no vertex.
    """
    n = C.size
    n_touched = np.zeros(1, dtype=np.int64)
    for i in range(n):
        Q[i] = NIL
        occ_now[C[i]] = i
    ok = True
    for k in range(n_fixed):
        i = fixed_who[k]
        v = fixed_where[k]
        if occ_next[v] != NIL:
            ok = False
            break
        j = occ_now[v]
        if j != NIL and j != i and Q[j] == C[i]:
            ok = False
            break
        Q[i] = v
        occ_next[v] = i
        touched[n_touched[0]] = v
        n_touched[0] += 1
    if ok:
        for k in range(n):
            i = order[k]
            if Q[i] == NIL and not _push(
                i,
                nbr,
                dist,
                goals,
                C,
                Q,
                occ_now,
                occ_next,
                touched,
                n_touched,
                agent,
                cursor,
                count,
                cand,
                partner,
                use_swap,
            ):
                ok = False
                break
    for i in range(n):
        occ_now[C[i]] = NIL
    for k in range(n_touched[0]):
        occ_next[touched[k]] = NIL
    return ok


@njit(cache=True, nogil=True)
def _pibt_run(
    nbr: NDArray[np.int32],
    dist: NDArray[np.int32],
    starts: NDArray[np.int32],
    goals: NDArray[np.int32],
    max_steps: int,
    seed: int,
    use_swap: bool,
) -> NDArray[np.int32]:
    """Plain PIBT until all agents are at their goals or ``max_steps``; returns the configs."""
    np.random.seed(seed)
    n = starts.size
    v_count = nbr.shape[0]
    configs = np.empty((max_steps + 1, n), dtype=np.int32)
    configs[0] = starts
    prio = np.empty(n, dtype=np.float64)
    for i in range(n):
        prio[i] = dist[i, starts[i]] / max(n, 1)
    occ_now = np.full(v_count, NIL, dtype=np.int32)
    occ_next = np.full(v_count, NIL, dtype=np.int32)
    touched = np.empty(6 * n + 1, dtype=np.int32)
    agent = np.empty(n + 1, dtype=np.int32)
    cursor = np.empty(n + 1, dtype=np.int32)
    count = np.empty(n + 1, dtype=np.int32)
    cand = np.empty((n + 1, 5), dtype=np.int32)
    partner = np.empty(n + 1, dtype=np.int32)
    empty = np.empty(0, dtype=np.int32)
    Q = np.empty(n, dtype=np.int32)
    t = 0
    while t < max_steps:
        done = True
        for i in range(n):
            if configs[t, i] != goals[i]:
                done = False
                break
        if done:
            break
        order = np.argsort(-prio).astype(np.int32)
        pibt_step(
            nbr,
            dist,
            goals,
            configs[t],
            order,
            empty,
            empty,
            0,
            Q,
            occ_now,
            occ_next,
            touched,
            agent,
            cursor,
            count,
            cand,
            partner,
            use_swap,
        )
        configs[t + 1] = Q
        t += 1
        for i in range(n):
            if Q[i] != goals[i]:
                prio[i] += 1.0
            else:
                prio[i] -= np.floor(prio[i])
    return configs[: t + 1].copy()


def plan_pibt(
    nbr: NDArray[np.int32],
    dist: NDArray[np.int32],
    starts: NDArray[np.int32],
    goals: NDArray[np.int32],
    time_limit: float,
    seed: int,
    max_steps: int | None = None,
) -> tuple[NDArray[np.int32], bool]:
    """Run PIBT; return (configurations over time, solved)."""
    del time_limit  # one run is fast; its step bound is what ends a livelock
    # PIBT either arrives within a few times the longest distance or livelocks for good.
    longest = int(dist[np.arange(starts.size), starts].max(initial=0))
    steps = max_steps if max_steps is not None else 1000 + 4 * longest
    configs = _pibt_run(
        nbr, dist, starts.astype(np.int32), goals.astype(np.int32), steps, seed, True
    )
    return configs, bool(np.array_equal(configs[-1], goals))
