"""EPIBT: PIBT over multi-action operations, the lifelong engine's step planner.

After Yukhnevich and Andreychuk, "Enhancing PIBT via Multi-Action Operations" (2025), the
approach of the League of Robot Runners 2024 winner. Every AGV chooses an *operation*: a short
string of D actions (forward, turn, wait in MAPF_T; a move or a wait in the 4-neighbour
model) that reserves its zones and edges for the next D steps. Operations are chosen in
priority order as PIBT chooses cells: when the best operation of an AGV collides with exactly
one other AGV's operation, that AGV is evicted and must find another operation that fits
(recursively, within a call budget), else the first one tries its next operation. Every AGV
starts from an operation that is known to fit (all-wait, or last step's operation shifted by
one step), so the result is always conflict-free. Only the first action is executed; the
next step plans again. "Turn, forward, forward" competes as one unit, so turning is planned
rather than stumbled into, and an AGV makes room by backing out over several steps.

States: MAPF_T ``4 * vertex + heading`` (headings E, S, W, N), 4-neighbour model ``vertex``.
An :class:`ActionModel` holds the successor table; :func:`operations` the operation pool.
"""

from __future__ import annotations

import itertools
import time
import warnings
from dataclasses import dataclass

import numpy as np
from numba import NumbaWarning, njit, objmode
from numpy.typing import NDArray

from agvtwin.planning.lattice import UNREACHABLE, Lattice

# The kernels release the GIL (the runtime plans in a worker thread while it takes in states);
# reading the clock takes it back for a moment, which is what numba warns of.
warnings.filterwarnings("ignore", "Code running in object mode won't allow", NumbaWarning)

MAPF_T = "mapf_t"
MAPF = "mapf"
_STEP = ((0, 1), (1, 0), (0, -1), (-1, 0))  # (d_row, d_col) per heading E, S, W, N
CLOCK_EVERY = 16
"""AGVs between two readings of the clock in a sweep (a reading costs about 0.5 us)."""
ARRIVAL = -(1 << 40)
"""Score of an operation that reaches the target (plus its depth: sooner is better)."""


@dataclass(frozen=True, eq=False)
class ActionModel:
    """How AGVs move between states.

    Attributes:
        name: ``"mapf_t"`` or ``"mapf"``.
        letters: one letter per action (``"FRCW"``; ``"ESWN."`` for the 4-neighbour model).
        succ: ``(S, A)`` the state after each action (-1: it would leave the floor).
        cell: ``(S,)`` the vertex of each state.
        heading: ``(S,)`` the heading of each state (-1 in the 4-neighbour model).
        edge: ``(S, A)`` the undirected edge an action traverses (-1: it stays in its cell).
        wait: the index of the wait action.
    """

    name: str
    letters: str
    succ: NDArray[np.int32]
    cell: NDArray[np.int32]
    heading: NDArray[np.int8]
    edge: NDArray[np.int32]
    wait: int

    @property
    def n_states(self) -> int:
        """Number of states S."""
        return int(self.cell.size)

    def states(self, vertices: NDArray[np.int32], headings: NDArray[np.int64]) -> NDArray[np.int32]:
        """States of AGVs on ``vertices`` facing ``headings`` (ignored in the 4-neighbour model)."""
        vertices = np.asarray(vertices, dtype=np.int32)
        if self.name == MAPF:
            return vertices.copy()
        return (4 * vertices + np.asarray(headings, dtype=np.int32)).astype(np.int32)


def _edge_ids(nbr: NDArray[np.int32]) -> NDArray[np.int32]:
    """``(V, 4)`` undirected edge id per vertex and direction: ``2*u`` for u's east edge,
    ``2*u + 1`` for its south edge, so that both directions of an edge share the id."""
    v_count = nbr.shape[0]
    ids = np.full((v_count, 4), -1, dtype=np.int32)
    own = np.arange(v_count, dtype=np.int32)
    for d in range(4):
        ok = nbr[:, d] >= 0
        if d < 2:  # east and south: the edge belongs to this vertex
            ids[ok, d] = 2 * own[ok] + d
        else:  # west and north: it belongs to the neighbour (its east or south edge)
            ids[ok, d] = 2 * nbr[ok, d] + (d - 2)
    return ids


