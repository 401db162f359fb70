"""Zone reservations: how discrete plans and continuous motion stay consistent.

Every zone keeps the queue of AGVs the plan sends into it, in the order it sends them; an AGV
may enter a zone only at the head of its queue, i.e. once every AGV planned there before it
has left it with its whole footprint. The second control layer queues AGVs as it plans their
moves (and withdraws them when it cuts a route); the first layer releases a zone when the
AGV's footprint has left it. This is the one interface between the two layers' bookkeeping:
in VDA 5050 terms, the head of a queue is a node released to that AGV's order.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray


class Reservations:
    """The zone queues of a floor of ``n_vertices`` zones.

    Attributes:
        queue: per zone, the AGVs the plan sends there, in order (an AGV may appear twice).
        head: per zone, the AGV at the head of its queue, -1 for none (``queue[v][0]``).
        since: per zone, the time its head last changed (by ``clock``): a grant travels to
            the vehicle from then on (see :mod:`agvtwin.sim.link`).
        granted: (AGV, zone) of every zone given to an AGV since the list was last emptied.
    """

    def __init__(self, n_vertices: int, clock: Callable[[], float] = lambda: 0.0) -> None:
        self.queue: list[deque[int]] = [deque() for _ in range(n_vertices)]
        self.head: NDArray[np.int64] = np.full(n_vertices, -1, dtype=np.int64)
        self.since: NDArray[np.float64] = np.full(n_vertices, -np.inf)
        self.granted: list[tuple[int, int]] = []
        self._clock = clock

    def _head(self, v: int, i: int) -> None:
        self.head[v] = i
        self.since[v] = self._clock()
        if i >= 0:
            self.granted.append((i, v))

    def seed(self, i: int, v: int) -> None:
        """AGV i stands in zone v from the start (it knows: no grant travels)."""
        assert self.head[v] < 0, "two AGVs start in one zone"
        self.queue[v].append(i)
        self.head[v] = i

    def plan(self, i: int, v: int) -> None:
        """The plan sends AGV i into zone v after those queued there already."""
        self.queue[v].append(i)
        if self.head[v] < 0:
            self._head(v, i)

    def holds(self, i: int, v: int) -> bool:
        """Whether zone v is AGV i's to enter now."""
        return bool(self.head[v] == i)

    def release(self, i: int, v: int) -> int:
        """AGV i, at the head of zone v's queue, has left it: the next AGV's turn (returned,
        -1 for none)."""
        q = self.queue[v]
        assert q and q[0] == i, "a zone was released by an AGV that did not hold it"
        q.popleft()
        self._head(v, q[0] if q else -1)
        return int(self.head[v])

    def withdraw(self, i: int, v: int, first: bool = False) -> int:
        """Take AGV i's last (or ``first``) place in zone v's queue; returns the AGV that heads
        the queue now if that changed, else -1."""
        q = self.queue[v]
        places = range(len(q)) if first else range(len(q) - 1, -1, -1)
        for k in places:
            if q[k] == i:
                del q[k]
                break
        head = q[0] if q else -1
        if head == self.head[v]:
            return -1
        self._head(v, head)
        return head

    def queued(self, i: int, v: int) -> bool:
        """Whether AGV i has a place in zone v's queue."""
        return i in self.queue[v]

    def after(self, i: int, v: int) -> list[int]:
        """The AGVs queued in zone v after AGV i's first place there (each once, in order)."""
        q = list(self.queue[v])
        if i not in q:
            return []
        return list(dict.fromkeys(j for j in q[q.index(i) + 1 :] if j != i))
