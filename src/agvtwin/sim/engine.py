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

The layers are parts of their own: the second control layer is :mod:`agvtwin.control` (steps
1 and 2, and the zones the twin closes), the simulated vehicles' first layer and physical state
:mod:`~agvtwin.sim.first_layer` (step 3); they meet through the runtime's interface (routes,
grants and cuts out, reports in). This module wires them up and runs the tick (step 4 and the
order of it all).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from agvtwin.control.runtime import Control
from agvtwin.maneuver.machine import Kind
from agvtwin.maneuver.trajectory import wrap
from agvtwin.physical.control import track
from agvtwin.physical.model import FleetState, step
from agvtwin.physical.safety import Discs, contacts, obstacle_contacts, safety_stops
from agvtwin.physical.sensor import RangeScan, scan
from agvtwin.planning.lattice import Lattice
from agvtwin.sim.first_layer import FirstLayer
from agvtwin.sim.link import Link
from agvtwin.sim.state import (
    DONE,
    IDLE,
    OVERSHOOT,
    SIM_PLANNERS,
    SPUN,
    STILL,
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


class Simulation:
    """A deterministic fixed-step simulation of planner, maneuvers and physics.

    Attributes:
        control: the second control layer (:class:`~agvtwin.control.runtime.Control`).
        fleet: the simulated vehicles' first layer and physical state.
    """

    def __init__(self, setup: Setup, options: SimOptions = SimOptions()) -> None:
        self.setup, self.options = setup, options
        self.params = setup.params
        self.metrics = Metrics()
        self.control = Control(
            setup.graph, setup.stations, setup.starts, setup.missions, setup.params.max_speed,
            options.control, self.metrics,
        )  # fmt: skip
        self.link = Link(options.link, options.start)
        self.fleet = FirstLayer(self.control, setup, options, self.link, self.metrics)
        self.control.attach(self.fleet)
        self.lattice: Lattice = self.control.lattice
        self.size = self.control.size
        self.cols = self.control.cols
        n = self.n = self.control.n
        self.scans: list[RangeScan] = []
        self.next_scan = options.start
        self.truth = setup.world
        if self.truth is not None:
            self.truth.attach(self.lattice, self.size, self.cols)
        self.touching_obstacles = 0
        self.ticks = 0
        self.last_progress = np.full(n, options.start)
        self.stuck = np.zeros(n, dtype=np.bool_)
        self.braking = np.zeros(n, dtype=np.bool_)
        self.in_contact = 0
        self.occupancy = np.zeros(setup.graph.n_zones)
        self.recorded: list[NDArray[np.float64]] = []
        self.next_record = options.start

    @property
    def t(self) -> float:
        """The clock, seconds."""
        return self.control.t

    @property
    def state(self) -> FleetState:
        """The fleet's physical state."""
        return self.fleet.state

    def world(
        self, x: NDArray[np.float64], y: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """World coordinates of grid-frame points."""
        return self.setup.graph.geometry.corner.apply(x, y)

    def close_zones(self, closed: NDArray[np.bool_]) -> list[int]:
        """Close exactly the zone vertices ``closed`` to AGVs, and open the others
        (:meth:`Control.close_zones`); returns the AGVs replanned. Each gets an order update
        over the link: its route as it is now."""
        hit = self.control.close_zones(closed)
        if self.link.crosses("order"):
            for i in hit:
                route = self.control.route[i]
                nodes = [self.control.zone_of(e) for e in route if isinstance(e, int)]
                self.link.send("order", {"agv": i, "cut": True, "nodes": nodes})
        return hit

    def tick(self) -> None:
        """Advance the whole stack by one time step."""
        c, f = self.control, self.fleet
        self._messages()
        c.step(self.t)
        if self.link.crosses("order"):
            for i, nodes in c.take_orders().items():
                self.link.send("order", {"agv": i, "nodes": nodes})
        for i in np.flatnonzero(f.kind == IDLE).tolist():
            if c.route[i]:
                f.advance(i)
        self._messages()
        first_in_twin = self.link.options.first_in_twin
        for i in np.flatnonzero(c.dirty).tolist():
            f.look(i)
            if first_in_twin:
                f.send_trajectory(i)
        c.dirty[:] = False
        dt = self.options.dt
        obstacles = None
        if self.truth is not None:
            s = f.state
            head = c.reservations.head
            self.truth.tick(self.t, dt, s.x, s.y, self.params.footprint_radius, head)
            obstacles = self.truth.discs()
        ref = f.reference()
        brake = safety_stops(f.state, ref.v, self.params, dt, ref.curvature, obstacles)
        # belt and braces: whatever the profile says, no AGV reaches into a zone it does not hold
        ahead = np.maximum(f.exit, 0)
        held = f.seen(f.ids, ahead)  # as the AGV knows it: the grant has arrived
        brake |= (f.exit >= 0) & ~held & (f.sigma >= f.need)
        aborting = (f.cut_at >= 0) & ~f.detouring
        brake |= aborting | f.frozen
        # a stop point the AGV can no longer keep at its normal deceleration: brake hard
        v = f.state.v
        late = v * v / (2 * self.params.acceleration) > f.stop - f.sigma + OVERSHOOT
        brake |= late & (v > STILL)
        before = f.state
        command = track(before, ref, self.params, brake, c.charging)
        if f.frozen.any():  # paused or stalled: no spin on the spot either
            command = replace(command, omega=np.where(f.frozen, 0.0, command.omega))
        f.state = step(before, command, dt, self.params)
        c.t = self.options.start + (self.ticks + 1) * self.options.dt
        self.ticks += 1
        moved = f.state.odometer - before.odometer
        travelling = ~np.isin(f.kind, (IDLE, int(Kind.WAIT), int(Kind.SPIN)))
        along = np.clip(f.project(), f.sigma, f.plen)  # never back: progress is kept
        f.sigma = np.where(travelling, along, f.sigma)
        self._measure(brake, moved, obstacles)
        self._scan()
        for i in np.flatnonzero((f.behind >= 0) & (f.sigma >= f.release)).tolist():
            f.release_behind(i)
        for i in np.flatnonzero(aborting & (f.state.v < 1e-3)).tolist():
            f.start_detour(i)
        spun = (f.kind == int(Kind.SPIN)) & (np.abs(wrap(f.state.yaw - f.spin_to)) < SPUN)
        done = travelling & (f.plen - f.sigma < DONE) & ~aborting
        done &= (f.kind != int(Kind.STOP)) | (f.state.v < STILL)  # a stop ends standing
        full = c.charging & (f.state.charge_wh >= c.charge_to)
        dwelt = (f.kind == int(Kind.WAIT)) & ((f.until <= self.t + 1e-9) | full)
        for i in np.flatnonzero(done | spun | dwelt).tolist():
            f.advance(i)
        self._messages()
        if self.link.feedback_due(self.t):
            st = f.state
            x, y, yaw, v = (np.round(a, 3).tolist() for a in (st.x, st.y, st.yaw, st.v))
            for i in range(self.n):
                self.link.send("pose", {"agv": i, "t": round(self.t, 3), "x": x[i], "y": y[i],
                                        "yaw": yaw[i], "v": v[i]})  # fmt: skip

    def _messages(self) -> None:
        """The link's side of the zone protocol: grants given since the last call are sent
        (and looked at again when they arrive), releases that reached the twin are applied."""
        link, r = self.link, self.control.reservations
        for i, v in r.granted:
            if link.crosses("grant"):
                link.send("grant", {"agv": i, "zone": self.control.zone_of(v)})
            link.granted(self.t, i)
        r.granted.clear()
        for i in link.seen(self.t):
            self.control.dirty[i] = True
        for i, v in link.arrived(self.t):
            self.fleet.release_reached(i, v)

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
        c, kind = self.control, self.fleet.kind
        busy = (c.pending > 0) | ~np.isin(kind, (IDLE, int(Kind.WAIT)))
        moving = (moved > 1e-4) | (kind == int(Kind.SPIN)) | ~busy
        self.last_progress = np.where(moving, self.t, self.last_progress)
        after = self.options.deadlock_after
        stuck = self.t - self.last_progress > after
        stuck |= c.working & (self.t - c.nearer_at > after)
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