def mapf_t_model(lattice: Lattice) -> ActionModel:
    """The MAPF_T model: F (one vertex forward), R (turn clockwise), C (counter-clockwise), W."""
    nbr = lattice.nbr
    v_count = nbr.shape[0]
    ids = _edge_ids(nbr)
    v = np.repeat(np.arange(v_count, dtype=np.int32), 4)
    d = np.tile(np.arange(4, dtype=np.int32), v_count)
    ahead = nbr[v, d]
    succ = np.stack(
        [
            np.where(ahead >= 0, 4 * ahead + d, -1),
            4 * v + (d + 1) % 4,
            4 * v + (d + 3) % 4,
            4 * v + d,
        ],
        axis=1,
    ).astype(np.int32)
    edge = np.full((4 * v_count, 4), -1, dtype=np.int32)
    edge[:, 0] = ids[v, d]
    return ActionModel(MAPF_T, "FRCW", succ, v, d.astype(np.int8), edge, 3)


def mapf_model(lattice: Lattice) -> ActionModel:
    """The 4-neighbour model: move east, south, west or north (``ESWN``), or wait (``.``)."""
    nbr = lattice.nbr
    v_count = nbr.shape[0]
    own = np.arange(v_count, dtype=np.int32)
    succ = np.concatenate([nbr, own[:, None]], axis=1).astype(np.int32)
    edge = np.concatenate([_edge_ids(nbr), np.full((v_count, 1), -1, np.int32)], axis=1)
    heading = np.full(v_count, -1, dtype=np.int8)
    return ActionModel(MAPF, "ESWN.", succ, own, heading, edge, 4)


def operations(model: str, depth: int) -> NDArray[np.int8]:
    """The operation pool: every action string of length ``depth`` up to equivalence.

    Two strings are equivalent when they occupy the same cells at every step and end with the
    same heading (``RC`` is a wait, ``RRR`` is ``C``; ``CWW`` and ``WWC`` reserve alike); of
    each class the one with the fewest actions is kept, and of those the one that acts first.
    Row 0 is the all-wait operation.
    """
    if depth < 1:
        raise ValueError(f"operations need a depth of at least 1, got {depth}")
    letters = "FRCW" if model == MAPF_T else "ESWN."
    wait = letters.index("W" if model == MAPF_T else ".")
    strings = sorted(
        itertools.product(range(len(letters)), repeat=depth),
        key=lambda s: (sum(a != wait for a in s), [a == wait for a in s], s),
    )  # fewest actions first (C, not RRR), then acting first (CWW, not WWC)
    seen: dict[tuple[object, ...], tuple[int, ...]] = {}
    for string in strings:
        seen.setdefault(_signature(model, string), string)
    still = _signature(model, (wait,) * depth)
    pool = [string for sig, string in seen.items() if sig != still]
    return np.array([(wait,) * depth, *pool], dtype=np.int8)


@njit(cache=True, nogil=True)
def _h(
    dist: NDArray[np.int32],
    exact: bool,
    nbr: NDArray[np.int32],
    s: int,
    v: int,
    heading: int,
    forward_cost: NDArray[np.int32],
    turn_cost: int,
) -> int:
    """Steps to the target from state s (vertex v facing ``heading``): the table's entry when
    it is over states (``exact``), else the vertex table's plus the turns needed to face the
    nearest neighbour on a shortest path (heading -1: no turning). With ``forward_cost``
    (weighted vertex tables, guidance) the best first move: turning to face a neighbour (each
    90 degrees ``turn_cost``), the move's cost and the neighbour's entry."""
    if exact:
        return int(dist[s])
    here = int(dist[v])
    if here == 0 or heading < 0 or here >= UNREACHABLE:
        return here
    if forward_cost.shape[0] > 0:
        cheapest = UNREACHABLE
        for k in range(4):
            u = nbr[v, k]
            if u >= 0 and dist[u] < UNREACHABLE:
                t = (k - heading) % 4
                t = 1 if t == 3 else t
                c = t * turn_cost + forward_cost[v, k] + dist[u]
                if c < cheapest:
                    cheapest = c
        return int(cheapest)
    best = 2
    for k in range(4):
        u = nbr[v, k]
        if u >= 0 and dist[u] == here - 1:
            t = (k - heading) % 4
            t = 1 if t == 3 else t
            if t < best:
                best = t
    return here + best


