"""The simulation model: the three layers of the paper running together in one process.

Every tick of ``dt`` seconds (a fixed step, so a run is deterministic):

1. **Missions** released by now wait for an AGV; an AGV without one gets the oldest waiting
   mission if it is the nearest free AGV to its origin (the second layer's dispatch).
2. **Second control layer**, now and then: the lifelong planner moves every AGV's *planned*
   position one zone on (or not), towards its mission's current station. Planned moves are
   appended to each AGV's route and to each zone's queue of AGVs in the order the plan
   enters it. The planned positions run at most ``max_ahead`` zones ahead of the fleet.
3. **First control layer**, per AGV: the border state machine turns the route into
   maneuvers; the speed profile keeps to the limits of the maneuvers ahead and stops where
   the route ends, at stations, and before any zone the AGV may not yet enter. An AGV may
   enter a zone only when it heads that zone's queue, i.e. when every AGV the plan sent
   there before it has released it (its footprint has left). Timing drift can delay the
   fleet, never put two AGVs into one zone; the plan's order also keeps it free of
   deadlocks, provided the plan has no cycle of AGVs moving into each other's zones at once
   (such cycles are turned into waits before they reach the routes).
4. **Physical layer**: the tracking controller follows the reference, the safety action
   brakes AGVs that come too close to another, and the fleet's kinematics and batteries
   move on by one step.

Positions are in the floor's grid frame (metres; x along zone columns, y against zone rows);
:meth:`Simulation.world` maps them to the map's world frame.

The layers' code lives in mixins over the shared :class:`~agvtwin.sim.state.EngineState`:
:mod:`~agvtwin.sim.second_layer` (steps 1 and 2), :mod:`~agvtwin.sim.first_layer` (step 3)
and :mod:`~agvtwin.sim.closures` (zones the twin closes); this module sets the state up and
runs the tick (step 4 and the order of it all).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from agvtwin.errors import ParameterError
from agvtwin.maneuver.machine import Kind, Maneuver, Place, transition
from agvtwin.maneuver.trajectory import (
    primitive,
    wrap,
    yaw_of,
)
from agvtwin.physical.control import track
from agvtwin.physical.model import fleet, step
from agvtwin.physical.safety import Discs, contacts, obstacle_contacts, safety_stops
from agvtwin.physical.sensor import RangeScan, scan
from agvtwin.planning.lattice import Lattice, lattice_of
from agvtwin.sim.closures import Closures
from agvtwin.sim.first_layer import FirstLayer
from agvtwin.sim.link import Link
from agvtwin.sim.second_layer import SecondLayer
from agvtwin.sim.state import (
    DONE,
    IDLE,
    LOOKAHEAD,
    MARGIN,
    OVERSHOOT,
    SIM_PLANNERS,
    SPUN,
    STILL,
    TRACKING,
    Dwell,
    Metrics,
    Notice,
    Progress,
    Setup,
    SimOptions,
)

__all__ = [
    "IDLE",
    "SIM_PLANNERS",
    "Dwell",
    "Metrics",
    "Notice",
    "Progress",
    "Setup",
    "SimOptions",
    "Simulation",
]


class Simulation(FirstLayer, SecondLayer, Closures):
    """A deterministic fixed-step simulation of planner, maneuvers and physics."""

    def __init__(self, setup: Setup, options: SimOptions = SimOptions()) -> None:
        self.setup, self.options = setup, options
        params = setup.params
        self.params = params
        graph = setup.graph
        self.lattice: Lattice = lattice_of(graph)
        self.size = graph.geometry.zone_size
        self.cols = graph.shape[1]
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
        starts = self._start_second_layer(setup, options)
        n = self.n
        self.scans: list[RangeScan] = []
        self.next_scan = options.start
        self.cut_at = np.full(n, -1, dtype=np.int64)  # each AGV's blocked exit when aborting
        self.detour: list[deque[tuple[float, float, float, float]]] = [deque() for _ in range(n)]
        self.detouring = np.zeros(n, dtype=np.bool_)
        self.kept: list[list[int]] = [[] for _ in range(n)]  # zones held while aborting
        self.frozen = np.zeros(n, dtype=np.bool_)  # a simulated fault: the drive does not move
        # the first layer: the maneuvers of each route
        self.todo: list[deque[tuple[Maneuver, int, int]]] = [deque() for _ in range(n)]
        self.queue, self.head = self.reservations.queue, self.reservations.head  # to read
        self.ids = np.arange(n)
        self.link = Link(options.link, options.start)
        self.segments = [[] for _ in range(n)]
        self.sent = [None] * n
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
        self.dirty = np.ones(n, dtype=np.bool_)
        # the physical layer and the measurements
        charges = 1.0 if setup.charges is None else np.asarray(setup.charges, dtype=np.float64)
        self.state = fleet(cx, cy, self.pyaw, params, charges)
        if setup.odometers is not None:
            self.state = replace(self.state, odometer=np.array(setup.odometers, dtype=np.float64))
        self.truth = setup.world
        if self.truth is not None:
            self.truth.attach(self.lattice, self.size, self.cols)
        self.touching_obstacles = 0
        self.ticks = 0
        self.metrics = Metrics()
        self.last_progress = np.full(n, options.start)
        self.aim = np.full(n, -1, dtype=np.int64)  # each AGV's planned target ...
        self.best = np.zeros(n, dtype=np.int64)  # ... the nearest it got to it ...
        self.nearer_at = np.full(n, options.start)  # ... and when
        self.stuck = np.zeros(n, dtype=np.bool_)
        self.braking = np.zeros(n, dtype=np.bool_)
        self.in_contact = 0
        self.occupancy = np.zeros(graph.n_zones)
        self.recorded: list[NDArray[np.float64]] = []
        self.next_record = options.start

    def tick(self) -> None:
        """Advance the whole stack by one time step."""
        self._messages()
        self._dispatch()
        if self._plan_due():
            self._plan()
        for i in np.flatnonzero(self.kind == IDLE).tolist():
            if self.route[i]:
                self._advance(i)
        self._messages()
        first_in_twin = self.link.options.first_in_twin
        for i in np.flatnonzero(self.dirty).tolist():
            self._look(i)
            if first_in_twin:
                self._send_trajectory(i)
        self.dirty[:] = False
        dt = self.options.dt
        obstacles = None
        if self.truth is not None:
            s = self.state
            self.truth.tick(self.t, dt, s.x, s.y, self.params.footprint_radius, self.head)
            obstacles = self.truth.discs()
        ref = self._reference()
        brake = safety_stops(self.state, ref.v, self.params, dt, ref.curvature, obstacles)
        # belt and braces: whatever the profile says, no AGV reaches into a zone it does not hold
        ahead = np.maximum(self.exit, 0)
        held = self._seen(self.ids, ahead)  # as the AGV knows it: the grant has arrived
        brake |= (self.exit >= 0) & ~held & (self.sigma >= self.need)
        aborting = (self.cut_at >= 0) & ~self.detouring
        brake |= aborting | self.frozen
        # a stop point the AGV can no longer keep at its normal deceleration: brake hard
        v = self.state.v
        late = v * v / (2 * self.params.acceleration) > self.stop - self.sigma + OVERSHOOT
        brake |= late & (v > STILL)
        before = self.state
        command = track(before, ref, self.params, brake, self.charging)
        if self.frozen.any():  # paused or stalled: no spin on the spot either
            command = replace(command, omega=np.where(self.frozen, 0.0, command.omega))
        self.state = step(before, command, dt, self.params)
        self.t = self.options.start + (self.ticks + 1) * self.options.dt
        self.ticks += 1
        moved = self.state.odometer - before.odometer
        travelling = ~np.isin(self.kind, (IDLE, int(Kind.WAIT), int(Kind.SPIN)))
        along = np.clip(self._project(), self.sigma, self.plen)  # never back: progress is kept
        self.sigma = np.where(travelling, along, self.sigma)
        self._measure(brake, moved, obstacles)
        self._scan()
        for i in np.flatnonzero((self.behind >= 0) & (self.sigma >= self.release)).tolist():
            self._release(i)
        for i in np.flatnonzero(aborting & (self.state.v < 1e-3)).tolist():
            self._start_detour(i)
        spun = (self.kind == int(Kind.SPIN)) & (np.abs(wrap(self.state.yaw - self.spin_to)) < SPUN)
        done = travelling & (self.plen - self.sigma < DONE) & ~aborting
        done &= (self.kind != int(Kind.STOP)) | (self.state.v < STILL)  # a stop ends standing
        full = self.charging & (self.state.charge_wh >= self.charge_to)
        dwelt = (self.kind == int(Kind.WAIT)) & ((self.until <= self.t + 1e-9) | full)
        for i in np.flatnonzero(done | spun | dwelt).tolist():
            self._advance(i)
        self._messages()
        if self.link.feedback_due(self.t):
            st = self.state
            x, y, yaw, v = (np.round(a, 3).tolist() for a in (st.x, st.y, st.yaw, st.v))
            for i in range(self.n):
                self.link.send("pose", {"agv": i, "t": round(self.t, 3), "x": x[i], "y": y[i],
                                        "yaw": yaw[i], "v": v[i]})  # fmt: skip

    def _messages(self) -> None:
        """The link's side of the zone protocol: grants given since the last call are sent
        (and looked at again when they arrive), releases that reached the twin are applied."""
        link, r = self.link, self.reservations
        for i, v in r.granted:
            if link.crosses("grant"):
                link.send("grant", {"agv": i, "zone": self._zone_of(v)})
            link.granted(self.t, i)
        r.granted.clear()
        for i in link.seen(self.t):
            self.dirty[i] = True
        for i, v in link.arrived(self.t):
            self._released(i, v)

    def _scan(self) -> None:
        """Every sensor period, each AGV scans the true floor (the twin fuses the scans)."""
        sensor, world = self.setup.sensor, self.truth
        if sensor is None or world is None or self.t + 1e-9 < self.next_scan:
            return
        s, r = self.state, self.params.footprint_radius
        rows, cols = world.pixel(s.x, s.y)
        ranges = scan(world.occupied(s.x, s.y, r), rows, cols, s.yaw, world.resolution, sensor,
                      start=r + 2 * world.resolution)  # fmt: skip
        self.scans.append(RangeScan(self.t, s.x.copy(), s.y.copy(), s.yaw.copy(), ranges))
        self.next_scan += sensor.period

    def _measure(
        self, brake: NDArray[np.bool_], moved: NDArray[np.float64], obstacles: Discs | None
    ) -> None:
        m = self.metrics
        m.safety_stops += int((brake & ~self.braking).sum())
        self.braking = brake
        touching = contacts(self.state, self.params)
        m.collisions += max(0, touching - self.in_contact)
        self.in_contact = touching
        if obstacles is not None:
            touching = obstacle_contacts(self.state, self.params, obstacles)
            m.obstacle_contacts += max(0, touching - self.touching_obstacles)
            self.touching_obstacles = touching
        m.min_soc = min(m.min_soc, float(self.state.charge_wh.min()) / self.params.battery_wh)
        # Stuck: an AGV with a route that does not move (it waits for a zone for ever), or
        # one with a mission whose plan does not get it nearer its station (a livelock).
        busy = (self.pending > 0) | ~np.isin(self.kind, (IDLE, int(Kind.WAIT)))
        moving = (moved > 1e-4) | (self.kind == int(Kind.SPIN)) | ~busy
        self.last_progress = np.where(moving, self.t, self.last_progress)
        after = self.options.deadlock_after
        stuck = self.t - self.last_progress > after
        stuck |= self.working & (self.t - self.nearer_at > after)
        m.deadlocks += int((stuck & ~self.stuck).sum())
        self.stuck = stuck
        a = np.floor(-self.state.y / self.size).astype(np.int64)
        b = np.floor(self.state.x / self.size).astype(np.int64)
        rows, cols = self.setup.graph.shape
        inside = (a >= 0) & (a < rows) & (b >= 0) & (b < cols)
        np.add.at(self.occupancy, a[inside] * cols + b[inside], self.options.dt)
        self._record()

    def _record(self) -> None:
        every = self.options.record_every
        if every is not None and self.t + 1e-9 >= self.next_record:
            s = self.state
            frame = [np.full(self.n, self.t), np.arange(self.n), s.x, s.y, s.yaw, s.v, s.charge_wh]
            self.recorded.append(np.stack(frame, axis=1))
            self.next_record += every

    def run(self, progress: Progress | None = None) -> Metrics:
        """Run for the options' duration; ``progress(t)`` is called now and then."""
        total = round((self.options.duration - self.options.start) / self.options.dt)
        report = max(1, round(1.0 / self.options.dt))
        if self.ticks == 0:
            self._record()  # the start
        while self.ticks < total:
            self.tick()
            if progress is not None and self.ticks % report == 0:
                progress(self.t)
        return self.metrics
