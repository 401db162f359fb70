"""Traffic rules of the simulated fleet at the level of zones (pure functions).

What the planner's step may not do on real AGVs (:func:`break_cycles`), and where idle AGVs
may wait without blocking anyone (:func:`parking_zones`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from agvtwin.planning.lattice import UNREACHABLE, Lattice
from agvtwin.planning.topology import DeadEnds, dead_ends


def parking_zones(
    lattice: Lattice,
    stations: list[int],
    ends: DeadEnds | None = None,
    aside: NDArray[np.bool_] | None = None,
) -> NDArray[np.bool_]:
    """Where idle AGVs, and AGVs waiting their turn, may stand.

    Only in the open: zones whose four neighbours are all free and that traffic passes round
    in a step or two (:func:`passable_round`), outside every dead end
    (:func:`agvtwin.planning.topology.dead_ends`), never on a station, nor on or beside the
    mouth of a dead end. Floors without such zones fall back on the same with three
    neighbours, then on any zone outside dead ends and off their mouths (passable round or
    not), then on any zone but a station. (Parking in an aisle or a pocket by a
    station seals it: on the AWS warehouse, AGVs parked by a wall blocked the way to a bay
    within the hour, and an AGV waiting on the one zone that joins two aisles cut the floor in
    two.)

    ``ends`` and ``aside`` (:func:`passable_round`) are computed when not given (a caller that
    has them saves the work: both walk the whole graph).
    """
    nbr = lattice.nbr
    degree = (nbr >= 0).sum(axis=1)
    ends = dead_ends(nbr) if ends is None else ends
    main = ends.part < 0
    mouths = np.zeros(lattice.n_vertices, dtype=np.bool_)
    mouths[ends.mouth] = True
    beside = nbr[ends.mouth].ravel()
    mouths[beside[beside >= 0]] = True
    round_ = passable_round(nbr) if aside is None else aside
    ok = np.zeros(lattice.n_vertices, dtype=np.bool_)
    tiers = ((4, True, False), (3, True, False), (0, False, False), (0, False, True))
    for least, passable, anywhere in tiers:
        ok = (degree >= least) & (main & ~mouths | anywhere) & (round_ | (not passable))
        ok[stations] = False
        if ok.any():
            break
    return ok


def passable_round(nbr: NDArray[np.int32], detour: int = 2) -> NDArray[np.bool_]:
    """Zones that an AGV standing in them lengthens nobody's way through by more than
    ``detour`` steps: every two of the zone's neighbours are joined by a way of at most
    ``2 + detour`` steps that avoids it (in an open area, round the corner of the square).
    A zone on a passage, where the way round is long or none, is not passable round."""
    v_count = nbr.shape[0]
    out = np.zeros(v_count, dtype=np.bool_)
    reach = 2 + detour
    for v in range(v_count):
        near = [int(u) for u in nbr[v] if u >= 0]
        if len(near) < 2:
            continue
        ok = True
        for a in near[:-1]:
            dist = {a: 0}
            frontier = [a]
            for step in range(1, reach + 1):
                nxt = []
                for w in frontier:
                    for u in nbr[w].tolist():
                        if u >= 0 and u != v and u not in dist:
                            dist[u] = step
                            nxt.append(u)
                frontier = nxt
            if any(b not in dist for b in near):
                ok = False
                break
        out[v] = ok
    return out


def traffic_flow(
    nbr: NDArray[np.int32], rows: dict[int, NDArray[np.int32]], trips: dict[tuple[int, int], int]
) -> NDArray[np.float64]:
    """How much of the fleet's traffic crosses each zone: every trip (origin, destination)
    walked along a shortest way, ``rows[d]`` being the distances to destination d, each zone
    on the way counted as often as the trip is made. Idle AGVs are best parked where this is
    low, out of the ways the work takes."""
    flow = np.zeros(nbr.shape[0])
    for (a, b), count in trips.items():
        row, v = rows[b], a
        while 0 < row[v] < UNREACHABLE:
            flow[v] += count
            v = next(int(u) for u in nbr[v] if u >= 0 and row[u] == row[v] - 1)
        flow[v] += count
    return flow


def break_cycles(front: NDArray[np.int32], nxt: NDArray[np.int32]) -> NDArray[np.int32]:
    """``nxt`` with every AGV that moves into a zone whose AGV does not leave it set to wait,
    and every cycle of AGVs moving into each other's zones set to wait: zone by zone
    execution can follow an AGV into the zone it leaves, but a cycle would wait for ever."""
    nxt = nxt.copy()
    occupant = {int(v): i for i, v in enumerate(front.tolist())}
    n = front.size
    changed = True
    while changed:
        changed = False
        state = np.zeros(n, dtype=np.int8)  # 0 unseen, 1 on this walk, 2 done
        for start in range(n):
            walk: list[int] = []
            i = start
            while state[i] == 0 and nxt[i] != front[i]:
                state[i] = 1
                walk.append(i)
                j = occupant.get(int(nxt[i]))
                if j is None:
                    break  # into a free zone
                if nxt[j] == front[j]:  # into a zone whose AGV stays: wait
                    nxt[i] = front[i]
                    changed = True
                    break
                if state[j] == 1:
                    for k in walk[walk.index(j) :]:
                        nxt[k] = front[k]
                    changed = True
                    break
                i = j
            for k in walk:
                state[k] = 2
    return nxt