@njit(cache=True, nogil=True)
def score_operations(
    succ: NDArray[np.int32],
    cell: NDArray[np.int32],
    heading: NDArray[np.int8],
    nbr: NDArray[np.int32],
    ops: NDArray[np.int8],
    state: NDArray[np.int32],
    target: NDArray[np.int32],
    tables: NDArray[np.int32],
    exact: bool,
    slot: NDArray[np.int32],
    after_slot: NDArray[np.int32],
    keep: NDArray[np.int32],
    cand: NDArray[np.int16],
    n_cand: NDArray[np.int32],
    moving: NDArray[np.bool_],
    must_move: NDArray[np.bool_],
    forward_cost: NDArray[np.int32],
    turn_cost: int,
    op_score: NDArray[np.int64],
) -> None:
    """Each AGV's feasible operations, best first, into ``cand[i, :n_cand[i]]``, and every
    operation's score into ``op_score[i, k]`` when it has rows (lower is better; an operation
    that would leave the floor gets ``UNREACHABLE``, for :func:`epibt_lns`).

    ``tables`` rows are over states when ``exact``, else over vertices (weighted by
    ``forward_cost`` and ``turn_cost`` when it has rows, see :func:`_h`); ``slot`` is each AGV's
    row for its target, ``after_slot`` for the errand after it (-1: none). An operation that
    reaches the target scores ARRIVAL plus the step it arrives, then the steps from where it
    ends to the next errand (so that an AGV arrives facing its way on); any other ``D * h(end)
    + sum of h over its steps``, so that progress counts most at the end and earlier progress
    breaks ties. Operation ``keep[i]`` (last step's plan) wins ties, so that AGVs do not
    waver between equal choices. An AGV with ``must_move[i]`` only gets the operations that
    are ``moving``.
    """
    n, depth = state.size, ops.shape[1]
    scores = np.empty(ops.shape[0], dtype=np.int64)
    for i in range(n):
        dist = tables[slot[i]]
        nxt = tables[after_slot[i]] if after_slot[i] >= 0 else dist
        count = 0
        scoring = op_score.shape[0] > 0
        for k in range(ops.shape[0]):
            if must_move[i] and not moving[k] and not scoring:
                continue
            s = state[i]
            total = 0
            arrived = -1
            for t in range(depth):
                s = succ[s, ops[k, t]]
                if s < 0:
                    break
                if arrived < 0 and cell[s] == target[i]:
                    arrived = t
                total += _h(dist, exact, nbr, s, cell[s], heading[s], forward_cost, turn_cost)
            if s < 0:
                if scoring:
                    op_score[i, k] = UNREACHABLE
                continue
            if arrived >= 0:
                score = ARRIVAL + (arrived << 32)  # above any table entry (< 2**30)
                if after_slot[i] >= 0:
                    score += _h(nxt, exact, nbr, s, cell[s], heading[s], forward_cost, turn_cost)
            else:
                score = (
                    depth * _h(dist, exact, nbr, s, cell[s], heading[s], forward_cost, turn_cost)
                    + total
                )
            score = 2 * score - (1 if k == keep[i] else 0)
            if scoring:
                op_score[i, k] = score
            if must_move[i] and not moving[k]:
                continue
            scores[count] = score
            cand[i, count] = k
            count += 1
        order = np.argsort(scores[:count], kind="mergesort")
        picked = cand[i, :count].copy()
        for j in range(count):
            cand[i, j] = picked[order[j]]
        n_cand[i] = count


@njit(cache=True, nogil=True)
def _mark(
    succ: NDArray[np.int32],
    cell: NDArray[np.int32],
    edge: NDArray[np.int32],
    ops: NDArray[np.int8],
    s: int,
    k: int,
    value: int,
    used_pos: NDArray[np.int32],
    used_edge: NDArray[np.int32],
) -> None:
    """Write ``value`` (an AGV, or -1 to release) on the cells and edges of operation k."""
    depth = ops.shape[1]
    for t in range(depth):
        a = ops[k, t]
        e = edge[s, a]
        s = succ[s, a]
        used_pos[cell[s] * depth + t] = value
        if e >= 0:
            used_edge[e * depth + t] = value


