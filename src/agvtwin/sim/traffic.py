"""Traffic rules of the simulated fleet at the level of zones (pure functions).

What the planner's step may not do on real AGVs (:func:`break_cycles`), and where idle AGVs
may wait without blocking anyone (:func:`parking_zones`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from agvtwin.planning.lattice import Lattice
from agvtwin.planning.topology import dead_ends


def parking_zones(lattice: Lattice, stations: list[int]) -> NDArray[np.bool_]:
    """Where idle AGVs may park.

    Only in the open: zones whose four neighbours are all free, where others can pass on
    every side, outside every dead end (:func:`agvtwin.planning.topology.dead_ends`), never on
    a station. Floors without such zones fall back on zones with three neighbours, then on
    any zone outside dead ends, then on any zone. (Parking in an aisle or a pocket by a
    station seals it: on the AWS warehouse, AGVs parked by a wall blocked the way to a bay
    within the hour.)
    """
    degree = (lattice.nbr >= 0).sum(axis=1)
    main = dead_ends(lattice.nbr).part < 0
    ok = np.zeros(lattice.n_vertices, dtype=np.bool_)
    for least, anywhere in ((4, False), (3, False), (0, False), (0, True)):
        ok = (degree >= least) & (main | anywhere)
        ok[stations] = False
        if ok.any():
            break
    return ok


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
