"""Where idle and waiting AGVs stand: parking zones, holding places, the place first in line
for a dead end. Pure choices over the floor's arrays; the runtime keeps who claimed what.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from agvtwin.planning.lattice import UNREACHABLE, bfs_distances

STAGING_DETOUR = 3
"""Steps further from a dead end's mouth an AGV first in line rather waits, to wait off a
passage (where it would stand in the way of the one coming out)."""


def _spaced(
    free: NDArray[np.bool_], taken: NDArray[np.int64], nbr: NDArray[np.int32]
) -> NDArray[np.bool_]:
    """``free`` without the zones beside a taken one."""
    spaced = free.copy()
    if taken.size:
        beside = nbr[taken].ravel()
        spaced[beside[beside >= 0]] = False
    return spaced


def parking_spot(
    nbr: NDArray[np.int32],
    can_park: NDArray[np.bool_],
    claimed: set[int],
    here: int,
    in_the_way: NDArray[np.int64],
) -> int:
    """The parking zone an idle AGV at ``here`` drives to: the nearest free one (zones on the
    busy ways counting ``in_the_way`` steps further) with no other AGV parked beside it, or
    beside one when every such zone is taken; -1 when none is free or reachable.

    Args:
        nbr: the neighbours of each zone on the floor planned on.
        can_park: zones AGVs may park in and that are open.
        claimed: zones other AGVs park or wait in.
        here: where the AGV's plan stands.
        in_the_way: steps each zone counts as further away for the traffic it is in.
    """
    free = can_park.copy()
    taken = np.array(sorted(claimed), dtype=np.int64)
    free[taken] = False
    spaced = _spaced(free, taken, nbr)
    choice = spaced if spaced.any() else free
    if not choice.any():
        return -1
    dist = bfs_distances(nbr, here).astype(np.int64) + in_the_way
    dist = np.where(choice, dist, UNREACHABLE)
    spot = int(np.argmin(dist))
    return spot if dist[spot] < UNREACHABLE else -1


def holding_place(
    nbr: NDArray[np.int32],
    can_park: NDArray[np.bool_],
    in_the_open: NDArray[np.bool_],
    claimed: set[int],
    others: NDArray[np.int32],
    here: int,
    to_target: NDArray[np.int64],
) -> int:
    """Where an AGV at ``here`` waits its turn for a target: the free parking zone (in
    ``can_park``) that lengthens its way there (``to_target``: distances to it) least, with no
    other AGV parked or waiting beside it where one is left (its own zone when it stands on
    one). When every parking zone is taken, any free zone of ``in_the_open`` not where the
    ``others`` plan to stand; ``here`` only when there is none."""
    taken = np.array(sorted(claimed), dtype=np.int64)
    free = can_park.copy()
    free[taken] = False
    spaced = _spaced(free, taken, nbr)
    detour = bfs_distances(nbr, here).astype(np.int64)
    detour += to_target
    anywhere = in_the_open.copy()
    anywhere[taken] = False
    anywhere[others] = False
    for choice in (spaced, free, anywhere):
        if choice[here]:
            return here
        cost = np.where(choice, detour, UNREACHABLE)
        spot = int(np.argmin(cost))
        if cost[spot] < UNREACHABLE:
            return spot
    return here


def staging_place(
    nbr: NDArray[np.int32],
    free: NDArray[np.bool_],
    aside: NDArray[np.bool_],
    to_mouth: NDArray[np.int64],
    here: int,
) -> int:
    """Where an AGV at ``here`` waits first in line for a dead end: the zone of ``free`` nearest
    the mouth (``to_mouth``: distances to it), beside the way in but not on it (``aside``:
    where a waiting AGV blocks no passage), so that it goes in as soon as the one inside is
    out; -1 when no such zone is reachable."""
    from_here = bfs_distances(nbr, here).astype(np.int64)
    steps = to_mouth + np.where(aside, 0, STAGING_DETOUR)  # off the passages first
    ok = free & (to_mouth < UNREACHABLE) & (from_here < UNREACHABLE)
    if not ok.any():
        return -1
    order = np.lexsort((from_here, np.where(ok, steps, UNREACHABLE)))  # nearest the mouth first
    return int(order[0])