@njit(cache=True, nogil=True)
def _collider(
    succ: NDArray[np.int32],
    cell: NDArray[np.int32],
    edge: NDArray[np.int32],
    ops: NDArray[np.int8],
    s: int,
    k: int,
    me: int,
    used_pos: NDArray[np.int32],
    used_edge: NDArray[np.int32],
) -> int:
    """The one AGV whose reservation operation k of ``me`` meets (-1: none, -2: several)."""
    depth = ops.shape[1]
    found = -1
    for t in range(depth):
        a = ops[k, t]
        e = edge[s, a]
        s = succ[s, a]
        other = used_pos[cell[s] * depth + t]
        if other >= 0 and other != me:
            if found == -1:
                found = other
            elif found != other:
                return -2
        if e >= 0:
            other = used_edge[e * depth + t]
            if other >= 0 and other != me:
                if found == -1:
                    found = other
                elif found != other:
                    return -2
    return found


@njit(cache=True, nogil=True)
def _try(
    r: int,
    succ: NDArray[np.int32],
    cell: NDArray[np.int32],
    edge: NDArray[np.int32],
    ops: NDArray[np.int8],
    state: NDArray[np.int32],
    cand: NDArray[np.int16],
    n_cand: NDArray[np.int32],
    desire: NDArray[np.int32],
    visited: NDArray[np.bool_],
    used_pos: NDArray[np.int32],
    used_edge: NDArray[np.int32],
    calls: int,
    stack: NDArray[np.int64],
    first: int,
    skip: float,
) -> int:
    """Give AGV r (holding nothing) its best operation that fits among its first ``first``
    candidates, evicting at most one AGV per operation, who must then find one itself (depth
    first, at most ``calls`` evictions; each eviction is passed over with probability
    ``skip``, so that repeated tries explore other chains). Returns the depth of the chain
    (``stack[0..depth, 0]`` are the AGVs that changed operation, ``stack[d, 4]`` the old
    operation of ``stack[d + 1, 0]``), -1 when nothing fits (and nothing changed).

    The recursion is an explicit stack (numba cannot cache recursive functions): row d holds
    the AGV, its next candidate, and the operation, evicted AGV and that AGV's operation of
    the eviction being tried.
    """
    depth = 0
    stack[0, 0], stack[0, 1] = r, 0
    visited[r] = True
    while depth >= 0:
        a, j = stack[depth, 0], stack[depth, 1]
        deeper = False
        last = first if depth == 0 else n_cand[a]
        while j < last:
            k = int(cand[a, j])
            j += 1
            c = _collider(succ, cell, edge, ops, int(state[a]), k, a, used_pos, used_edge)
            if c == -1:  # it fits: every AGV on the stack keeps what it took
                desire[a] = k
                _mark(succ, cell, edge, ops, int(state[a]), k, a, used_pos, used_edge)
                return depth
            if c >= 0 and not visited[c] and calls > 0:
                if skip > 0.0 and np.random.random() < skip:
                    continue
                calls -= 1
                old = int(desire[c])
                _mark(succ, cell, edge, ops, int(state[c]), old, -1, used_pos, used_edge)
                _mark(succ, cell, edge, ops, int(state[a]), k, a, used_pos, used_edge)
                desire[a] = k
                stack[depth, 1], stack[depth, 2], stack[depth, 3], stack[depth, 4] = j, k, c, old
                depth += 1
                stack[depth, 0], stack[depth, 1] = c, 0
                visited[c] = True
                deeper = True
                break
        if deeper:
            continue
        visited[a] = False  # a found nothing: undo the eviction that brought it here
        depth -= 1
        if depth >= 0:
            p, k, c, old = stack[depth, 0], stack[depth, 2], stack[depth, 3], stack[depth, 4]
            _mark(succ, cell, edge, ops, int(state[p]), k, -1, used_pos, used_edge)
            _mark(succ, cell, edge, ops, int(state[c]), old, c, used_pos, used_edge)
            desire[c] = old
    return -1


