"""The simulated vehicles' first control layer: routes into maneuvers, zones held and released,
speed profiles and the reference each AGV tracks, the way back when a zone ahead is closed;
with the fleet's physical state, which the engine moves on.

:class:`FirstLayer` is the vehicles' side of the second layer's interface
(:class:`~agvtwin.control.words.Vehicles`): it takes each AGV's planned steps from the front of
its route (:attr:`agvtwin.control.runtime.Control.route`), drives into a zone only when it heads
the zone's queue (a grant), and reports the zones its footprint has left and the visits it
has done.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import replace
from functools import lru_cache
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from agvtwin.control.runtime import Control
from agvtwin.control.words import Dwell, Metrics
from agvtwin.errors import ParameterError
from agvtwin.maneuver.machine import STAY, Kind, Maneuver, Place, opposite, transition
from agvtwin.maneuver.trajectory import (
    Primitive,
    along,
    heading_of,
    need_at,
    primitive,
    progress,
    release_at,
    speed_limit,
    wrap,
    yaw_of,
)
from agvtwin.physical.control import Reference
from agvtwin.physical.model import FleetState, fleet
from agvtwin.sim.link import Link
from agvtwin.sim.state import (
    BRAKING,
    CUT_MARGIN,
    DETOUR_SPEED,
    DONE,
    DRIVE,
    IDLE,
    LOOKAHEAD,
    MARGIN,
    TRACKING,
    TURN_SLACK,
    TURNS,
    Setup,
    SimOptions,
)

_ENTERED_BY = [Place(opposite(d)) for d in range(4)]
"""The border by which an AGV enters a zone, by the direction it drives in."""
_YAW = [yaw_of(h) for h in range(4)]
_moves = lru_cache(maxsize=None)(transition)
"""The border state machine's transitions (pure: each worked out once)."""


class _Shape(NamedTuple):
    p: Primitive
    limit: float
    need: float
    release: float


