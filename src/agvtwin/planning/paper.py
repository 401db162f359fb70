"""The paper's second control layer (section IV.C): Dijkstra per AGV, then the waiting strategy.

Each AGV gets its own shortest path on H (a single-input single-output method that ignores the
others). Then, conflict by conflict in time order, the waiting strategy of the paper's Fig. 4:
find where two planned paths meet in space and time (the collision area), let the AGV that
reaches it first go on, and hold the other in the waiting zone (the zone before the collision
area on its path) until the first has passed; remaining AGVs follow the same strategy.

It is kept faithful, weaknesses included: it works in light traffic, and in crowded floors it
deadlocks (an AGV resting on its goal in a corridor, two AGVs meeting head-on in a one-lane
aisle). It always ends: when waiting cannot resolve a conflict it reports a deadlock, naming
the AGVs and the collision area, instead of waiting forever.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray

from agvtwin.planning.lattice import UNREACHABLE, bfs_avoiding

MAX_MEETINGS = 4
"""A pair of AGVs that still meet after this many waits, in changing roles or places, is
deadlocked (head-on in a one-lane aisle: each wait only moves the conflict along)."""

REROUTE_LOOKAHEAD = 8
"""Steps of the first AGV's path that the later AGV treats as obstacles when it recalculates."""

MAX_REPLANS = 8
"""How often one AGV may recalculate its path around parked AGVs before it counts as stuck."""

MAX_CELLS = 50_000_000
"""Most entries (steps x AGVs) the waiting strategy may grow its timed paths to."""


@dataclass(frozen=True)
class Wait:
    """One application of the waiting strategy (for the GUI and for analysis).

    Attributes:
        agent: the AGV that waits.
        first: the AGV that goes first through the collision area.
        waiting_zone: the vertex where ``agent`` waits.
        collision_area: the vertices where the paths met.
        since: the step the wait begins; until: the step ``agent`` moves on.
    """

    agent: int
    first: int
    waiting_zone: int
    collision_area: tuple[int, ...]
    since: int
    until: int


@dataclass
class PaperOutcome:
    """Timed paths of every AGV (vertex ids), or the deadlock that stopped the strategy."""

    configs: NDArray[np.int32]
    solved: bool
    deadlock: bool
    waits: list[Wait]
    deadlock_agents: tuple[int, ...] = ()
    collision_area: tuple[int, ...] = ()
    timed_out: bool = False
    replans: int = 0


@njit(cache=True, nogil=True)
def shortest_walks(
    nbr: NDArray[np.int32],
    dist: NDArray[np.int32],
    starts: NDArray[np.int32],
    goals: NDArray[np.int32],
) -> NDArray[np.int32]:
    """Each AGV's own shortest path, as ``(T+1, N)`` vertices, resting at the goal at the end.

    Distances to the goal are exact (breadth-first, which is Dijkstra on H's unit weights), so
    stepping to any neighbour one nearer follows a shortest path; ties go E, S, W, N.
    """
    n = starts.size
    longest = 0
    for i in range(n):
        longest = max(longest, dist[i, starts[i]])
    out = np.empty((longest + 1, n), dtype=np.int32)
    for i in range(n):
        v = starts[i]
        out[0, i] = v
        for t in range(1, longest + 1):
            if v != goals[i]:
                for d in range(4):
                    u = nbr[v, d]
                    if u >= 0 and dist[i, u] == dist[i, v] - 1:
                        v = u
                        break
            out[t, i] = v
    return out


def _first_conflict(paths: NDArray[np.int32], start: int) -> tuple[int, int, int, str] | None:
    """The earliest conflict at or after step ``start``: (step, agent, agent, kind)."""
    for t in range(start, paths.shape[0]):
        row = paths[t]
        order = np.argsort(row, kind="stable")
        same = row[order[1:]] == row[order[:-1]]
        if same.any():
            k = int(np.argmax(same))
            return t, int(order[k]), int(order[k + 1]), "vertex"
        if t + 1 < paths.shape[0]:
            nxt = paths[t + 1]
            moved = np.flatnonzero(row != nxt)
            if moved.size > 1:
                size = int(max(row.max(), nxt.max())) + 1
                forward = row[moved].astype(np.int64) * size + nxt[moved]
                backward = nxt[moved].astype(np.int64) * size + row[moved]
                common = np.intersect1d(forward, backward)
                if common.size:
                    a = moved[int(np.flatnonzero(forward == common[0])[0])]
                    b = moved[int(np.flatnonzero(backward == common[0])[0])]
                    return t, int(a), int(b), "swap"
    return None


