"""The second control layer alone, for vehicles that run their own first layer (VDA 5050's
master control).

:class:`MasterControl` is the engine's second layer (:mod:`~agvtwin.sim.second_layer`: dispatch,
the lifelong planner, parking, charging errands, zone reservations, closures) without the
engine's first layer and physics: the vehicles drive themselves and report where they are.
Each AGV's plan is a list of *steps*, what an order's nodes are: a zone to drive into, or a
station visit where it stands (``pick``, ``drop``, ``charge``). A planned step becomes part
of the AGV's *base* (it may drive it now; it cannot be taken back) when the AGV heads the
zone's queue; the steps after it are the *horizon* and change as the plan does. Zones are
released from what the vehicle reports: when its footprint (plus the tracking margin) has
left a zone behind it, the zone is the next AGV's.

This is the ``[second]`` cut of the hybrid configuration (:mod:`agvtwin.sim.link`) with a
real network at it; the adapter (:mod:`agvtwin.adapters.vda5050.fleet`) turns steps into
orders and reports into calls of :meth:`MasterControl.heard`.
"""

from __future__ import annotations

import logging
import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from agvtwin.floor.domain import ZoneGeometry
from agvtwin.planning.lattice import lattice_of
from agvtwin.sim.closures import Closures
from agvtwin.sim.link import Link
from agvtwin.sim.second_layer import SecondLayer
from agvtwin.sim.state import TRACKING, Dwell, Metrics, Notice, Setup, SimOptions

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Step:
    """One node of an AGV's order: drive into zone ``vertex``, or (``dwell`` given) stand
    there for a station visit. ``index`` counts the AGV's steps since its order began (node
    ``index`` has sequence id ``2 * index``)."""

    index: int
    vertex: int
    dwell: Dwell | None = None

    @property
    def action(self) -> str | None:
        """The visit's action: ``pick``, ``drop``, ``charge`` (None: a zone entry)."""
        if self.dwell is None:
            return None
        if self.dwell.charge:
            return "charge"
        return "drop" if self.dwell.delivery else "pick"


