"""The second control layer for vehicles that run their own first layer (VDA 5050's master
control): the :class:`~agvtwin.control.runtime.Control` runtime, fed by what the vehicles
report.

Each AGV's plan is a list of *steps*, what an order's nodes are: a zone to drive into, or a
station visit where it stands (``pick``, ``drop``, ``charge``). A planned step becomes part
of the AGV's *base* (it may drive it now; it cannot be taken back) when the AGV heads the
zone's queue; the steps after it are the *horizon* and change as the plan does. Zones are
released from what the vehicle reports: when its footprint (plus the tracking margin) has
left a zone behind it, the zone is the next AGV's.

:class:`MasterControl` is the vehicles' side of the runtime's interface
(:class:`~agvtwin.control.words.Vehicles`) for such a fleet; the adapter
(:mod:`agvtwin.adapters.vda5050.fleet`) turns steps into orders and reports into calls of
:meth:`MasterControl.heard`.
"""

from __future__ import annotations

import logging
import math
from collections import deque

import numpy as np
from numpy.typing import NDArray

from agvtwin.control.runtime import Control, ControlOptions
from agvtwin.control.words import Dwell, Mission, Step
from agvtwin.floor.domain import ZoneGeometry
from agvtwin.floor.graph import FloorGraph
from agvtwin.physical.model import AgvParams

log = logging.getLogger(__name__)

TRACKING = 0.02
"""Metres a vehicle may stray from its path: zones are released as if its footprint were this
much larger (as the simulated first layer does)."""


