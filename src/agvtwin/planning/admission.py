"""Admission to dead ends and stations: which AGVs may head for their target now.

A dead end (an alcove, a one-lane aisle, a room behind a door: see
:func:`agvtwin.planning.topology.dead_ends`) turns round only so many AGVs at once; send more
in and the one coming out meets the ones going in head-on, with no place to pass. A station,
even in the open, serves one AGV at a time; send the whole fleet at it and the crowd round it
seals the way for the one that is done. So an AGV whose target lies in a dead end goes in only
while the dead end (and every dead end round it) holds fewer AGVs than its capacity, and at
most :data:`PER_TARGET` AGVs head for one target at once; the others wait where they do not
block anyone (the caller gives them a holding place) until their turn. Turns go first come,
first served, per dead end and per target, so that no AGV waits for ever while the ones
admitted get their work done.

Pure functions of positions and targets; the caller keeps who was admitted between calls.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from agvtwin.planning.topology import DeadEnds

PER_TARGET = 2
"""AGVs that may head for one target at once: the one at it and the next in line."""


def load(
    ends: DeadEnds, front: NDArray[np.int32], want: NDArray[np.int32]
) -> tuple[NDArray[np.int64], dict[int, int]]:
    """How many AGVs each dead end has, inside it or heading for a target in it (admitted or
    waiting their turn), and how many AGVs ask for each target: what a dispatcher looks at
    before it sends one more AGV there."""
    count = np.zeros(ends.count, dtype=np.int64)
    asking: dict[int, int] = {}
    part = ends.part
    for i in np.flatnonzero((part[front] >= 0) | (want >= 0)).tolist():  # the rest count nowhere
        w = int(want[i])
        inside = ends.chain(int(front[i]))
        if w >= 0:
            asking[w] = asking.get(w, 0) + 1
            if part[w] >= 0:
                inside = [*inside, *ends.chain(w)]
        if inside:
            count[list(set(inside))] += 1
    return count, asking


def has_room(
    ends: DeadEnds, count: NDArray[np.int64], asking: dict[int, int], target: int,
    per_target: int = PER_TARGET,
) -> bool:  # fmt: skip
    """Whether one more AGV may be sent to ``target`` (given :func:`load`) without having to
    wait its turn: fewer than ``per_target`` ask for it, and every dead end it lies in has
    room (a lane: at most its capacity, one, plus one following in)."""
    if asking.get(target, 0) >= per_target:
        return False
    # a lane takes AGVs in order of depth (see admit): one more than its capacity
    return all(count[p] < ends.capacity[p] + ends.lane[p] for p in ends.chain(target))


HOLD, GO, NEXT = 0, 1, 2
"""What :func:`admit` says of an AGV: wait its turn where it blocks nobody; head for its
target; wait by the mouth of the dead end, first in line (it goes in once the one inside is
out, without driving across the floor first)."""


def admit(
    ends: DeadEnds,
    front: NDArray[np.int32],
    want: NDArray[np.int32],
    admitted: NDArray[np.bool_],
    since: NDArray[np.float64],
    per_target: int = PER_TARGET,
) -> tuple[NDArray[np.int8], NDArray[np.int32]]:
    """Which AGVs may head for their target now, and which wait first in line for a dead end.

    Args:
        ends: the floor's dead ends, with their capacities.
        front: ``(N,)`` each AGV's vertex (where its plan has it now).
        want: ``(N,)`` the target each AGV asks to head for (-1: none; it needs no admission,
            e.g. an idle AGV going to park, which parks outside dead ends).
        admitted: ``(N,)`` who was admitted for this same target before (kept: admission is
            not taken back while the target stays the same).
        since: ``(N,)`` when each AGV began asking for its target: turns go in this order.
        per_target: at most this many AGVs head for one target at once.

    Returns:
        ``(N,)`` :data:`GO`, :data:`NEXT` or :data:`HOLD` for each AGV (an AGV with no target or
        already on it always goes; an AGV inside a dead end counts against its capacity
        whatever it heads for), and ``(N,)`` for each AGV that is :data:`NEXT`, the dead end
        it waits for (-1 otherwise).
    """
    n = front.size
    inside: list[set[int]] = [set() for _ in range(ends.count)]  # AGVs counted in each dead end
    for i in range(n):
        for p in ends.chain(int(front[i])):
            inside[p].add(i)
    heading: dict[int, int] = {}
    out = np.full(n, HOLD, dtype=np.int8)
    waits_for = np.full(n, -1, dtype=np.int32)
    for i in range(n):
        if want[i] < 0:
            out[i] = GO
        elif admitted[i] or want[i] == front[i]:
            out[i] = GO
            heading[int(want[i])] = heading.get(int(want[i]), 0) + 1
            for p in ends.chain(int(want[i])):
                inside[p].add(i)
    closed: set[int] = set()  # dead ends and targets an earlier AGV was refused: first come
    # AGVs already in the dead end of their target go first: they stand in it, and one that
    # waits for them to let it in must not keep them waiting in turn
    outside = np.ones(n, dtype=np.bool_)
    for i in np.flatnonzero(want >= 0).tolist():
        outside[i] = not set(ends.chain(int(front[i]))) & set(ends.chain(int(want[i])))
    for i in np.lexsort((since, outside)).tolist():
        if out[i] == GO:
            continue
        goal = int(want[i])
        chain = ends.chain(goal)  # innermost first
        keys = {-1 - p for p in chain} | {goal}
        full = [p for p in chain if not _fits(ends, front, want, inside[p], p, i, goal)]
        crowded = heading.get(goal, 0) >= per_target
        if not full and not crowded and not keys & closed:
            out[i] = GO
            heading[goal] = heading.get(goal, 0) + 1
            for p in chain:
                inside[p].add(i)
            continue
        if full and not keys & closed:  # first in line for the outermost full dead end
            p = full[-1]
            around = chain[chain.index(p) + 1 :]
            if all(_fits(ends, front, want, inside[q], q, i, goal) for q in around):
                out[i] = NEXT
                waits_for[i] = p
                for q in around:
                    inside[q].add(i)
        # later AGVs wait behind it for what it waits for, not for the dead ends round that
        closed |= {-1 - p for p in full} | ({goal} if crowded or full else set())
    return out, waits_for


def _fits(
    ends: DeadEnds,
    front: NDArray[np.int32],
    want: NDArray[np.int32],
    there: set[int],
    p: int,
    i: int,
    goal: int,
) -> bool:
    """Whether AGV i may head for ``goal`` in dead end p, which ``there`` AGVs are in or
    headed for. A lane (one way in and out, in order) takes it when no AGV's stretch (from
    where it is to where it heads in the lane) overlaps its own but one ahead of it, going its
    way, that goes on past its goal; and none behind it that would have to pass it. It then
    meets nobody head-on. Order is known inside the lane, and in another lane off the same
    mouth that both are in (where nobody passes); an AGV elsewhere outside counts as at the
    mouth, in no known order. Any other dead end takes it while it holds fewer AGVs than its
    capacity."""
    if not ends.lane[p]:
        return i in there or len(there) < ends.capacity[p]
    lane_of_i = _lane_off(ends, int(front[i]), int(ends.mouth[p]))

    def place(j: int) -> tuple[int, bool]:  # position along the lane, and whether in order
        v = int(front[j])
        if ends.part[v] == p:
            return int(ends.depth[v]), True
        if lane_of_i >= 0 and ends.part[v] == lane_of_i:
            return -int(ends.depth[v]), True
        return 0, False

    def aim(j: int) -> int:  # how deep it heads (0: out of the lane)
        return int(ends.depth[want[j]]) if want[j] >= 0 and ends.part[want[j]] == p else 0

    start, end = place(i)[0], int(ends.depth[goal])
    way = 1 if end > start else -1
    for j in there:
        if j == i:
            continue
        d, known = place(j)
        a = aim(j)
        if max(min(start, end), min(d, a), 1) > min(max(start, end), max(d, a)):
            continue  # their stretches do not meet inside the lane
        if not known or (a - d) * way <= 0:
            return False  # in no known order, standing in the way or coming towards it
        ahead = (d - start) * way > 0
        if ahead != ((a - end) * way > 0):
            return False  # ahead but stops before its goal, or behind and must pass it
    return True


def _lane_off(ends: DeadEnds, v: int, mouth: int) -> int:
    """The lane off ``mouth`` that vertex v lies in (-1: none)."""
    q = int(ends.part[v])
    return q if q >= 0 and ends.lane[q] and ends.mouth[q] == mouth else -1


def stay_put(
    ends: DeadEnds,
    front: NDArray[np.int32],
    want: NDArray[np.int32],
    going: NDArray[np.bool_],
    i: int,
) -> bool:
    """Whether AGV i, in a lane and refused a target there, should wait where it stands
    rather than leave the lane: when an AGV between it and the mouth is ``going`` in (that
    one stops short of it, as its turn was given; leaving, i would meet it head-on)."""
    p = int(ends.part[front[i]])
    if p < 0 or not ends.lane[p]:
        return False
    here = int(ends.depth[front[i]])
    for j in range(front.size):
        if j == i or not going[j] or want[j] < 0 or ends.part[want[j]] != p:
            continue
        d = int(ends.depth[front[j]]) if ends.part[front[j]] == p else 0
        if d < here and int(ends.depth[want[j]]) > d:
            return True
    return False