@njit(cache=True, nogil=True)
def _reserve_all(
    succ: NDArray[np.int32],
    cell: NDArray[np.int32],
    edge: NDArray[np.int32],
    ops: NDArray[np.int8],
    state: NDArray[np.int32],
    desire: NDArray[np.int32],
    blocked: NDArray[np.int32],
    used_pos: NDArray[np.int32],
    used_edge: NDArray[np.int32],
    on: bool,
) -> None:
    """Write (``on``) or clear every AGV's operation and the ``blocked`` vertices (held by
    AGV ``n``, the keeper nobody may evict) in the work arrays."""
    n, depth = state.size, ops.shape[1]
    for v in blocked:
        for t in range(depth):
            used_pos[v * depth + t] = n if on else -1
    for i in range(n):
        _mark(succ, cell, edge, ops, state[i], desire[i], i if on else -1, used_pos, used_edge)


@njit(cache=True, nogil=True)
def epibt_sweeps(
    succ: NDArray[np.int32],
    cell: NDArray[np.int32],
    edge: NDArray[np.int32],
    ops: NDArray[np.int8],
    state: NDArray[np.int32],
    cand: NDArray[np.int16],
    n_cand: NDArray[np.int32],
    order: NDArray[np.int32],
    desire: NDArray[np.int32],
    used_pos: NDArray[np.int32],
    used_edge: NDArray[np.int32],
    sweeps: int,
    budget: int,
    blocked: NDArray[np.int32],
    deadline: float,
) -> int:
    """Improve every AGV's operation in priority order, ``sweeps`` times; return how many
    AGVs changed operation in the last sweep (0: nothing more to gain by sweeping), or -1 when
    ``deadline`` (a ``time.perf_counter`` value) came first: the AGVs not reached keep the
    operation they came with, so the result fits together all the same. On a jammed floor
    with 10,000 AGVs one sweep can take seconds, so the clock is read every
    :data:`CLOCK_EVERY` AGVs, not only between sweeps.

    ``desire`` holds an operation per AGV that is mutually conflict-free on entry and is so
    again on exit; ``used_pos``/``used_edge`` (``-1`` filled, ``V*D`` and ``2V*D``) are the
    work arrays and are left clean. No operation may enter a ``blocked`` vertex (an AGV with
    no candidates, ``n_cand == 0``, keeps its operation and cannot be evicted).
    """
    n = state.size
    before = desire.copy()
    changed = 0
    visited = np.zeros(n + 1, dtype=np.bool_)  # n: the keeper of blocked vertices
    stack = np.empty((n + 1, 5), dtype=np.int64)
    _reserve_all(succ, cell, edge, ops, state, desire, blocked, used_pos, used_edge, True)
    late = False
    for _ in range(sweeps):
        visited[:] = False
        visited[n] = True
        before[:] = desire
        for rank, r in enumerate(order):
            if rank % CLOCK_EVERY == 0:
                with objmode(now="float64"):
                    now = time.perf_counter()
                if now > deadline:
                    late = True
                    break
            if visited[r]:
                continue
            old = desire[r]
            _mark(succ, cell, edge, ops, state[r], old, -1, used_pos, used_edge)
            if _try(r, succ, cell, edge, ops, state, cand, n_cand, desire, visited,
                    used_pos, used_edge, budget, stack, n_cand[r], 0.0) < 0:  # fmt: skip
                desire[r] = old
                _mark(succ, cell, edge, ops, state[r], old, r, used_pos, used_edge)
        changed = 0
        for i in range(n):
            if desire[i] != before[i]:
                changed += 1
        if late:
            changed = -1
            break
    _reserve_all(succ, cell, edge, ops, state, desire, blocked, used_pos, used_edge, False)
    return changed