class MasterControl:
    """The second layer of a fleet that reports its own positions.

    Args:
        graph: the floor's zone graph.
        stations: zone ``(a, b)`` of each named station.
        starts: the zones the AGVs are taken to stand in until they report.
        missions: the missions.
        params: the AGVs' parameters (one type for the fleet; footprint and top speed).
        options: planner, seed, dwell, how far plans run ahead.
    """

    def __init__(
        self,
        graph: FloorGraph,
        stations: dict[str, tuple[int, int]],
        starts: list[tuple[int, int]],
        missions: list[Mission],
        params: AgvParams,
        options: ControlOptions = ControlOptions(),
    ) -> None:
        self.control = Control(graph, stations, starts, missions, params.max_speed, options)
        """The second layer's runtime (dispatch, plans, reservations, closures)."""
        self.control.attach(self)
        self.base_params = self.params = params
        self.lattice = self.control.lattice
        self.size = graph.geometry.zone_size
        self.cols = graph.shape[1]
        self.rows = graph.shape[0]
        self.geometry: ZoneGeometry = graph.geometry
        self.reach = params.footprint_radius + TRACKING
        starts_v = self.control.starts
        n = self.n = self.control.n
        self.zone = starts_v.astype(np.int64).copy()
        """The zone each AGV last reported standing in (vertex)."""
        self.base: list[deque[Step]] = [deque() for _ in range(n)]
        """Each AGV's steps released to it and not yet done, in order."""
        self.held: list[deque[int]] = [deque([int(v)]) for v in starts_v.tolist()]
        """The zones each AGV holds, from the one it is leaving to the last of its base."""
        self.next_index = np.ones(n, dtype=np.int64)  # the index of each AGV's next step
        self.visiting: list[tuple[Step, float] | None] = [None] * n  # a visit going on, since
        self.charge_wh = np.full(n, params.battery_wh)
        self.stop_charging: list[int] = []
        """AGVs to be told to stop charging (their visit is over)."""
        self.asked_closed = np.zeros(self.lattice.n_vertices, dtype=np.bool_)
        """The zones the twin closed (absent AGVs' zones are closed on top of them)."""
        self._absence_changed = False

    def close(self) -> None:
        """Stop the runtime's planning worker."""
        self.control.close()

    @property
    def t(self) -> float:
        """The second layer's clock."""
        return self.control.t

    @t.setter
    def t(self, t: float) -> None:
        self.control.t = t

    # the clock ------------------------------------------------------------------------------

    def step(self, t: float) -> None:
        """Dispatch, plan (when due) and release planned steps into the bases, at time ``t``."""
        c = self.control
        c.t = t
        if self._absence_changed:
            self._absence_changed = False
            c.close_zones(self.asked_closed | self._absent_zones())
        c.step(t)
        for i in range(self.n):
            self._commit(i)
            self._visit_over(i)

    def take_changed(self) -> list[int]:
        """The AGVs whose base or horizon changed since the last call."""
        dirty = self.control.dirty
        out = np.flatnonzero(dirty).tolist()
        dirty[:] = False
        return out

    # what an order holds ----------------------------------------------------------------------

    def horizon(self, i: int) -> list[Step]:
        """AGV i's planned steps after its base (numbered on from it; they may change)."""
        out, k = [], int(self.next_index[i])
        last = self.base[i][-1].vertex if self.base[i] else int(self.held[i][-1])
        for entry in self.control.route[i]:
            if isinstance(entry, Dwell):
                out.append(Step(k, last, entry))
            else:
                out.append(Step(k, entry))
                last = entry
            k += 1
        return out

    def _commit(self, i: int) -> None:
        """Move the planned steps AGV i may take now from its route into its base: zones it
        heads the queue of (one it still reaches into from an earlier visit only when no other
        AGV is queued there in between), and the visits after them."""
        c = self.control
        if c.absent[i]:
            return
        route, r = c.route[i], c.reservations
        last = self.base[i][-1].vertex if self.base[i] else int(self.held[i][-1])
        while route:
            entry = route[0]
            if isinstance(entry, Dwell):
                step = Step(int(self.next_index[i]), last, entry)
            elif r.holds(i, entry) and not c.blocked[entry]:
                held = self.held[i]
                if entry in held:  # it holds the zone from an earlier visit
                    behind = int(self.zone[i]) in held and (
                        held.index(entry) < held.index(int(self.zone[i]))
                    )
                    q = list(r.queue[entry])
                    if not behind or q.count(i) < 2 or any(j != i for j in q[: q.index(i, 1)]):
                        break  # its next place is its turn: when it has left, after others
                    r.withdraw(i, entry)  # the zone is its own already: one place is enough
                    held.remove(entry)
                step = Step(int(self.next_index[i]), entry)
                held.append(entry)
                last = entry
            else:
                break
            route.popleft()
            self.base[i].append(step)
            self.next_index[i] += 1
            c.dirty[i] = True

    # what the vehicles report -------------------------------------------------------------------

    def heard(self, i: int, x: float, y: float, done: int, charge_wh: float) -> str | None:
        """AGV i reports its position (grid frame, metres), that it has done its steps up to
        index ``done`` (the last node it traversed; visits: their action finished) and its
        charge. Zones its footprint has left are released.

        Returns:
            None, or why the report contradicts the AGV's order (it is then not used): the
            AGV stands outside every zone it holds, or reports a step it was never given.
        """
        c = self.control
        self.charge_wh[i] = charge_wh
        base = self.base[i]
        if done >= int(self.next_index[i]):
            return f"reports step {done} done, but its order holds {int(self.next_index[i]) - 1}"
        zone = self._vertex_at(x, y)
        if zone is None or zone not in self.held[i]:
            if zone is None:
                return "reports standing off the floor"
            return f"reports standing in zone {c.zone_of(zone)}, which it does not hold"
        while base and base[0].index <= done:
            step = base.popleft()
            if step.dwell is None:
                c.pending[i] -= 1
                self.zone[i] = step.vertex
            else:
                self._visited(i, step)
        self.zone[i] = zone
        held = self.held[i]
        behind = list(held)[: held.index(zone)]  # the zones after it are ahead
        for v in behind:
            if not self._touches(x, y, v):
                held.remove(v)
                c.left(i, v)
        return None

    def _visited(self, i: int, step: Step) -> None:
        """AGV i has done a visit's action (a charge has only begun)."""
        d = step.dwell
        assert d is not None
        if d.charge:
            self.visiting[i] = (step, self.t)
            self.control.charging_began(i)
        elif d.delivery:
            self.control.delivered(i, d.mission)

    def _visit_over(self, i: int) -> None:
        """A charge ends when the battery reaches its target or the time is up."""
        visit = self.visiting[i]
        if visit is None:
            return
        _, since = visit
        c = self.control
        if self.charge_wh[i] >= c.charge_to[i] or self.t - since >= c.charge_for[i]:
            self.visiting[i] = None
            self.stop_charging.append(i)
            c.charged(i)

    def lost(self, i: int) -> None:
        """AGV i can no longer be reached: it keeps the zones it holds (it may still drive
        its base), its planned steps go, and a mission it has not picked up yet goes back to
        the line."""
        c = self.control
        if c.absent[i]:
            return
        c.absent[i] = True
        self._absence_changed = True
        c.drop_route(i, 0)
        c.front[i] = self.base[i][-1].vertex if self.base[i] else int(self.held[i][-1])
        c.give_back(i)
        c.dirty[i] = True

    def rejoin(self, i: int, x: float, y: float, keep_order: bool) -> str | None:
        """AGV i is heard again at ``(x, y)``. With ``keep_order`` (it still runs the order
        it had) it goes on; else it starts afresh where it stands: it keeps the zones its
        footprint reaches into, its base is void, and its next order begins in its zone.

        Returns:
            None, or why it cannot go on: it stands off the floor, or in a zone that is
            another AGV's (it stays unplanned until moved; see :meth:`rejoin` again).
        """
        c = self.control
        zone = self._vertex_at(x, y)
        if zone is None:
            return "it reports a position off the floor"
        r = c.reservations
        touched = self._touched(x, y)
        others = [v for v in touched if not r.queued(i, v) and r.head[v] >= 0]
        if keep_order and zone in self.held[i]:
            c.absent[i] = False
            self._absence_changed = True
            c.dirty[i] = True
            return None
        if others:
            return f"it stands in zone {c.zone_of(others[0])}, which another AGV holds"
        for v in list(self.held[i]):  # let go of everything but where it stands
            if v not in touched:
                if r.holds(i, v):
                    c.left(i, v)
                else:
                    c.unqueue(i, v, first=True)
        for step in self.base[i]:
            if step.dwell is not None:
                c.undo_visit(i, step.dwell)
            else:
                c.pending[i] -= 1
        self.base[i].clear()
        for v in touched:
            if not r.queued(i, v):
                r.plan(i, v)
        self.held[i] = deque([*touched[1:], zone])  # the zone it stands in last: none ahead
        # AGVs planned into these zones after it were planned while it was thought elsewhere:
        # cut them before (else two plans cross here), and those queued behind them too
        cut = []
        for v in touched:
            only = np.zeros(self.lattice.n_vertices, dtype=np.bool_)
            only[v] = True
            cut += [j for j in r.after(i, v) if c.cut(j, only)]
        c.cascade(cut)
        self.zone[i] = zone
        c.front[i] = zone
        self.next_index[i] = 1
        self.visiting[i] = None
        c.absent[i] = False
        self._absence_changed = True
        c.dirty[i] = True
        return None

    # a master started again (agvtwin.adapters.vda5050.restart) --------------------------------

    def hold_zones(self, i: int, zones: list[int]) -> list[int]:
        """Absent AGV i holds ``zones`` too (a restarted master: the zones an earlier master
        released to it, which it may still drive into), closed to the others until it is
        heard; :meth:`rejoin` lets go of those it then does not stand in.

        Returns:
            the zones of those that another AGV holds or is queued for (not held).
        """
        c = self.control
        assert c.absent[i], "only an absent AGV is given zones to hold"
        r, taken = c.reservations, []
        for v in zones:
            if v in self.held[i]:
                continue
            if r.queue[v]:
                taken.append(v)
                continue
            r.plan(i, v)
            self.held[i].append(v)
            self._absence_changed = True
        return taken

    def seen_at(self, i: int, x: float, y: float) -> None:
        """Absent AGV i reports standing at ``(x, y)`` (grid frame) in a zone it holds: its
        way is shown from there (it drives an earlier master's base)."""
        v = self._vertex_at(x, y)
        if v is not None and v in self.held[i]:
            self.zone[i] = v

    # closed zones --------------------------------------------------------------------------------

    def close_zones(self, closed: NDArray[np.bool_]) -> list[int]:
        """Close the zones the twin asks for, and every zone an absent AGV holds: the others
        are planned round it, not queued behind it, until it is heard again."""
        self.asked_closed = np.asarray(closed, dtype=np.bool_).copy()
        self._absence_changed = False
        return self.control.close_zones(self.asked_closed | self._absent_zones())

    def _absent_zones(self) -> NDArray[np.bool_]:
        out = np.zeros(self.lattice.n_vertices, dtype=np.bool_)
        for i in np.flatnonzero(self.control.absent).tolist():
            out[list(self.held[i])] = True
        return out

    # what the runtime asks of the vehicles (control.words.Vehicles) ------------------------------

    def holds(self, i: int, v: int) -> bool:
        """Whether zone v is AGV i's to enter now (it hears of it with its next order)."""
        return self.control.reservations.holds(i, v)

    def taken(self, i: int) -> list[int]:
        """The zone AGV i stands in, then its base."""
        way = [int(self.zone[i])]
        for s in self.base[i]:
            if s.vertex != way[-1]:
                way.append(s.vertex)
        return way

    def cut(self, i: int, closed: NDArray[np.bool_]) -> int | None:
        """Cut AGV i's planned steps before the first closed zone on them; its base cannot be
        taken back (VDA 5050 has no way short of cancelling the order): the vehicle's own
        safety keeps it off an obstacle there."""
        c = self.control
        if c.absent[i]:
            return None  # nothing planned; what it holds is closed because it holds it
        route = c.route[i]
        k = next((k for k, e in enumerate(route) if isinstance(e, int) and closed[e]), None)
        if k is None:
            if any(closed[s.vertex] for s in self.base[i]):
                log.info("AGV %d: a closed zone lies in its released base", i)
            return None
        c.drop_route(i, k)
        c.dirty[i] = True
        ints = [e for e in route if isinstance(e, int)]
        if ints:
            return ints[-1]
        return self.base[i][-1].vertex if self.base[i] else int(self.held[i][-1])

    # geometry -----------------------------------------------------------------------------------

    def centre(self, v: int) -> tuple[float, float]:
        """Grid-frame centre of zone vertex v."""
        a, b = divmod(int(self.lattice.zone_of_vertex[v]), self.cols)
        return (b + 0.5) * self.size, -(a + 0.5) * self.size

    def grid(self, x: float, y: float) -> tuple[float, float]:
        """Grid-frame metres of a map point."""
        gx, gy = self.geometry.corner.invert(x, y)
        return float(gx), float(gy)

    def _vertex_at(self, x: float, y: float) -> int | None:
        a, b = math.floor(-y / self.size), math.floor(x / self.size)
        if not (0 <= a < self.rows and 0 <= b < self.cols):
            return None
        v = int(self.lattice.vertex_of_zone[a * self.cols + b])
        return v if v >= 0 else None

    def _touches(self, x: float, y: float, v: int) -> bool:
        """Whether a footprint at ``(x, y)`` reaches into zone v."""
        a, b = divmod(int(self.lattice.zone_of_vertex[v]), self.cols)
        s = self.size
        dx = max(b * s - x, 0.0, x - (b + 1) * s)
        dy = max(-(a + 1) * s - y, 0.0, y + a * s)
        return math.hypot(dx, dy) < self.reach

    def _touched(self, x: float, y: float) -> list[int]:
        """The zones a footprint at ``(x, y)`` reaches into (its own first)."""
        here = self._vertex_at(x, y)
        out = [] if here is None else [here]
        a, b = math.floor(-y / self.size), math.floor(x / self.size)
        for da in (-1, 0, 1):
            for db in (-1, 0, 1):
                aa, bb = a + da, b + db
                if 0 <= aa < self.rows and 0 <= bb < self.cols:
                    v = int(self.lattice.vertex_of_zone[aa * self.cols + bb])
                    if v >= 0 and v != here and self._touches(x, y, v):
                        out.append(v)
        return out
