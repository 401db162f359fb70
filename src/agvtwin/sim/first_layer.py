"""The first control layer in the engine: routes into maneuvers, zones held and released,
speed profiles and the reference each AGV tracks.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from agvtwin.maneuver.machine import STAY, Kind, Maneuver, Place, opposite, transition
from agvtwin.maneuver.trajectory import (
    Primitive,
    along,
    need_at,
    primitive,
    progress,
    release_at,
    speed_limit,
    wrap,
    yaw_of,
)
from agvtwin.physical.control import Reference
from agvtwin.sim.state import (
    BRAKING,
    DONE,
    DRIVE,
    IDLE,
    LOOKAHEAD,
    MARGIN,
    TURN_SLACK,
    TURNS,
    Dwell,
    EngineState,
    Notice,
)


class FirstLayer(EngineState):
    """Maneuvers, held zones and speed profiles of the engine's fleet (a mixin over its
    state)."""

    def _set(self, i: int, m: Maneuver, zone: int, exit_to: int) -> None:
        """Make ``m`` (in ``zone``, leaving to ``exit_to``) AGV i's current maneuver."""
        cx, cy = self.centre(zone)
        p = primitive(m, (float(cx), float(cy)), self.size)
        self.kind[i] = int(m.kind)
        self.px[i], self.py[i], self.pyaw[i] = p.x, p.y, p.yaw
        self.plen[i], self.pcurv[i] = p.length, p.curvature
        self.spin_to[i] = yaw_of(m.turn_to)
        self.limit[i] = self._limit(p)
        self.exit[i] = exit_to
        self.need[i] = need_at(p, self.reach)
        self.release[i] = release_at(p, self.reach)
        self.sigma[i] = 0.0
        self.heading[i] = m.turn_to if m.kind == Kind.SPIN else m.heading
        self.dirty[i] = True

    def _advance(self, i: int) -> None:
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
                self._release(i)
            self.zone[i] = self.exit[i]
            self.behind[i] = old
            d = self._direction(old, int(self.exit[i]))
            self.place[i] = Place(opposite(d))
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
                entry = self.route[i].popleft()
                assert isinstance(entry, Dwell)
                self.dwelling[i] = entry
                self.until[i] = self.t + entry.seconds
                if entry.charge:
                    self.charging[i] = True
                    self.metrics.charging_events += 1
                    self.notices.append(Notice(self.t, i, "charging", self.errand_name[i]))
            self._set(i, m, zone, exit_to)
        else:
            self.kind[i] = IDLE
            self.dirty[i] = True

    def _expand(self, i: int) -> None:
        """Turn the front of AGV i's route into maneuvers (a stop where it ends)."""
        zone, place, heading = int(self.zone[i]), self.place[i], int(self.heading[i])
        route = self.route[i]
        if route and isinstance(route[0], int):
            u = int(route[0])
            moves, _ = transition(place, heading, self._direction(zone, u), self.params.can_spin)
            if moves[0].kind in TURNS and not (self._holds(i, u) and self._slow_for(i, 0.0)):
                # a turning AGV reaches into the zones before and after at once: without the
                # one after, stop at the centre (clear of both) and go on from there; so too
                # when the turn came into the route too late to slow down for it
                self.todo[i].append((transition(place, heading, STAY)[0][0], zone, -1))
                return
            route.popleft()
            self.pending[i] -= 1
            for m in moves:
                self.todo[i].append((m, zone, u if m.exit != STAY else -1))
        elif place != Place.CENTRE:  # the route ends, or a station comes: stop at the centre
            moves, _ = transition(place, heading, STAY)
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
            m = self.by_id[d.mission]
            self.metrics.missions_completed += 1
            self.metrics.mission_seconds.append(self.t - m.release)
            self.notices.append(Notice(self.t, i, "delivered", m.id))
        if d.charge:
            self.charging[i] = False
            self.errand[i] = -1
            self.errand_planned[i] = False
            self.errand_name[i] = None
            self.notices.append(Notice(self.t, i, "charged"))

    def _release(self, i: int) -> None:
        """AGV i's footprint has left the zone behind it: the twin's reservations learn it
        now, or when the release has crossed the link (:meth:`Link.released`)."""
        v = int(self.behind[i])
        self.behind[i] = -1
        if self.link.crosses("left"):
            self.link.send("left", {"agv": i, "zone": self._zone_of(v)})
        if self.link.released(self.t, i, v):
            nxt = self.reservations.release(i, v)
            if nxt >= 0:
                self.dirty[nxt] = True

    def _released(self, i: int, v: int) -> None:
        """A release of zone v by AGV i reaches the twin: its oldest place there goes, and
        the next AGV's turn comes (its place heads the queue when its footprint left the
        zone; a zone it kept while braking it may not have reached)."""
        r = self.reservations
        assert r.queued(i, v), "a release reached the twin for a zone the AGV held no place in"
        nxt = r.release(i, v) if r.holds(i, v) else r.withdraw(i, v, first=True)
        if nxt >= 0:
            self.dirty[nxt] = True

    def _holds(self, i: int, v: int) -> bool:
        """Whether AGV i may drive into zone v now, as the AGV knows it (see
        :meth:`_seen`)."""
        return bool(self._seen(np.array([i]), np.array([v]))[0])

    def _seen(self, agvs: NDArray[np.int64], zones: NDArray[np.int64]) -> NDArray[np.bool_]:
        """Whether each AGV may drive into its zone now, as it knows it: the twin gave it the
        zone at least the link's latency ago, the zone is open, and the AGV is not still
        waiting for the twin to hear that it left the zone on an earlier visit."""
        r = self.reservations
        ok: NDArray[np.bool_] = (r.head[zones] == agvs) & ~self.blocked[zones]
        latency = self.link.options.latency
        if latency > 0:
            ok &= r.since[zones] + latency <= self.t + 1e-9
        flying = self.link.in_flight
        if flying:
            ok &= np.array(
                [(int(i), int(v)) not in flying for i, v in zip(agvs, zones, strict=True)]
            )
        return ok

    def _send_trajectory(self, i: int) -> None:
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

    def _look(self, i: int) -> None:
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
        if self.exit[i] >= 0 and not self._holds(i, int(self.exit[i])):
            self.stop[i] = max(0.0, self.need[i] - MARGIN)
            return
        if kind == int(Kind.STOP):
            self.stop[i] = self.plen[i]
            return
        offset = float(self.plen[i])
        zone = int(self.exit[i])
        d = self._direction(int(self.zone[i]), zone)
        place, heading = Place(opposite(d)), d
        ahead: list[tuple[Maneuver, int, int]] = list(self.todo[i])
        k = 0
        stop = offset
        entries = iter(self.route[i])
        while k < LOOKAHEAD:
            if not ahead:
                entry = next(entries, None)
                if isinstance(entry, int):
                    moves, _ = transition(
                        place, heading, self._direction(zone, entry), self.params.can_spin
                    )
                    ahead = [(m, zone, entry if m.exit != STAY else -1) for m in moves]
                else:  # route end or a station: a stop at this zone's centre
                    ahead = [(transition(place, heading, STAY)[0][0], zone, -1)]
            m, mzone, exit_to = ahead.pop(0)
            cx, cy = self.centre(mzone)
            p = primitive(m, (float(cx), float(cy)), self.size)
            if m.kind in (Kind.SPIN, Kind.WAIT):
                stop = offset
                break
            if m.kind in TURNS and not self._slow_for(i, offset - float(self.sigma[i])):
                stop = offset + self.size / 2  # too fast for it: a stop at the centre (_expand)
                break
            self.cap_start[i, k] = offset
            self.cap_limit[i, k] = self._limit(p)
            if m.kind == Kind.STOP:  # the route may yet go on with a turn from here
                self.cap_limit[i, k] = min(self.cap_limit[i, k], self.turn_entry)
            if self.link.options.first_in_twin:  # the trajectory the twin sends
                self.segments[i].append(
                    _segment(p.x, p.y, p.yaw, p.length, p.curvature, self.cap_limit[i, k])
                )
            k += 1
            if m.kind == Kind.STOP or (m.kind in TURNS and not self._holds(i, exit_to)):
                stop = offset + self.size / 2  # it will stop at the centre (see _expand)
                break
            if exit_to >= 0 and not self._holds(i, exit_to):
                stop = offset + need_at(p, self.reach) - MARGIN
                break
            offset += p.length
            stop = offset
            if exit_to >= 0:
                place, heading, zone = Place(opposite(m.exit)), m.exit, exit_to
        self.stop[i] = stop

    def _reference(self) -> Reference:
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

    def _project(self) -> NDArray[np.float64]:
        """Metres along each AGV's maneuver to the point nearest the AGV itself: progress is
        what the AGV did, not what it was told (zones are released on it)."""
        return progress(self.px, self.py, self.pyaw, self.pcurv, self.state.x, self.state.y)


def _segment(
    x: float, y: float, yaw: float, length: float, curvature: float, limit: float
) -> list[float]:
    """One maneuver of a trajectory as the twin sends it: start pose, length, curvature and
    speed limit, rounded to what a vehicle needs (mm, 0.1 mrad)."""
    return [round(float(x), 3), round(float(y), 3), round(float(yaw), 4), round(float(length), 3),
            round(float(curvature), 4), round(min(float(limit), 99.0), 3)]  # fmt: skip