@njit(cache=True, nogil=True)
def epibt_lns(
    succ: NDArray[np.int32],
    cell: NDArray[np.int32],
    edge: NDArray[np.int32],
    ops: NDArray[np.int8],
    state: NDArray[np.int32],
    cand: NDArray[np.int16],
    n_cand: NDArray[np.int32],
    op_score: NDArray[np.int64],
    weight: NDArray[np.float64],
    desire: NDArray[np.int32],
    used_pos: NDArray[np.int32],
    used_edge: NDArray[np.int32],
    budget: int,
    blocked: NDArray[np.int32],
    deadline: float,
    seed: int,
    skip: float,
    patience: int,
) -> int:
    """Local search over the operations after the sweeps, until ``deadline`` or until
    ``patience`` tries in a row kept nothing: return how many moves it kept.

    The sweeps settle AGVs in priority order, and a settled AGV is never evicted again in
    that sweep, so an AGV of low priority cannot get a better operation by pushing one of
    high priority onto an equally good one. Here a random AGV that is not on its best
    operation tries its better ones again, evicting any AGV (a chain, as in a sweep, each
    eviction passed over with probability ``skip`` so that tries differ); the change is kept
    when the objective, the sum over AGVs of ``weight * op_score`` of their operation, falls,
    else undone; an AGV of weight 0 is never picked and gives way for free. ``desire`` is
    conflict-free on entry and on exit; the work arrays are left clean, as by
    :func:`epibt_sweeps`.
    """
    n = state.size
    if n == 0:
        return 0
    np.random.seed(seed)
    visited = np.zeros(n + 1, dtype=np.bool_)
    visited[n] = True  # n: the keeper of blocked vertices
    stack = np.empty((n + 1, 5), dtype=np.int64)
    olds = np.empty(n + 1, dtype=np.int64)
    _reserve_all(succ, cell, edge, ops, state, desire, blocked, used_pos, used_edge, True)
    kept = 0
    tries = 0
    idle = 0  # tries since the last kept move
    while idle < patience:
        idle += 1
        if tries % CLOCK_EVERY == 0:
            with objmode(now="float64"):
                now = time.perf_counter()
            if now > deadline:
                break
        tries += 1
        r = np.random.randint(0, n)
        if weight[r] <= 0.0:  # it counts for nothing: no move of its own to gain by
            continue
        current = desire[r]
        better = 0  # r's candidates before its current operation are the better ones
        while better < n_cand[r] and cand[r, better] != current:
            better += 1
        if better == 0:
            continue
        _mark(succ, cell, edge, ops, state[r], current, -1, used_pos, used_edge)
        d = _try(r, succ, cell, edge, ops, state, cand, n_cand, desire, visited, used_pos,
                 used_edge, budget, stack, better, skip)  # fmt: skip
        if d < 0:
            desire[r] = current
            _mark(succ, cell, edge, ops, state[r], current, r, used_pos, used_edge)
            continue
        delta = 0.0
        for j in range(d + 1):
            a = stack[j, 0]
            olds[j] = current if j == 0 else stack[j - 1, 4]
            delta += weight[a] * float(op_score[a, desire[a]] - op_score[a, olds[j]])
        if delta < 0.0:
            kept += 1
            idle = 0
        else:  # worse or no better: put the chain back as it was
            for j in range(d + 1):
                a = stack[j, 0]
                _mark(succ, cell, edge, ops, state[a], desire[a], -1, used_pos, used_edge)
            for j in range(d + 1):
                a = stack[j, 0]
                desire[a] = olds[j]
                _mark(succ, cell, edge, ops, state[a], desire[a], a, used_pos, used_edge)
        for j in range(d + 1):
            visited[stack[j, 0]] = False
    _reserve_all(succ, cell, edge, ops, state, desire, blocked, used_pos, used_edge, False)
    return kept


def shift_table(model: ActionModel, ops: NDArray[np.int8]) -> NDArray[np.int32]:
    """For each operation, the pool's operation that reserves what it reserves from its second
    step on, then waits: last step's plan carried forward (0, all-wait, when there is none)."""
    index = {_signature(model.name, tuple(row)): k for k, row in enumerate(ops.tolist())}
    return np.array(
        [index.get(_signature(model.name, (*row[1:], model.wait)), 0) for row in ops.tolist()],
        dtype=np.int32,
    )


def _signature(model: str, string: tuple[int, ...]) -> tuple[object, ...]:
    """The cells a string occupies step by step from the origin facing east, and its heading."""
    a = b = heading = 0
    cells: list[tuple[int, int]] = []
    for act in string:
        if model == MAPF_T:
            if act == 0:
                a, b = a + _STEP[heading][0], b + _STEP[heading][1]
            elif act in (1, 2):
                heading = (heading + (1 if act == 1 else 3)) % 4
        elif act < 4:
            a, b = a + _STEP[act][0], b + _STEP[act][1]
        cells.append((a, b))
    return (*cells, heading)
