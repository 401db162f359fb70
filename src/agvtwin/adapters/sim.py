"""The in-process simulator behind the :class:`~agvtwin.adapters.protocol.VehicleAdapter`
protocol (openTCS calls its equivalent the "loopback" driver).

It runs a :class:`~agvtwin.sim.engine.Simulation` and speaks for its AGVs as real ones would:
each reports its state every ``state_interval`` seconds (VDA 5050 asks for at least one state
every 30 s; vehicles usually send one a second), with its planned path when that changed; what
the fleet did in between (missions given and delivered, charging) comes as events with the
time it happened. Faults can be injected, to try the twin's fault detection: a *silent* AGV
stops reporting (what it did meanwhile reaches the twin when it is heard again, as a real AGV
resends its state), a *stalled* one stops moving.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, replace

import numpy as np

from agvtwin.control.words import Mission, Notice
from agvtwin.errors import ParameterError
from agvtwin.maneuver.trajectory import wrap
from agvtwin.physical.sensor import RangeScan
from agvtwin.sim.engine import Simulation
from agvtwin.twin.events import (
    ChargingStarted,
    ChargingStopped,
    Event,
    MissionAssigned,
    MissionFinished,
    MissionWithdrawn,
    PathPlanned,
    StateReported,
    Zone,
)
from agvtwin.twin.vehicles import MissionInfo, Pose

FAULT_KINDS = ("silent", "stall")
MANUFACTURER = "agvtwin"
"""The simulated AGVs' manufacturer (``agv-sim``'s too): each is ``agvtwin`` with its name as
serial number, as the same scenario's AGVs are when ``agv-sim`` runs them over VDA 5050."""


@dataclass(frozen=True)
class InjectedFault:
    """AGV ``agv`` (index) is ``kind`` (one of :data:`FAULT_KINDS`) from ``at`` for
    ``seconds``."""

    agv: int
    at: float
    seconds: float
    kind: str = "silent"

    def __post_init__(self) -> None:
        if self.kind not in FAULT_KINDS:
            raise ParameterError(f"unknown fault {self.kind!r}; choose {', '.join(FAULT_KINDS)}")

    def active(self, t: float) -> bool:
        """Whether the fault is on at time ``t``."""
        return self.at <= t < self.at + self.seconds


