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
    for i in range(front.size):
        parts = set(ends.chain(int(front[i])))
        if want[i] >= 0:
            parts.update(ends.chain(int(want[i])))
            asking[int(want[i])] = asking.get(int(want[i]), 0) + 1
        count[list(parts)] += 1
    return count, asking


def has_room(
    ends: DeadEnds, count: NDArray[np.int64], asking: dict[int, int], target: int,
    per_target: int = PER_TARGET,
) -> bool:  # fmt: skip
    """Whether one more AGV may be sent to ``target`` (given :func:`load`) without having to
    wait its turn: fewer than ``per_target`` ask for it, and every dead end it lies in has
    room."""
    if asking.get(target, 0) >= per_target:
        return False
    # a lane takes AGVs in order of depth (see admit): one more when it is not full of them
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
    for i in np.argsort(since, kind="stable").tolist():
        if out[i] == GO:
            continue
        goal = int(want[i])
        chain = ends.chain(goal)  # innermost first
        keys = {-1 - p for p in chain} | {goal}
        full = [p for p in chain if not _fits(ends, front, want, inside[p], p, i, goal)]
        if not full and heading.get(goal, 0) < per_target and not keys & closed:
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
        closed |= keys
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
    headed for. A lane (one way in and out, in order) takes it when everyone between it and
    its goal is ahead of it going its way and on past its goal: it then meets nobody
    head-on, and those deeper in wait behind it, which leaves first. Ahead means deeper in
    the lane, or nearer its mouth in another lane off the same mouth (where nobody passes);
    anyone else still outside on the way in counts as at the mouth, never as ahead. Any
    other dead end takes it while it holds fewer than its capacity."""
    if not ends.lane[p]:
        return i in there or len(there) < ends.capacity[p]
    mouth = ends.mouth[p]

    def place(j: int) -> tuple[int, bool]:  # position along the lane, and whether in order
        q = int(ends.part[front[j]])
        if q == p:
            return int(ends.depth[front[j]]), True
        if q >= 0 and ends.lane[q] and ends.mouth[q] == mouth:
            return -int(ends.depth[front[j]]), True
        return 0, False

    def aim(j: int) -> int:  # how deep it heads (-1: out of the lane)
        return int(ends.depth[want[j]]) if want[j] >= 0 and ends.part[want[j]] == p else -1

    start, end = place(i)[0], int(ends.depth[goal])
    for j in there:
        d, known = place(j)
        if j == i or not min(start, end) <= d <= max(start, end):
            continue
        inward = known and end > start and d > start and aim(j) > end
        outward = known and end < start and 0 < d < start and aim(j) < end
        if not (inward or outward):
            return False
    return True