class MasterControl(SecondLayer, Closures):
    """The second layer of a fleet that reports its own positions.

    Args:
        setup: the floor, stations, missions and the AGVs' parameters; ``starts`` are where
            the AGVs are taken to stand until they report.
        options: planner, seed, dwell, how far plans run ahead.
    """

    def __init__(self, setup: Setup, options: SimOptions = SimOptions()) -> None:
        self.setup, self.options, self.params = setup, options, setup.params
        graph = setup.graph
        self.lattice = lattice_of(graph)
        self.size = graph.geometry.zone_size
        self.cols = graph.shape[1]
        self.geometry: ZoneGeometry = graph.geometry
        self.reach = self.params.footprint_radius + TRACKING
        self.link = Link(options.link, options.start)  # counts orders; no simulated network
        self.metrics = Metrics()
        starts = self._start_second_layer(setup, options)
        n = self.n
        self.zone = starts.astype(np.int64).copy()
        """The zone each AGV last reported standing in (vertex)."""
        self.dirty = np.ones(n, dtype=np.bool_)
        """AGVs whose order changed since :meth:`take_changed`."""
        self.aim = np.full(n, -1, dtype=np.int64)
        self.best = np.zeros(n, dtype=np.int64)
        self.nearer_at = np.full(n, options.start)
        self.base: list[deque[Step]] = [deque() for _ in range(n)]
        """Each AGV's steps released to it and not yet done, in order."""
        self.held: list[deque[int]] = [deque([int(v)]) for v in starts.tolist()]
        """The zones each AGV holds, from the one it is leaving to the last of its base."""
        self.next_index = np.ones(n, dtype=np.int64)  # the index of each AGV's next step
        self.visiting: list[tuple[Step, float] | None] = [None] * n  # a visit going on, since
        self.charge_wh = np.full(n, self.params.battery_wh)
        self.stop_charging: list[int] = []
        """AGVs to be told to stop charging (their visit is over)."""
        # what the engine's closures and ways read of a first layer that is not here
        self.exit = np.full(n, -1, dtype=np.int64)
        self.cut_at = np.full(n, -1, dtype=np.int64)
        self.todo = [deque() for _ in range(n)]
        self.asked_closed = np.zeros(self.lattice.n_vertices, dtype=np.bool_)
        """The zones the twin closed (absent AGVs' zones are closed on top of them)."""
        self._absence_changed = False
        self._ways: dict[int, tuple[tuple[object, ...], list[int]]] = {}

    # the clock ------------------------------------------------------------------------------

    def step(self, t: float) -> None:
        """Dispatch, plan (when due) and release planned steps into the bases, at time ``t``."""
        self.t = t
        if self._absence_changed:
            self._absence_changed = False
            super().close_zones(self.asked_closed | self._absent_zones())
        self._dispatch()
        if self._plan_due():
            self._plan()
        for i in range(self.n):
            self._commit(i)
            self._visit_over(i)

    def take_changed(self) -> list[int]:
        """The AGVs whose base or horizon changed since the last call."""
        out = np.flatnonzero(self.dirty).tolist()
        self.dirty[:] = False
        return out

    # what an order holds ----------------------------------------------------------------------

    def horizon(self, i: int) -> list[Step]:
        """AGV i's planned steps after its base (numbered on from it; they may change)."""
        out, k = [], int(self.next_index[i])
        last = self.base[i][-1].vertex if self.base[i] else int(self.held[i][-1])
        for entry in self.route[i]:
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
        if self.absent[i]:
            return
        route, r = self.route[i], self.reservations
        last = self.base[i][-1].vertex if self.base[i] else int(self.held[i][-1])
        while route:
            entry = route[0]
            if isinstance(entry, Dwell):
                step = Step(int(self.next_index[i]), last, entry)
            elif r.holds(i, entry) and not self.blocked[entry]:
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
            self.dirty[i] = True

    # what the vehicles report -------------------------------------------------------------------

    def heard(self, i: int, x: float, y: float, done: int, charge_wh: float) -> str | None:
        """AGV i reports its position (grid frame, metres), that it has done its steps up to
        index ``done`` (the last node it traversed; visits: their action finished) and its
        charge. Zones its footprint has left are released.

        Returns:
            None, or why the report contradicts the AGV's order (it is then not used): the
            AGV stands outside every zone it holds, or reports a step it was never given.
        """
        self.charge_wh[i] = charge_wh
        base = self.base[i]
        if done >= int(self.next_index[i]):
            return f"reports step {done} done, but its order holds {int(self.next_index[i]) - 1}"
        zone = self._vertex_at(x, y)
        if zone is None or zone not in self.held[i]:
            if zone is None:
                return "reports standing off the floor"
            return f"reports standing in zone {self._zone_of(zone)}, which it does not hold"
        while base and base[0].index <= done:
            step = base.popleft()
            if step.dwell is None:
                self.pending[i] -= 1
                self.zone[i] = step.vertex
            else:
                self._visited(i, step)
        self.zone[i] = zone
        held = self.held[i]
        behind = list(held)[: held.index(zone)]  # the zones after it are ahead
        for v in behind:
            if not self._touches(x, y, v):
                held.remove(v)
                self._pass_on(self.reservations.release(i, v))
        return None

    def _visited(self, i: int, step: Step) -> None:
        """AGV i has done a visit's action (a charge has only begun)."""
        d = step.dwell
        assert d is not None
        if d.charge:
            self.visiting[i] = (step, self.t)
            self.charging[i] = True
            self.notices.append(Notice(self.t, i, "charging", self.errand_name[i]))
        elif d.delivery:
            self.notices.append(Notice(self.t, i, "delivered", d.mission))

    def _visit_over(self, i: int) -> None:
        """A charge ends when the battery reaches its target or the time is up."""
        visit = self.visiting[i]
        if visit is None:
            return
        _, since = visit
        if self.charge_wh[i] >= self.charge_to[i] or self.t - since >= self.charge_for[i]:
            self.visiting[i] = None
            self.charging[i] = False
            self.errand[i] = -1
            self.errand_planned[i] = False
            self.errand_name[i] = None
            self.stop_charging.append(i)
            self.notices.append(Notice(self.t, i, "charged"))

    def lost(self, i: int) -> None:
        """AGV i can no longer be reached: it keeps the zones it holds (it may still drive
        its base), its planned steps go, and a mission it has not picked up yet goes back to
        the line."""
        if self.absent[i]:
            return
        self.absent[i] = True
        self._absence_changed = True
        self._drop_route(i, 0)
        self.front[i] = self.base[i][-1].vertex if self.base[i] else int(self.held[i][-1])
        m = self.mission[i]
        if m is not None and self.phase[i] == 0:  # not picked up, nor planned to be
            self.mission[i] = None
            self.working[i] = False
            self.waiting.appendleft(m)
            self.notices.append(Notice(self.t, i, "withdrawn", m.id))
        self.dirty[i] = True

    def rejoin(self, i: int, x: float, y: float, keep_order: bool) -> str | None:
        """AGV i is heard again at ``(x, y)``. With ``keep_order`` (it still runs the order
        it had) it goes on; else it starts afresh where it stands: it keeps the zones its
        footprint reaches into, its base is void, and its next order begins in its zone.

        Returns:
            None, or why it cannot go on: it stands off the floor, or in a zone that is
            another AGV's (it stays unplanned until moved; see :meth:`rejoin` again).
        """
        zone = self._vertex_at(x, y)
        if zone is None:
            return "it reports a position off the floor"
        touched = self._touched(x, y)
        others = [v for v in touched if not self.reservations.queued(i, v)
                  and self.reservations.head[v] >= 0]  # fmt: skip
        if keep_order and zone in self.held[i]:
            self.absent[i] = False
            self._absence_changed = True
            self.dirty[i] = True
            return None
        if others:
            return f"it stands in zone {self._zone_of(others[0])}, which another AGV holds"
        r = self.reservations
        for v in list(self.held[i]):  # let go of everything but where it stands
            if v not in touched:
                self._pass_on(r.release(i, v) if r.holds(i, v) else r.withdraw(i, v, first=True))
        for step in self.base[i]:
            if step.dwell is not None:
                self._undo_visit(i, step.dwell)
            else:
                self.pending[i] -= 1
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
            cut += [j for j in r.after(i, v) if self._cut(j, only)]
        self._cascade(cut)
        self.zone[i] = zone
        self.front[i] = zone
        self.next_index[i] = 1
        self.visiting[i] = None
        self.absent[i] = False
        self._absence_changed = True
        self.dirty[i] = True
        return None

    # a master started again (agvtwin.adapters.vda5050.restart) --------------------------------

    def hold_zones(self, i: int, zones: list[int]) -> list[int]:
        """Absent AGV i holds ``zones`` too (a restarted master: the zones an earlier master
        released to it, which it may still drive into), closed to the others until it is
        heard; :meth:`rejoin` lets go of those it then does not stand in.

        Returns:
            the zones of those that another AGV holds or is queued for (not held).
        """
        assert self.absent[i], "only an absent AGV is given zones to hold"
        r, taken = self.reservations, []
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

    def take_out(self, mission: int) -> bool:
        """Take a mission out of the line (released or not) before it is given; False when
        it is not in the line (given already, or unknown)."""
        for line in (self.waiting, self.future):
            for m in line:
                if m.id == mission:
                    line.remove(m)
                    return True
        return False

    def delivered_before(self, i: int, mission: int) -> None:
        """AGV i delivered a mission under an earlier master (its state shows the drop done):
        a notice, as for a delivery now."""
        self.notices.append(Notice(self.t, i, "delivered", mission))

    def give_again(self, i: int, mission: int) -> None:
        """A mission AGV i had under an earlier master and never picked up: taken from it,
        first in line again."""
        self.waiting.appendleft(self.by_id[mission])
        self.notices.append(Notice(self.t, i, "withdrawn", mission))

    def carry_on(self, i: int, mission: int) -> None:
        """AGV i carries a mission's load (picked up under an earlier master): it goes on to
        the destination and drops it there."""
        self.mission[i] = self.by_id[mission]
        self.working[i] = True
        self.phase[i] = 1
        self.nearer_at[i] = self.t
        self.dirty[i] = True
        self.notices.append(Notice(self.t, i, "assigned", mission))

    # geometry -----------------------------------------------------------------------------------

    def _vertex_at(self, x: float, y: float) -> int | None:
        a, b = math.floor(-y / self.size), math.floor(x / self.size)
        rows = self.setup.graph.shape[0]
        if not (0 <= a < rows and 0 <= b < self.cols):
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
        rows = self.setup.graph.shape[0]
        for da in (-1, 0, 1):
            for db in (-1, 0, 1):
                aa, bb = a + da, b + db
                if 0 <= aa < rows and 0 <= bb < self.cols:
                    v = int(self.lattice.vertex_of_zone[aa * self.cols + bb])
                    if v >= 0 and v != here and self._touches(x, y, v):
                        out.append(v)
        return out

    def grid(self, x: float, y: float) -> tuple[float, float]:
        """Grid-frame metres of a map point."""
        gx, gy = self.geometry.corner.invert(x, y)
        return float(gx), float(gy)

    # what the engine's second layer asks of a first layer ----------------------------------------

    def _holds(self, i: int, v: int) -> bool:
        return self.reservations.holds(i, v)

    def _pass_on(self, nxt: int) -> None:
        if nxt >= 0:
            self.dirty[nxt] = True

    def close_zones(self, closed: NDArray[np.bool_]) -> list[int]:
        """Close the zones the twin asks for, and every zone an absent AGV holds: the others
        are planned round it, not queued behind it, until it is heard again."""
        self.asked_closed = np.asarray(closed, dtype=np.bool_).copy()
        self._absence_changed = False
        return super().close_zones(self.asked_closed | self._absent_zones())

    def _absent_zones(self) -> NDArray[np.bool_]:
        out = np.zeros(self.lattice.n_vertices, dtype=np.bool_)
        for i in np.flatnonzero(self.absent).tolist():
            out[list(self.held[i])] = True
        return out

    def _cut(self, i: int, closed: NDArray[np.bool_]) -> bool:
        """Cut AGV i's planned steps before the first closed zone on them; its base cannot be
        taken back (VDA 5050 has no way short of cancelling the order): the vehicle's own
        safety keeps it off an obstacle there."""
        if self.absent[i]:
            return False  # nothing planned; what it holds is closed because it holds it
        k = next((k for k, e in enumerate(self.route[i]) if isinstance(e, int) and closed[e]),
                 None)  # fmt: skip
        if k is None:
            if any(closed[s.vertex] for s in self.base[i]):
                log.info("AGV %d: a closed zone lies in its released base", i)
            return False
        self._drop_route(i, k)
        ints = [e for e in self.route[i] if isinstance(e, int)]
        if ints:
            self.front[i] = ints[-1]
        else:
            self.front[i] = self.base[i][-1].vertex if self.base[i] else int(self.held[i][-1])
        self.dirty[i] = True
        return True

    def ways(self) -> list[list[int]]:
        """Every AGV's way: the zone it is in, its base, its horizon, then the shortest way on
        to its target (vertex ids). Worked out again only for the AGVs whose plan, zone or
        target changed (or when closures changed the distances)."""
        targets = self._targets().target
        out = []
        for i in range(self.n):
            planned = [s.vertex for s in self.base[i]]
            planned += [e for e in self.route[i] if isinstance(e, int)]
            key = (int(self.zone[i]), tuple(planned), int(targets[i]), id(self.tables))
            cached = self._ways.get(i)
            if cached is not None and cached[0] == key:
                out.append(cached[1])
                continue
            way = [int(self.zone[i])]
            for v in planned:
                if v != way[-1]:
                    way.append(v)
            way = self._way_on(way, int(targets[i]))
            self._ways[i] = (key, way)
            out.append(way)
        return out