class SimAdapter:
    """The simulated fleet, reached like a real one.

    Args:
        sim: the simulation to run.
        state_interval: seconds between each AGV's state reports.
        faults: faults to inject.
    """

    def __init__(
        self, sim: Simulation, state_interval: float = 1.0, faults: Sequence[InjectedFault] = ()
    ) -> None:
        if not state_interval > 0:
            raise ParameterError(f"the state interval must be > 0 s, got {state_interval}")
        for f in faults:
            if not 0 <= f.agv < sim.n:
                raise ParameterError(f"an injected fault names AGV {f.agv}, but there are {sim.n}")
        self.sim = sim
        self.state_interval = state_interval
        self.faults = list(faults)
        self._names = [f"agv-{i + 1}" for i in range(sim.n)]
        self._index = {name: i for i, name in enumerate(self._names)}
        self._next_report = sim.t
        self._outbox: list[Event] = []
        self._paths: list[tuple[Zone, ...]] = [() for _ in range(sim.n)]
        self._held: list[list[Event]] = [[] for _ in range(sim.n)]
        self._paused: set[int] = set()
        self._carried: dict[int, tuple[str, float | None]] = {}  # mission -> AGV, delivered
        self._report()

    @property
    def names(self) -> Sequence[str]:
        """``agv-1``, ``agv-2``, ... in the simulation's order."""
        return self._names

    @property
    def now(self) -> float:
        """The simulation's clock."""
        return self.sim.t

    def advance(self, until: float) -> None:
        """Run the simulation up to ``until``, reporting as the AGVs would."""
        sim = self.sim
        while sim.t < until - 1e-9:
            stalled = [f.agv for f in self.faults if f.kind == "stall" and f.active(sim.t)]
            sim.fleet.frozen[:] = False
            sim.fleet.frozen[stalled] = True
            sim.fleet.frozen[sorted(self._paused)] = True
            sim.tick()
            self._notices()
            if sim.t + 1e-9 >= self._next_report:
                self._report()

    def take_in(self) -> None:
        """Nothing: the simulated AGVs report as the simulation advances."""

    def poll(self) -> list[Event]:
        """The events since the last poll, in time order."""
        out, self._outbox = self._outbox, []
        out.sort(key=lambda e: e.t)  # stable: the order within one time stays
        return out

    def scans(self) -> list[RangeScan]:
        """The range scans since the last call."""
        out, self.sim.scans = self.sim.scans, []
        return out

    def close_zones(self, zones: set[Zone]) -> list[str]:
        """Close exactly these zones; the AGVs replanned."""
        sim = self.sim
        closed = np.zeros(sim.lattice.n_vertices, dtype=np.bool_)
        cols = sim.cols
        for a, b in zones:
            v = sim.lattice.vertex_of_zone[a * cols + b]
            if v >= 0:
                closed[v] = True
        replanned = [self._names[i] for i in sim.close_zones(closed)]
        self._path_reports(sim.t, sim.control.ways())  # the new plans at once: made just now
        return replanned

    def send_to_charger(self, agv: str, charger: str, until_wh: float, seconds: float) -> None:
        """Send an AGV to charge."""
        self.sim.control.send_to_charger(self._agv(agv), charger, until_wh, seconds)

    def hold_back(self, agv: str, held: bool) -> None:
        """No new missions for this AGV (or again)."""
        self.sim.control.hold_back(self._agv(agv), held)

    def resolve(self, agv: str) -> None:
        """An escape for this AGV at the next plan step."""
        self.sim.control.unstick(self._agv(agv))

    def pause(self, agv: str, paused: bool) -> None:
        """Stop an AGV where it is (it brakes), or let it go on."""
        i = self._agv(agv)
        if paused:
            self._paused.add(i)
        else:
            self._paused.discard(i)

    def add_mission(self, origin: str, destination: str) -> int:
        """A new mission, released now."""
        return self.sim.control.add_mission(origin, destination).id

    def missions(self) -> list[MissionInfo]:
        """The missions released so far."""
        return mission_infos(self.sim.control.by_id, self._carried, self.sim.t)

    def poses(self) -> list[Pose]:
        """Every AGV's pose now, in the world frame."""
        sim = self.sim
        s = sim.state
        x, y = sim.world(s.x, s.y)
        yaw = wrap(s.yaw + sim.setup.graph.geometry.corner.yaw)
        return [
            Pose(name, float(x[i]), float(y[i]), float(yaw[i]), float(s.v[i]))
            for i, name in enumerate(self._names)
        ]

    def identity(self, agv: str) -> tuple[str | None, str]:
        """:data:`MANUFACTURER` and the AGV's name as serial number."""
        self._agv(agv)
        return MANUFACTURER, agv

    def silent_after(self, agv: str) -> float | None:
        """The twin's limit: every simulated AGV reports at the scenario's state interval."""
        return None

    def waiting(self) -> list[tuple[str, Zone, Zone]]:
        """The paper planner's waiting AGVs, waiting zones and collision areas."""
        sim = self.sim
        waits = getattr(sim.control.planner, "waits", {})
        zone = sim.lattice.zone_of_vertex
        cols = sim.cols
        return [
            (self._names[i], divmod(int(zone[w]), cols), divmod(int(zone[c]), cols))
            for i, (w, c) in sorted(waits.items())
        ]

    def _agv(self, name: str) -> int:
        if name not in self._index:
            raise ParameterError(f"unknown AGV {name!r}; the fleet is {', '.join(self._names)}")
        return self._index[name]

    def _notices(self) -> None:
        sim = self.sim
        for i, held in enumerate(self._held):  # heard again: what happened meanwhile, first
            if held and not self._silent(i, sim.t):
                self._outbox.extend(replace(e, t=sim.t) for e in held)
                self._held[i] = []
        for n in sim.control.notices:
            event = notice_event(n, self._names[n.agv], self._carried)
            if event is None:
                continue
            if self._silent(n.agv, n.t):  # not lost: it tells when it is heard again
                self._held[n.agv].append(event)
            else:
                self._outbox.append(event)
        sim.control.notices.clear()

    def _silent(self, i: int, t: float) -> bool:
        return any(f.agv == i and f.kind == "silent" and f.active(t) for f in self.faults)

    def _report(self) -> None:
        sim, t = self.sim, self.sim.t
        s = sim.state
        x, y = sim.world(s.x, s.y)
        yaw = wrap(s.yaw + sim.setup.graph.geometry.corner.yaw)
        cols = sim.cols
        ways = sim.control.ways()
        for i, name in enumerate(self._names):
            if self._silent(i, t):
                continue
            a, b = divmod(int(sim.lattice.zone_of_vertex[sim.fleet.zone[i]]), cols)
            report = StateReported(
                t, name, float(x[i]), float(y[i]), float(yaw[i]), float(s.v[i]),
                float(s.charge_wh[i]), float(s.odometer[i]), (a, b),
                sim.control.released(i, ways[i]),
            )  # fmt: skip
            self._outbox.append(report)
            sim.link.send("state", asdict(report))
        self._path_reports(t, ways)
        self._next_report = t + self.state_interval

    def _path_reports(self, t: float, ways: list[list[int]]) -> None:
        """A :class:`PathPlanned` for each AGV whose way changed since the last one."""
        sim, cols = self.sim, self.sim.cols
        for i, name in enumerate(self._names):
            if self._silent(i, t):
                continue
            zones = sim.lattice.zone_of_vertex[np.array(ways[i])]
            path = tuple((int(z) // cols, int(z) % cols) for z in zones)
            if path != self._paths[i]:
                self._paths[i] = path
                self._outbox.append(PathPlanned(t, name, path))


def notice_event(
    n: Notice, name: str, carried: dict[int, tuple[str, float | None]]
) -> Event | None:
    """The twin event of a second-layer notice about AGV ``name`` (None: the twin asked for
    it and knows); ``carried`` (mission -> AGV, delivered) is kept up to date."""
    if n.what == "assigned":
        carried[int(n.value or 0)] = (name, None)
        return MissionAssigned(n.t, name, int(n.value or 0))
    if n.what == "delivered":
        carried[int(n.value or 0)] = (name, n.t)
        return MissionFinished(n.t, name, int(n.value or 0))
    if n.what == "withdrawn":  # back in line, to be given again
        carried.pop(int(n.value or 0), None)
        return MissionWithdrawn(n.t, name, int(n.value or 0))
    if n.what == "charging":
        return ChargingStarted(n.t, name, str(n.value))
    if n.what == "charged":
        return ChargingStopped(n.t, name)
    return None  # "replanned"


def mission_infos(
    by_id: Mapping[int, Mission], carried: Mapping[int, tuple[str, float | None]], t: float
) -> list[MissionInfo]:
    """The missions released by time ``t``, in release order, with who carries them."""
    out = []
    for m in sorted(by_id.values(), key=lambda m: (m.release, m.id)):
        if m.release > t + 1e-9:
            continue
        agv, done = carried.get(m.id, (None, None))
        status = "waiting" if agv is None else "assigned" if done is None else "delivered"
        out.append(MissionInfo(m.id, m.origin, m.destination, m.release, status, agv, done))
    return out