class FirstLayer:
    """Maneuvers, held zones, speed profiles and physical state of the simulated fleet.

    Args:
        control: the second layer it takes its routes and grants from.
        setup: the fleet (headings, parameters, charges, odometers).
        options: the time step.
        link: the link between twin and vehicles (grants and releases cross it).
        metrics: where it counts deliveries and charges.

    Raises:
        ParameterError: for zones too small for the AGVs, or AGVs that cannot spin.
    """

    def __init__(
        self, control: Control, setup: Setup, options: SimOptions, link: Link, metrics: Metrics
    ) -> None:
        self.control, self.options, self.link, self.metrics = control, options, link, metrics
        params = self.params = setup.params
        self.lattice = control.lattice
        self.size = control.size
        self.cols = control.cols
        if not 2 * (params.footprint_radius + TRACKING) + MARGIN < self.size:
            raise ParameterError(
                f"zones of {self.size:g} m are too small for AGVs "
                f"{2 * params.footprint_radius:g} m across: make the zone size larger than the "
                f"footprint's diameter plus {2 * TRACKING + MARGIN:g} m"
            )
        if not params.can_spin:
            raise ParameterError(
                "the simulation plans on zones without headings, so its AGVs must be able to "
                "turn on the spot (can_spin: true)"
            )
        turn = primitive(transition(Place.W, 0, 3)[0][0], (0.0, 0.0), self.size)
        radius = 1.0 / abs(turn.curvature)
        self.turn_entry = min(
            math.sqrt(params.lateral_acceleration * radius), params.turn_rate * radius
        )
        """The fastest an AGV may begin a 90-degree turn: the physical limits, without the
        headroom the turn's own profile keeps (it slows down to that within the turn)."""
        self.reach = params.footprint_radius + TRACKING
        """How far an AGV reaches from its path: its footprint plus the tracking error."""
        self._nbr: list[list[int]] = self.lattice.nbr.tolist()
        cx, cy = self.centre(np.arange(self.lattice.n_vertices, dtype=np.int32))
        self._cx: list[float] = cx.tolist()
        self._cy: list[float] = cy.tolist()
        self._shapes: dict[tuple[Maneuver, int], _Shape] = {}
        starts = control.starts
        n = self.n = control.n
        self.cut_at = np.full(n, -1, dtype=np.int64)  # each AGV's blocked exit when aborting
        self.detour: list[deque[tuple[float, float, float, float]]] = [deque() for _ in range(n)]
        self.detouring = np.zeros(n, dtype=np.bool_)
        self.kept: list[list[int]] = [[] for _ in range(n)]  # zones held while aborting
        self.frozen = np.zeros(n, dtype=np.bool_)  # a simulated fault: the drive does not move
        self.todo: list[deque[tuple[Maneuver, int, int]]] = [deque() for _ in range(n)]
        """The maneuvers each AGV has taken from its route and not yet begun."""
        self.ids = np.arange(n)
        self.segments: list[list[list[float]]] = [[] for _ in range(n)]
        """Each AGV's maneuvers ahead, as its trajectory."""
        self.sent: list[object] = [None] * n  # the trajectory last sent to each AGV
        self.zone = starts.astype(np.int64).copy()
        self.place = [Place.CENTRE] * n
        self.heading = np.array(setup.headings, dtype=np.int64)
        self.kind = np.full(n, IDLE, dtype=np.int64)
        self.exit = np.full(n, -1, dtype=np.int64)
        self.behind = np.full(n, -1, dtype=np.int64)
        self.release = np.zeros(n)
        self.need = np.zeros(n)
        cx, cy = self.centre(starts)
        self.px, self.py = cx.copy(), cy.copy()
        self.pyaw = np.array([yaw_of(int(h)) for h in self.heading], dtype=np.float64)
        self.plen = np.zeros(n)
        self.pcurv = np.zeros(n)
        self.spin_to = self.pyaw.copy()
        self.limit = np.zeros(n)
        self.sigma = np.zeros(n)
        self.until = np.full(n, np.inf)
        self.dwelling: list[Dwell | None] = [None] * n
        self.stop = np.zeros(n)
        self.cap_start = np.zeros((n, LOOKAHEAD))
        self.cap_limit = np.full((n, LOOKAHEAD), np.inf)
        charges = 1.0 if setup.charges is None else np.asarray(setup.charges, dtype=np.float64)
        self.state: FleetState = fleet(cx, cy, self.pyaw, params, charges)
        """The fleet's physical state (the engine moves it on)."""
        if setup.odometers is not None:
            self.state = replace(self.state, odometer=np.array(setup.odometers, dtype=np.float64))

    @property
    def t(self) -> float:
        """The clock (the second layer's: one clock for the whole run)."""
        return self.control.t

    # geometry -------------------------------------------------------------------------------

    def centre(
        self, vertices: NDArray[np.int32] | int
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Grid-frame centres of vertices."""
        a, b = np.divmod(self.lattice.zone_of_vertex[np.asarray(vertices)], self.cols)
        return (b + 0.5) * self.size, -(a + 0.5) * self.size

    def _direction(self, v: int, u: int) -> int:
        return self._nbr[v].index(u)

    def _shape(self, m: Maneuver, zone: int) -> _Shape:
        """Maneuver ``m``'s geometry in ``zone``, its speed limit and where along it the AGV
        needs the zone ahead and has left the one behind (worked out once per pair)."""
        key = (m, zone)
        shape = self._shapes.get(key)
        if shape is None:
            p = primitive(m, (self._cx[zone], self._cy[zone]), self.size)
            shape = _Shape(p, self._limit(p), need_at(p, self.reach), release_at(p, self.reach))
            self._shapes[key] = shape
        return shape

    # what the second layer asks of it (control.words.Vehicles) --------------------------------

    def taken(self, i: int) -> list[int]:
        """The zone AGV i is in, the one it is entering, and those of its maneuvers ahead."""
        way = [int(self.zone[i])]
        if self.exit[i] >= 0 and self.cut_at[i] < 0:
            way.append(int(self.exit[i]))
        way += [e for _, _, e in self.todo[i] if e >= 0]
        return way

    # maneuvers --------------------------------------------------------------------------------

    def _set(self, i: int, m: Maneuver, zone: int, exit_to: int) -> None:
        """Make ``m`` (in ``zone``, leaving to ``exit_to``) AGV i's current maneuver."""
        shape = self._shape(m, zone)
        p = shape.p
        self.kind[i] = int(m.kind)
        self.px[i], self.py[i], self.pyaw[i] = p.x, p.y, p.yaw
        self.plen[i], self.pcurv[i] = p.length, p.curvature
        self.spin_to[i] = _YAW[m.turn_to]
        self.limit[i] = shape.limit
        self.exit[i] = exit_to
        self.need[i] = shape.need
        self.release[i] = shape.release
        self.sigma[i] = 0.0
        self.heading[i] = m.turn_to if m.kind == Kind.SPIN else m.heading
        self.control.dirty[i] = True

    def advance(self, i: int) -> None:
        """AGV i finished its maneuver (or idles): take the next one from its route."""
        if self.kind[i] == int(Kind.SPIN):  # it faces where it spun to: so must its reference
            self.pyaw[i] = self.spin_to[i]
        if self.detouring[i]:
            if self.detour[i]:
                self._detour_step(i)
                return
            self._detoured(i)
        kind = int(self.kind[i])
        if kind in (int(Kind.STRAIGHT), int(Kind.LEFT), int(Kind.RIGHT), int(Kind.START)):
            old = int(self.zone[i])
            if self.behind[i] >= 0:  # long gone: release it now
                self.release_behind(i)
            self.zone[i] = self.exit[i]
            self.behind[i] = old
            d = self._direction(old, int(self.exit[i]))
            self.place[i] = _ENTERED_BY[d]
            self.heading[i] = d
        elif kind == int(Kind.STOP):
            self.place[i] = Place.CENTRE
        elif kind == int(Kind.WAIT) and self.dwelling[i] is not None:
            self._dwelt(i)
        if not self.todo[i]:
            self._expand(i)
        if self.todo[i]:
            m, zone, exit_to = self.todo[i].popleft()
            if m.kind == Kind.WAIT:
                entry = self.control.route[i].popleft()
                assert isinstance(entry, Dwell)
                self.dwelling[i] = entry
                self.until[i] = self.t + entry.seconds
                if entry.charge:
                    self.metrics.charging_events += 1
                    self.control.charging_began(i)
            self._set(i, m, zone, exit_to)
        else:
            self.kind[i] = IDLE
            self.control.dirty[i] = True

    def _expand(self, i: int) -> None:
        """Turn the front of AGV i's route into maneuvers (a stop where it ends)."""
        zone, place, heading = int(self.zone[i]), self.place[i], int(self.heading[i])
        route = self.control.route[i]
        if route and isinstance(route[0], int):
            u = int(route[0])
            moves, _ = _moves(place, heading, self._direction(zone, u), self.params.can_spin)
            if moves[0].kind in TURNS and not (self.holds(i, u) and self._slow_for(i, 0.0)):
                # a turning AGV reaches into the zones before and after at once: without the
                # one after, stop at the centre (clear of both) and go on from there; so too
                # when the turn came into the route too late to slow down for it
                self.todo[i].append((_moves(place, heading, STAY)[0][0], zone, -1))
                return
            route.popleft()
            self.control.pending[i] -= 1
            for m in moves:
                self.todo[i].append((m, zone, u if m.exit != STAY else -1))
        elif place != Place.CENTRE:  # the route ends, or a station comes: stop at the centre
            moves, _ = _moves(place, heading, STAY)
            self.todo[i].append((moves[0], zone, -1))
        elif route:  # at the centre with a station visit next
            assert isinstance(route[0], Dwell)
            self.todo[i].append((Maneuver(Kind.WAIT, heading, STAY, heading), zone, -1))

    def _dwelt(self, i: int) -> None:
        d = self.dwelling[i]
        assert d is not None
        self.dwelling[i] = None
        self.until[i] = np.inf
        if d.delivery:
            m = self.control.by_id[d.mission]
            self.metrics.missions_completed += 1
            self.metrics.mission_seconds.append(self.t - m.release)
            self.control.delivered(i, m.id)
        if d.charge:
            self.control.charged(i)

    def release_behind(self, i: int) -> None:
        """AGV i's footprint has left the zone behind it: the twin's reservations learn it
        now, or when the release has crossed the link (:meth:`Link.released`)."""
        v = int(self.behind[i])
        self.behind[i] = -1
        if self.link.crosses("left"):
            self.link.send("left", {"agv": i, "zone": self.control.zone_of(v)})
        if self.link.released(self.t, i, v):
            self.control.left(i, v)

    def release_reached(self, i: int, v: int) -> None:
        """A release of zone v by AGV i reaches the twin: its oldest place there goes, and
        the next AGV's turn comes (its place heads the queue when its footprint left the
        zone; a zone it kept while braking it may not have reached)."""
        r = self.control.reservations
        assert r.queued(i, v), "a release reached the twin for a zone the AGV held no place in"
        if r.holds(i, v):
            self.control.left(i, v)
        else:
            self.control.unqueue(i, v, first=True)

    def holds(self, i: int, v: int) -> bool:
        """Whether AGV i may drive into zone v now, as the AGV knows it (see
        :meth:`seen`)."""
        r = self.control.reservations
        if r.head[v] != i or self.control.blocked[v]:
            return False
        latency = self.link.options.latency
        if latency > 0 and not r.since[v] + latency <= self.t + 1e-9:
            return False
        return not self.link.in_flight or (i, v) not in self.link.in_flight

    def seen(self, agvs: NDArray[np.int64], zones: NDArray[np.int64]) -> NDArray[np.bool_]:
        """Whether each AGV may drive into its zone now, as it knows it: the twin gave it the
        zone at least the link's latency ago, the zone is open, and the AGV is not still
        waiting for the twin to hear that it left the zone on an earlier visit."""
        r = self.control.reservations
        ok: NDArray[np.bool_] = (r.head[zones] == agvs) & ~self.control.blocked[zones]
        latency = self.link.options.latency
        if latency > 0:
            ok &= r.since[zones] + latency <= self.t + 1e-9
        flying = self.link.in_flight
        if flying:
            ok &= np.array(
                [(int(i), int(v)) not in flying for i, v in zip(agvs, zones, strict=True)]
            )
        return ok

    def send_trajectory(self, i: int) -> None:
        """The first layer runs in the twin: send AGV i the trajectory it is to follow, its
        current maneuver and those ahead up to its stop point with their speed limits, when
        that changed."""
        now = _segment(self.px[i], self.py[i], self.pyaw[i], self.plen[i], self.pcurv[i],
                       self.limit[i])  # fmt: skip
        message = {
            "agv": i, "kind": int(self.kind[i]), "segments": [now, *self.segments[i]],
            "stop": round(float(self.stop[i]), 3),
        }  # fmt: skip
        if message != self.sent[i]:
            self.sent[i] = message
            self.link.send("trajectory", message)

    def _slow_for(self, i: int, ahead: float) -> bool:
        """Whether AGV i can slow down to a turn's speed ``ahead`` metres on (90-degree turns
        all have one limit)."""
        a = BRAKING * self.params.acceleration
        v = float(self.state.v[i])
        return v * v - 2 * a * max(ahead, 0.0) <= (self.turn_entry + TURN_SLACK) ** 2

    def _limit(self, p: Primitive) -> float:
        a = self.params
        return speed_limit(p, a.max_speed, a.lateral_acceleration, a.turn_rate)

    def look(self, i: int) -> None:
        """Where AGV i must have stopped (metres along its maneuver) and the speed limits of
        the maneuvers ahead, from its maneuvers, route and the zones it holds."""
        self.cap_start[i] = 0.0
        self.cap_limit[i] = np.inf
        self.segments[i] = []
        kind = int(self.kind[i])
        if kind in (IDLE, int(Kind.WAIT), int(Kind.SPIN)):
            self.stop[i] = 0.0
            return
        if kind == DRIVE or self.cut_at[i] >= 0:  # a detour's drive, or standing to start one
            self.stop[i] = self.plen[i] if kind == DRIVE else 0.0
            return
        if self.exit[i] >= 0 and not self.holds(i, int(self.exit[i])):
            self.stop[i] = max(0.0, self.need[i] - MARGIN)
            return
        if kind == int(Kind.STOP):
            self.stop[i] = self.plen[i]
            return
        offset = float(self.plen[i])
        zone = int(self.exit[i])
        d = self._direction(int(self.zone[i]), zone)
        place, heading = _ENTERED_BY[d], d
        ahead: list[tuple[Maneuver, int, int]] = list(self.todo[i])
        k = 0
        stop = offset
        entries = iter(self.control.route[i])
        while k < LOOKAHEAD:
            if not ahead:
                entry = next(entries, None)
                if isinstance(entry, int):
                    moves, _ = _moves(
                        place, heading, self._direction(zone, entry), self.params.can_spin
                    )
                    ahead = [(m, zone, entry if m.exit != STAY else -1) for m in moves]
                else:  # route end or a station: a stop at this zone's centre
                    ahead = [(_moves(place, heading, STAY)[0][0], zone, -1)]
            m, mzone, exit_to = ahead.pop(0)
            shape = self._shape(m, mzone)
            p = shape.p
            if m.kind in (Kind.SPIN, Kind.WAIT):
                stop = offset
                break
            if m.kind in TURNS and not self._slow_for(i, offset - float(self.sigma[i])):
                stop = offset + self.size / 2  # too fast for it: a stop at the centre (_expand)
                break
            self.cap_start[i, k] = offset
            self.cap_limit[i, k] = shape.limit
            if m.kind == Kind.STOP:  # the route may yet go on with a turn from here
                self.cap_limit[i, k] = min(self.cap_limit[i, k], self.turn_entry)
            if self.link.options.first_in_twin:  # the trajectory the twin sends
                self.segments[i].append(
                    _segment(p.x, p.y, p.yaw, p.length, p.curvature, self.cap_limit[i, k])
                )
            k += 1
            if m.kind == Kind.STOP or (m.kind in TURNS and not self.holds(i, exit_to)):
                stop = offset + self.size / 2  # it will stop at the centre (see _expand)
                break
            if exit_to >= 0 and not self.holds(i, exit_to):
                stop = offset + shape.need - MARGIN
                break
            offset += p.length
            stop = offset
            if exit_to >= 0:
                place, heading, zone = _ENTERED_BY[m.exit], m.exit, exit_to
        self.stop[i] = stop

    def reference(self) -> Reference:
        s = self.sigma
        x, y, yaw = along(self.px, self.py, self.pyaw, self.pcurv, s)
        a, dt = BRAKING * self.params.acceleration, self.options.dt
        left = np.maximum(self.stop - s, 0.0)
        v = np.minimum(
            self.limit, np.minimum(np.sqrt(2 * a * left), left / dt + 0.02 * (left > DONE))
        )
        # the limits ahead as seen from where the AGV will be at the end of this tick: the
        # physical speed lags the reference by a tick, and must be down by the turn's border
        soon = s + self.state.v * dt
        ahead = np.maximum(self.cap_start - soon[:, None], 0.0)
        caps = np.sqrt(np.minimum(self.cap_limit, 1e6) ** 2 + 2 * a * ahead).min(axis=1)
        v = np.minimum(v, caps)
        still = (self.kind == IDLE) | (self.kind == int(Kind.WAIT)) | (self.kind == int(Kind.SPIN))
        v = np.where(still, 0.0, v)
        yaw = np.where(self.kind == int(Kind.SPIN), self.spin_to, yaw)
        return Reference(x, y, wrap(yaw), np.where(still, 0.0, self.pcurv), v)

    def project(self) -> NDArray[np.float64]:
        """Metres along each AGV's maneuver to the point nearest the AGV itself: progress is
        what the AGV did, not what it was told (zones are released on it)."""
        return progress(self.px, self.py, self.pyaw, self.pcurv, self.state.x, self.state.y)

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
            zone, place, heading = int(self.exit[i]), _ENTERED_BY[d], d
        elif kind == int(Kind.STOP):
            place = Place.CENTRE
        planned = [(m, z, e, "todo", k) for k, (m, z, e) in enumerate(self.todo[i])]
        for m, mzone, ex, where, k in planned:
            shape = self._shape(m, mzone)
            p = shape.p
            if ex >= 0:
                out.append((ex, offset + shape.need, where, k))
                zone, place, heading = ex, _ENTERED_BY[m.exit], m.exit
            elif m.kind == Kind.STOP:
                place = Place.CENTRE
            elif m.kind == Kind.SPIN:
                heading = m.turn_to
            offset += p.length
        for k, entry in enumerate(self.control.route[i]):
            if not isinstance(entry, int):
                offset += self.size  # a station visit: it stands there first
                continue
            moves, _ = _moves(place, heading, self._direction(zone, entry), self.params.can_spin)
            for m in moves:
                shape = self._shape(m, zone)
                p = shape.p
                if m.exit != STAY:
                    out.append((entry, offset + shape.need, "route", k))
                offset += p.length
            d = self._direction(zone, entry)
            zone, place, heading = entry, _ENTERED_BY[d], d
        return out

    def cut(self, i: int, closed: NDArray[np.bool_]) -> int | None:
        """Cut AGV i's plan back before the first zone of ``closed`` on it; returns the zone
        its plan now ends in, None when no closed zone is on it.

        An AGV that can stop before that zone at its planned braking keeps everything before
        it. One that cannot (or is in the maneuver that enters it) brakes as hard as it can,
        keeps the zones it may still reach while it does (they stay held until it is back),
        and then goes back to the centre of the zone it is in.
        """
        chain = self._chain(i)
        hit = next((c for c in chain if closed[c[0]]), None)
        if hit is None:
            return None
        v = float(self.state.v[i])
        unaware = v * self.link.options.latency  # driven on before the AGV hears of the cut
        planned = v * v / (2 * BRAKING * self.params.acceleration) + unaware
        if hit[2] != "exit" and hit[1] > planned + CUT_MARGIN:
            self._drop_from(i, hit[2], hit[3])
            kept = [c[0] for c in chain[: chain.index(hit)]]
            return int(kept[-1] if kept else self.zone[i])
        hard = v * v / (2 * self.params.brake_deceleration) + CUT_MARGIN + unaware
        reach = [c for c in chain if c[1] <= hard]
        rest = next((c for c in chain if c[1] > hard), None)
        if rest is not None:
            self._drop_from(i, rest[2], rest[3])
        self.kept[i] = [c[0] for c in reach]  # released when it is back at its zone's centre
        self.todo[i].clear()
        self.control.forget_route(i)  # what is left lies within reach: dequeued at the end
        self.cut_at[i] = hit[0]
        return int(self.zone[i])

    def _drop_from(self, i: int, where: str, k: int) -> None:
        """Drop AGV i's plan from its current maneuver's exit, its k-th todo maneuver or its
        k-th route entry on."""
        if where == "exit":
            self._drop_from(i, "todo", 0)
            self.control.unqueue(i, int(self.exit[i]))
        elif where == "todo":
            todo = self.todo[i]
            while len(todo) > k:
                _, _, e = todo.pop()
                if e >= 0:
                    self.control.unqueue(i, e)
            self.control.drop_route(i, 0)
        elif where == "route":
            self.control.drop_route(i, k)

    def start_detour(self, i: int) -> None:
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
        self.control.dirty[i] = True

    def _detoured(self, i: int) -> None:
        """AGV i is back at its zone's centre: let go of the zones it kept while it braked
        (its oldest places in their queues: a new route may have queued it there again) and
        of the one behind."""
        self.place[i] = Place.CENTRE
        if self.behind[i] >= 0:  # first: its place there heads that queue
            self.release_behind(i)
        for v in self.kept[i]:
            if v == self.zone[i]:  # it was to come back here: its place after this stay goes
                if list(self.control.reservations.queue[v]).count(i) > 1:
                    self.control.unqueue(i, v)
                continue
            if self.control.reservations.queued(i, v):
                if self.link.crosses("left"):
                    self.link.send("left", {"agv": i, "zone": self.control.zone_of(v)})
                if self.link.released(self.t, i, v):  # else it lets go when the twin hears
                    self.control.unqueue(i, v, first=True)
        self.kept[i] = []
        self.cut_at[i] = -1
        self.detouring[i] = False
        self.kind[i] = IDLE


def _segment(
    x: float, y: float, yaw: float, length: float, curvature: float, limit: float
) -> list[float]:
    """One maneuver of a trajectory as the twin sends it: start pose, length, curvature and
    speed limit, rounded to what a vehicle needs (mm, 0.1 mrad)."""
    return [round(float(x), 3), round(float(y), 3), round(float(yaw), 4), round(float(length), 3),
            round(float(curvature), 4), round(min(float(limit), 99.0), 3)]  # fmt: skip