def plan_paper(
    nbr: NDArray[np.int32],
    dist: NDArray[np.int32],
    starts: NDArray[np.int32],
    goals: NDArray[np.int32],
    time_limit: float,
) -> PaperOutcome:
    """Dijkstra per AGV, then the waiting strategy until no conflict is left or it deadlocks."""
    t0 = time.perf_counter()
    paths = shortest_walks(nbr, dist, starts.astype(np.int32), goals.astype(np.int32))
    n = starts.size
    # Waiting is bounded: no AGV can usefully wait longer than everyone else's journeys, and
    # the table of timed paths is kept below MAX_CELLS entries.
    horizon = int(min(paths.shape[0] * (max(n, 1) + 1), MAX_CELLS // max(n, 1)))
    waits: list[Wait] = []
    meetings: dict[tuple[int, int], int] = {}
    last_roles: dict[tuple[int, int], tuple[int, tuple[int, ...]]] = {}
    replans = np.zeros(n, dtype=np.int64)
    scan = 0
    while True:
        found = _first_conflict(paths, scan)
        if found is None:
            end = int(np.flatnonzero((paths != paths[-1]).any(axis=1)).max(initial=-1)) + 1
            return PaperOutcome(paths[: end + 1], True, False, waits, replans=int(replans.sum()))
        if time.perf_counter() - t0 > time_limit:
            return PaperOutcome(
                paths, False, False, waits, timed_out=True, replans=int(replans.sum())
            )
        t, a, b, kind = found
        area = (int(paths[t, a]),) if kind == "vertex" else (int(paths[t, a]), int(paths[t, b]))
        first, later = _who_goes_first(paths, a, b, t, area)
        arrival_later = _arrival(paths, later, t, area)
        leave_first = _leaving(paths, first, t, area)
        pair = (min(a, b), max(a, b))
        if last_roles.get(pair) != (first, area):  # same roles and area: a wait is extended
            meetings[pair] = meetings.get(pair, 0) + 1
        last_roles[pair] = (first, area)
        hopeless = leave_first is None or meetings[pair] > MAX_MEETINGS
        if hopeless and arrival_later > 0 and replans[later] < MAX_REPLANS:
            # Waiting cannot help: the first AGV rests in the collision area for good, or they
            # meet head-on. The paper recalculates shortest paths as the floor changes (the
            # AGVs are its dynamic obstacles), so the later AGV recalculates its path around
            # the parked AGVs and the first AGV's next zones.
            at = arrival_later - 1
            ahead = paths[at : at + REROUTE_LOOKAHEAD, first]
            rerouted = _reroute(nbr, paths, goals, later, at, ahead)
            if rerouted is not None:
                paths = rerouted
                replans[later] += 1
                meetings[pair] = 0
                scan = max(0, at)
                continue
        stuck = (
            leave_first is None  # the first AGV rests in the collision area, no way round
            or arrival_later == 0  # the later AGV starts inside it: no zone to wait in
            or meetings[pair] > MAX_MEETINGS  # waiting only moves their conflict along
            or paths.shape[0] + (leave_first or 0) > horizon
        )
        if stuck:
            return PaperOutcome(
                paths, False, True, waits, (first, later), area, replans=int(replans.sum())
            )
        assert leave_first is not None
        zone = int(paths[arrival_later - 1, later])
        delay = max(1, leave_first - arrival_later)
        paths = _insert_wait(paths, later, arrival_later - 1, delay)
        waits.append(Wait(later, first, zone, area, arrival_later - 1, arrival_later - 1 + delay))
        scan = max(0, arrival_later - 1)


def _who_goes_first(
    paths: NDArray[np.int32], a: int, b: int, t: int, area: tuple[int, ...]
) -> tuple[int, int]:
    """(first, later): the AGV that reaches the collision area first goes first. On a tie, one
    that will leave the area goes before one that rests there for good, then the lower id."""
    ta, tb = _arrival(paths, a, t, area), _arrival(paths, b, t, area)
    stays_a = _leaving(paths, a, t, area) is None
    stays_b = _leaving(paths, b, t, area) is None
    return (a, b) if (ta, stays_a, a) <= (tb, stays_b, b) else (b, a)


def _arrival(paths: NDArray[np.int32], agent: int, t: int, area: tuple[int, ...]) -> int:
    """The step at which the AGV entered the collision area for the stay that includes step t
    (both AGVs of a conflict are inside its area at step t)."""
    k = t
    while k > 0 and int(paths[k - 1, agent]) in area:
        k -= 1
    return k


def _leaving(paths: NDArray[np.int32], agent: int, t: int, area: tuple[int, ...]) -> int | None:
    """The first step after t at which the AGV is outside the collision area, or None."""
    outside = ~np.isin(paths[t + 1 :, agent], area)
    if not outside.any():
        return None
    return t + 1 + int(np.argmax(outside))


def _insert_wait(paths: NDArray[np.int32], agent: int, at: int, delay: int) -> NDArray[np.int32]:
    """The paths with ``agent`` holding its zone of step ``at`` for ``delay`` more steps."""
    out = np.concatenate([paths, np.repeat(paths[-1:], delay, axis=0)])
    out[at + 1 + delay :, agent] = paths[at + 1 :, agent]
    out[at + 1 : at + 1 + delay, agent] = paths[at, agent]
    return out


def _reroute(
    nbr: NDArray[np.int32],
    paths: NDArray[np.int32],
    goals: NDArray[np.int32],
    agent: int,
    at: int,
    avoid: NDArray[np.int32],
) -> NDArray[np.int32] | None:
    """The paths with ``agent``'s path from step ``at`` recalculated (Dijkstra on H) around
    every AGV parked on its goal by then and the zones ``avoid``; None when there is none."""
    parked = np.flatnonzero((paths[at:] == goals).all(axis=0))
    blocked = np.zeros(nbr.shape[0], dtype=np.bool_)
    blocked[paths[at, parked]] = True
    blocked[avoid] = True
    here, goal = int(paths[at, agent]), int(goals[agent])
    blocked[here] = False
    if blocked[goal]:
        return None
    dist = bfs_avoiding(nbr, goal, blocked)
    if dist[here] >= UNREACHABLE:
        return None
    walk = [here]
    while walk[-1] != goal:
        v = walk[-1]
        walk.append(next(int(u) for u in nbr[v] if u >= 0 and dist[u] == dist[v] - 1))
    length = at + len(walk)
    out = (
        paths
        if length <= paths.shape[0]
        else np.concatenate([paths, np.repeat(paths[-1:], length - paths.shape[0], axis=0)])
    )
    out = out.copy()
    out[at : at + len(walk), agent] = walk
    out[at + len(walk) :, agent] = goal
    return out
