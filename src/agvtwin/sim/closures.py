"""Zones the twin closes: routes cut before them, hard stops and the way back to a zone
centre, AGVs planned behind a cut one cut too.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from agvtwin.maneuver.machine import STAY, Kind, Place, opposite, transition
from agvtwin.maneuver.trajectory import (
    heading_of,
    need_at,
    primitive,
    yaw_of,
)
from agvtwin.planning.lattice import Lattice
from agvtwin.planning.lifelong import (
    DistanceTables,
)
from agvtwin.sim.state import (
    BRAKING,
    CUT_MARGIN,
    DETOUR_SPEED,
    DONE,
    DRIVE,
    IDLE,
    Dwell,
    EngineState,
    Notice,
)


class Closures(EngineState):
    """How the engine's fleet reacts to closed zones (a mixin over its state)."""

    def close_zones(self, closed: NDArray[np.bool_]) -> list[int]:
        """Close exactly the zone vertices ``closed`` to AGVs (and open the others).

        The second layer plans round closed zones from now on (an AGV that stands in one
        stays until it opens). An AGV whose route crosses a
        newly closed zone is replanned: its route is cut back before that zone (the station
        visits after it are undone), and one that is heading into it goes back to the centre
        of the zone it is in first. Returns the AGVs replanned.
        """
        closed = np.asarray(closed, dtype=np.bool_)
        if np.array_equal(closed, self.blocked):
            return []
        newly = closed & ~self.blocked
        self.blocked = closed.copy()
        # as in eq. (1), a closed zone's row and column of H are zero: no way in or out (an
        # AGV standing in one waits until it opens; distances stay symmetric)
        nbr = self.lattice.nbr.copy()
        nbr[(nbr >= 0) & closed[np.maximum(nbr, 0)]] = -1
        nbr[closed] = -1
        self.plan_lattice = Lattice(self.lattice.vertex_of_zone, self.lattice.zone_of_vertex, nbr)
        self.tables = DistanceTables(self.plan_lattice)
        self.planner = self._make_planner()
        self.metrics.map_changes += 1
        for spots in (self.park, self.hold):  # parking and holding places closed: new ones
            for i in np.flatnonzero(spots >= 0).tolist():
                if closed[spots[i]]:
                    self.claimed.discard(int(spots[i]))
                    spots[i] = -1
        self._to_mouth.clear()  # distances on the floor as it was
        hit = [i for i in range(self.n) if self._cut(i, newly)]
        hit = list(dict.fromkeys(hit + self._cascade(hit)))
        self.metrics.replans += len(hit)
        for i in hit:
            self.notices.append(Notice(self.t, i, "replanned"))
            if self.link.crosses("order"):  # an order update: the route as it is now
                nodes = [self._zone_of(e) for e in self.route[i] if isinstance(e, int)]
                self.link.send("order", {"agv": i, "cut": True, "nodes": nodes})
        self.dirty[:] = True
        return hit

    def _chain(self, i: int) -> list[tuple[int, float, str, int]]:
        """The zones AGV i's footprint is to reach into, in order, each as ``(zone, metres the
        AGV drives before it first reaches into it, where it is planned: "exit" (the current
        maneuver's), "todo" or "route", its index there)``."""
        out: list[tuple[int, float, str, int]] = []
        kind, sigma = int(self.kind[i]), float(self.sigma[i])
        offset = max(float(self.plen[i]) - sigma, 0.0) if kind != IDLE else 0.0
        zone, place, heading = int(self.zone[i]), self.place[i], int(self.heading[i])
        if self.cut_at[i] >= 0:  # aborting: its route begins at its zone's centre, after the
            offset, place = 1e6, Place.CENTRE  # way back (far beyond any braking distance)
        elif self.exit[i] >= 0:
            out.append((int(self.exit[i]), float(self.need[i]) - sigma, "exit", 0))
            d = self._direction(zone, int(self.exit[i]))
            zone, place, heading = int(self.exit[i]), Place(opposite(d)), d
        elif kind == int(Kind.STOP):
            place = Place.CENTRE
        planned = [(m, z, e, "todo", k) for k, (m, z, e) in enumerate(self.todo[i])]
        for m, mzone, ex, where, k in planned:
            cx, cy = self.centre(mzone)
            p = primitive(m, (float(cx), float(cy)), self.size)
            if ex >= 0:
                out.append((ex, offset + need_at(p, self.reach), where, k))
                zone, place, heading = ex, Place(opposite(m.exit)), m.exit
            elif m.kind == Kind.STOP:
                place = Place.CENTRE
            elif m.kind == Kind.SPIN:
                heading = m.turn_to
            offset += p.length
        for k, entry in enumerate(self.route[i]):
            if not isinstance(entry, int):
                offset += self.size  # a station visit: it stands there first
                continue
            moves, _ = transition(
                place, heading, self._direction(zone, entry), self.params.can_spin
            )
            cx, cy = self.centre(zone)
            for m in moves:
                p = primitive(m, (float(cx), float(cy)), self.size)
                if m.exit != STAY:
                    out.append((entry, offset + need_at(p, self.reach), "route", k))
                offset += p.length
            d = self._direction(zone, entry)
            zone, place, heading = entry, Place(opposite(d)), d
        return out

    def _cut(self, i: int, closed: NDArray[np.bool_]) -> bool:
        """Cut AGV i's plan back before the first zone of ``closed`` on it (see
        :meth:`close_zones`); False when none is on it.

        An AGV that can stop before that zone at its planned braking keeps everything before
        it. One that cannot (or is in the maneuver that enters it) brakes as hard as it can,
        keeps the zones it may still reach while it does (they stay held until it is back),
        and then goes back to the centre of the zone it is in.
        """
        chain = self._chain(i)
        hit = next((c for c in chain if closed[c[0]]), None)
        if hit is None:
            return False
        v = float(self.state.v[i])
        unaware = v * self.link.options.latency  # driven on before the AGV hears of the cut
        planned = v * v / (2 * BRAKING * self.params.acceleration) + unaware
        if hit[2] != "exit" and hit[1] > planned + CUT_MARGIN:
            self._drop_from(i, hit[2], hit[3])
            kept = [c[0] for c in chain[: chain.index(hit)]]
            self.front[i] = kept[-1] if kept else self.zone[i]
            return True
        hard = v * v / (2 * self.params.brake_deceleration) + CUT_MARGIN + unaware
        reach = [c for c in chain if c[1] <= hard]
        rest = next((c for c in chain if c[1] > hard), None)
        if rest is not None:
            self._drop_from(i, rest[2], rest[3])
        self.kept[i] = [c[0] for c in reach]  # released when it is back at its zone's centre
        self.todo[i].clear()
        route = self.route[i]
        while route:  # what is left of it lies within reach: dequeued at the end, not now
            entry = route.pop()
            if isinstance(entry, Dwell):
                self._undo_visit(i, entry)
            else:
                self.pending[i] -= 1
        self.cut_at[i] = hit[0]
        self.front[i] = self.zone[i]
        return True

    def _drop_from(self, i: int, where: str, k: int) -> None:
        """Drop AGV i's plan from its current maneuver's exit, its k-th todo maneuver or its
        k-th route entry on."""
        if where == "exit":
            self._drop_from(i, "todo", 0)
            self._unqueue(i, int(self.exit[i]))
        elif where == "todo":
            todo = self.todo[i]
            while len(todo) > k:
                _, _, e = todo.pop()
                if e >= 0:
                    self._unqueue(i, e)
            self._drop_route(i, 0)
        elif where == "route":
            self._drop_route(i, k)

    def _cascade(self, cut: list[int]) -> list[int]:
        """AGVs planned into the zone where a cut AGV now stays, after it: cut them before it
        too (or they would wait for it for ever, and two AGVs would be planned into one zone),
        and so on for them. Returns the AGVs cut this way."""
        more: list[int] = []
        todo = list(cut)
        while todo:
            i = todo.pop()
            stay = int(self.front[i])
            only = np.zeros(self.lattice.n_vertices, dtype=np.bool_)
            only[stay] = True
            for j in self.reservations.after(i, stay):
                if self._cut(j, only):
                    more.append(j)
                    todo.append(j)
        return more

    def _drop_route(self, i: int, k: int) -> None:
        """Drop AGV i's route entries from the k-th on, undoing their station visits."""
        route = self.route[i]
        while len(route) > k:
            entry = route.pop()
            if isinstance(entry, Dwell):
                self._undo_visit(i, entry)
            else:
                self._unqueue(i, entry)
                self.pending[i] -= 1

    def _undo_visit(self, i: int, d: Dwell) -> None:
        if d.charge:
            self.errand_planned[i] = False
        elif d.delivery:  # the delivery is to be planned again
            newer = self.mission[i]
            if newer is not None and newer.id != d.mission:  # given meanwhile: back in line
                self.waiting.appendleft(newer)
                self.notices.append(Notice(self.t, i, "withdrawn", newer.id))
            self.mission[i] = self.by_id[d.mission]
            self.working[i] = True
            self.phase[i] = 1
            self.notices.append(Notice(self.t, i, "assigned", d.mission))
        else:
            self.phase[i] = 0

    def _unqueue(self, i: int, v: int, first: bool = False) -> None:
        """Take AGV i's last (or ``first``) place in zone v's queue."""
        head = self.reservations.withdraw(i, v, first)
        if head >= 0:
            self.dirty[head] = True

    def _start_detour(self, i: int) -> None:
        """AGV i stands short of a zone that was closed: spin to face its own zone's centre,
        drive there slowly, and spin to the nearest of the four headings."""
        cx, cy = self.centre(int(self.zone[i]))
        x, y, yaw = float(self.state.x[i]), float(self.state.y[i]), float(self.state.yaw[i])
        d = math.hypot(float(cx) - x, float(cy) - y)
        steps = self.detour[i]
        if d > 2 * DONE:
            face = math.atan2(float(cy) - y, float(cx) - x)
            steps.append((face, x, y, 0.0))
            steps.append((face, x, y, d))
            yaw = face
        heading = heading_of(yaw)
        steps.append((yaw_of(heading), float(cx), float(cy), 0.0))
        self.heading[i] = heading
        self.detouring[i] = True
        self._detour_step(i)

    def _detour_step(self, i: int) -> None:
        yaw, x, y, length = self.detour[i].popleft()
        self.kind[i] = DRIVE if length > 0 else int(Kind.SPIN)
        self.px[i], self.py[i], self.pyaw[i] = x, y, (yaw if length > 0 else self.state.yaw[i])
        self.plen[i], self.pcurv[i] = length, 0.0
        self.spin_to[i] = yaw
        self.limit[i] = DETOUR_SPEED
        self.exit[i] = -1
        self.need[i] = self.release[i] = np.inf
        self.sigma[i] = 0.0
        self.dirty[i] = True

    def _detoured(self, i: int) -> None:
        """AGV i is back at its zone's centre: let go of the zones it kept while it braked
        (its oldest places in their queues: a new route may have queued it there again) and
        of the one behind."""
        self.place[i] = Place.CENTRE
        if self.behind[i] >= 0:  # first: its place there heads that queue
            self._release(i)
        for v in self.kept[i]:
            if v == self.zone[i]:  # it was to come back here: its place after this stay goes
                if list(self.reservations.queue[v]).count(i) > 1:
                    self._unqueue(i, v)
                continue
            if self.reservations.queued(i, v):
                if self.link.crosses("left"):
                    self.link.send("left", {"agv": i, "zone": self._zone_of(v)})
                if self.link.released(self.t, i, v):  # else it lets go when the twin hears
                    self._unqueue(i, v, first=True)
        self.kept[i] = []
        self.cut_at[i] = -1
        self.detouring[i] = False
        self.kind[i] = IDLE
