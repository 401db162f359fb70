"""The second control layer at run time: missions to AGVs, the lifelong planner's steps onto
routes and zone queues, turns for dead ends and stations, parking, charging errands, closed
zones, and the way each AGV is shown to take.

:class:`Control` has one interface to the layer below it, whether the vehicles are simulated
(:mod:`agvtwin.sim`) or real (:mod:`agvtwin.control.master`, for VDA 5050):

- **out**: each AGV's *route* (:attr:`Control.route`: zones to enter and station visits, in
  order, appended as the plan goes on; the vehicles' side takes them from the front), the
  *grants* (:attr:`Control.reservations`: an AGV may enter a zone when it heads its queue), the
  *cuts* (:meth:`Control.close_zones` returns the AGVs replanned) and :attr:`Control.notices`;
- **in**: the vehicles' reports, zones left (:meth:`Control.left`), visits done
  (:meth:`Control.charging_began`, :meth:`Control.charged`, :meth:`Control.delivered`),
  the clock (:meth:`Control.step`), and the twin's and operator's requests (missions,
  closures, charging errands, holds);
- what it asks of the vehicles' side: :class:`~agvtwin.control.words.Vehicles`.
"""

from __future__ import annotations

import math
import time
from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from agvtwin.control.places import holding_place, parking_spot, staging_place
from agvtwin.control.reservations import Reservations
from agvtwin.control.traffic import break_cycles, parking_zones, passable_round, traffic_flow
from agvtwin.control.words import Dwell, Metrics, Mission, Notice, Vehicles
from agvtwin.errors import ParameterError
from agvtwin.floor.graph import FloorGraph
from agvtwin.planning.admission import GO, NEXT, admit, has_room, load, stay_put
from agvtwin.planning.escape import Escape
from agvtwin.planning.lattice import UNREACHABLE, Lattice, bfs_distances, lattice_of
from agvtwin.planning.lifelong import (
    MOVE_WAIT,
    DistanceTables,
    EpibtPlanner,
    Goals,
    PaperPlanner,
)
from agvtwin.planning.topology import dead_ends

PLAN_PERIOD = 1.0
"""Plan steps at most this often, in the time an AGV takes to cross a zone at full speed."""
PLAN_DEPTH = 3
"""Steps per EPIBT operation: 125 moves-and-waits strings in the 4-neighbour model (depth 4
would be 625, five times the planning time for little gain)."""
STALL_STEPS = 8
"""Plan steps without getting nearer its station after which an AGV gets an escape (plan
steps are slower than LoRR steps: each waits for the fleet to drive one zone)."""
ESCAPES = 4
"""Escapes that may run at once in different parts of the floor (LoRR runs one)."""
FLOW_STEPS = 10
"""Steps further an idle AGV rather drives to park out of the busiest way (the zones the
missions' shortest ways cross most). Only idle AGVs: one waiting its turn waits on its way
(also sent off the busy ways, 20 AGVs on the AWS warehouse at 2.5x missions moved 100
missions an hour instead of 132)."""
DISPATCH_SLACK = 4
"""Zones further than the nearest free AGV that another may stand and still take a mission,
when it has been idle longer: with idle AGVs parked off the busy ways, the nearest was always
one of those just done, and one parked further off never got work again."""
PLANNERS = ("epibt", "paper")
"""Planners the second layer can drive (both plan on the 4-neighbour model: turns are part of
the first layer's maneuvers, not steps of their own)."""


@dataclass(frozen=True)
class ControlOptions:
    """How the second layer plans.

    Attributes:
        planner: one of :data:`PLANNERS`.
        seed: seed of the planner.
        dwell: seconds an AGV stays at a station to load or unload.
        max_ahead: zones the planned positions may run ahead of an AGV.
        start: the clock at the start (a run that goes on from an earlier one).
        background: plan in a worker thread, on a copy of the planned positions, while the
            runtime goes on taking reports and granting zones (a real fleet runs in real
            time); a step is applied at the next :meth:`Control.step` after it is done, and
            dropped when the fleet's plan changed meanwhile. Off, a step is planned and
            applied at once: a run is the same for the same seed (the simulation).
    """

    planner: str = "epibt"
    seed: int = 0
    dwell: float = 10.0
    max_ahead: int = 6
    start: float = 0.0
    background: bool = False


def _step_of(
    planner: EpibtPlanner | PaperPlanner, front: NDArray[np.int32], goals: Goals
) -> tuple[NDArray[np.int8], list[Escape]]:
    """One plan step (in the worker, or at once): each AGV's move, and the rescue to put on
    the routes whole, if one started (EPIBT)."""
    actions = planner.step(front, np.zeros(front.size, dtype=np.int64), goals)
    committed = list(planner.committed) if isinstance(planner, EpibtPlanner) else []
    return actions, committed


@dataclass
class _Asked:
    """A plan step handed to the worker: the planner and planned positions it started from."""

    planner: EpibtPlanner | PaperPlanner
    front: NDArray[np.int32]
    absent: NDArray[np.bool_]
    answer: Future[tuple[NDArray[np.int8], list[Escape]]]
    t0: float


class Control:
    """The second control layer of one fleet on one floor.

    Args:
        graph: the floor's zone graph.
        stations: zone ``(a, b)`` of each named station.
        starts: zone ``(a, b)`` each AGV stands in at the start.
        missions: the missions, in any order (released by their release times).
        max_speed: the AGVs' top speed, m/s (plan steps come as often as they cross a zone).
        options: how it plans.
        metrics: where it counts missions, plan steps and closures (shared with the fleet).

    Raises:
        ParameterError: for stations or starts outside the free zones, two AGVs in one zone,
            missions between unknown or unconnected stations.
    """

    def __init__(
        self,
        graph: FloorGraph,
        stations: dict[str, tuple[int, int]],
        starts: list[tuple[int, int]],
        missions: list[Mission],
        max_speed: float,
        options: ControlOptions = ControlOptions(),
        metrics: Metrics | None = None,
    ) -> None:
        self.graph, self.options = graph, options
        self.metrics = Metrics() if metrics is None else metrics
        self.lattice: Lattice = lattice_of(graph)
        self.size = graph.geometry.zone_size
        self.cols = graph.shape[1]
        self.period = PLAN_PERIOD * self.size / max_speed
        n = len(starts)
        self.n = n
        self.stations = {name: self._vertex(z, f"station {name}") for name, z in stations.items()}
        self.starts = np.array(
            [self._vertex(z, f"AGV {i} start") for i, z in enumerate(starts)], dtype=np.int32
        )
        if len(set(self.starts.tolist())) < n:
            raise ParameterError("two AGVs start in the same zone: give every AGV its own zone")
        for m in missions:
            for name in (m.origin, m.destination):
                if name not in self.stations:
                    raise ParameterError(f"mission {m.id} names an unknown station {name!r}")
        self.tables = DistanceTables(self.lattice)
        for a, b in sorted({(m.origin, m.destination) for m in missions}):
            if self.tables.row(self.stations[b])[self.stations[a]] >= UNREACHABLE:
                raise ParameterError(
                    f"missions go from station {a!r} to {b!r}, which no way connects on this floor"
                )
        self.vehicles: Vehicles | None = None
        self.blocked = np.zeros(self.lattice.n_vertices, dtype=np.bool_)
        """Zones closed to AGVs (by the twin, from a new map, or by an operator)."""
        self.plan_lattice = self.lattice
        """What the second layer plans on: the floor without the edges into closed zones."""
        self.planner = self._make_planner()
        self.front = self.starts.copy()
        """Where each AGV's plan stands: the zone its route ends in."""
        self.mission: list[Mission | None] = [None] * n
        self.working = np.zeros(n, dtype=np.bool_)  # holds a mission (at the planned level)
        self.phase = np.zeros(n, dtype=np.int64)  # 0: to the origin, 1: to the destination
        self.waiting: deque[Mission] = deque()
        self.park = np.full(n, -1, dtype=np.int64)  # each idle AGV's parking zone (-1: none)
        self.claimed: set[int] = set()
        self.ends = dead_ends(self.lattice.nbr)
        self.asking = np.full(n, -1, dtype=np.int32)  # the target each AGV asks to head for
        self.since = np.zeros(n)  # since when (turns go in this order)
        self.admitted = np.zeros(n, dtype=np.bool_)  # it may head for it (else it holds)
        self.turn = np.full(n, GO, dtype=np.int8)  # GO, NEXT (first in line) or HOLD
        self._to_mouth: dict[int, NDArray[np.int64]] = {}  # distances to a dead end's mouth
        self.aside = passable_round(self.lattice.nbr)  # where a waiting AGV blocks no passage
        self.can_park = parking_zones(
            self.lattice, list(self.stations.values()), self.ends, self.aside
        )
        self.in_the_open = self.ends.part < 0  # outside dead ends, off their mouths, no station
        self.in_the_open[self.ends.mouth] = False
        self.in_the_open[list(self.stations.values())] = False
        self.waits_for = np.full(n, -1, dtype=np.int32)  # the dead end a NEXT AGV waits for
        trips: dict[tuple[int, int], int] = {}
        for m in missions:
            key = (self.stations[m.origin], self.stations[m.destination])
            trips[key] = trips.get(key, 0) + 1
        flow = traffic_flow(self.lattice.nbr, {b: self.tables.row(b) for _, b in trips}, trips)
        self.in_the_way = np.rint(FLOW_STEPS * flow / max(flow.max(), 1.0)).astype(np.int64)
        # steps a parking zone counts as further away for the traffic that crosses it
        self.hold = np.full(n, -1, dtype=np.int64)  # where a held AGV waits its turn (-1: none)
        self.future: deque[Mission] = deque(sorted(missions, key=lambda m: m.release))
        self.by_id = {m.id: m for m in missions}
        self.next_plan = options.start
        self.errand = np.full(n, -1, dtype=np.int64)  # the charger each AGV is sent to, -1
        self.errand_name: list[str | None] = [None] * n
        self.errand_planned = np.zeros(n, dtype=np.bool_)  # its visit is on the route
        self.charge_to = np.zeros(n)  # Wh at which it leaves the charger
        self.charge_for = np.zeros(n)  # seconds it stays at most
        self.charging = np.zeros(n, dtype=np.bool_)  # standing on a charger, charging
        self.reserved = np.zeros(n, dtype=np.bool_)  # to get no new mission (e.g. low battery)
        self.unfit: dict[int, frozenset[str]] = {}  # stations an AGV cannot serve (keep_from)
        self.absent = np.zeros(n, dtype=np.bool_)
        """AGVs the second layer cannot reach (a lost connection): they stay where they are,
        get no missions, and the others are planned round them."""
        self.notices: list[Notice] = []
        self.route: list[deque[int | Dwell]] = [deque() for _ in range(n)]
        """Each AGV's planned steps the vehicles' side has not taken yet."""
        self.pending = np.zeros(n, dtype=np.int64)
        """Zone entries planned for each AGV and not yet taken in (by the simulated first
        layer) or driven (by a vehicle that reports): plans run at most ``max_ahead`` ahead."""
        self.dirty = np.ones(n, dtype=np.bool_)
        """AGVs whose route or grants changed: the vehicles' side looks at them again (and
        clears the flags)."""
        self.orders: dict[int, list[object]] = {}
        """What the last plan step appended to each AGV's route, as an order says it."""
        self.aim = np.full(n, -1, dtype=np.int64)  # each AGV's planned target ...
        self.best = np.zeros(n, dtype=np.int64)  # ... the nearest its plan got to it ...
        self.nearer_at = np.full(n, options.start)  # ... and when
        self._ways: dict[int, tuple[tuple[object, ...], list[int]]] = {}
        self._unstuck: set[int] = set()  # AGVs to unstick before the next plan step
        self._worker: ThreadPoolExecutor | None = None
        self._asked: _Asked | None = None  # the plan step the worker is at
        self.dropped = 0
        """Plan steps the worker finished too late: the fleet had moved on (dropped)."""
        self.t = options.start
        self.reservations = Reservations(self.lattice.n_vertices, lambda: self.t)
        for i, v in enumerate(self.starts.tolist()):
            self.reservations.seed(i, v)

    def attach(self, vehicles: Vehicles) -> None:
        """Connect the layer below (before the first :meth:`step`)."""
        self.vehicles = vehicles

    @property
    def _below(self) -> Vehicles:
        assert self.vehicles is not None, "Control.attach the vehicles before running"
        return self.vehicles

    # geometry ----------------------------------------------------------------------------------

    def _vertex(self, zone: tuple[int, int], what: str) -> int:
        a, b = zone
        rows, cols = self.graph.shape
        if not (0 <= a < rows and 0 <= b < cols) or self.lattice.vertex_of_zone[a * cols + b] < 0:
            raise ParameterError(f"{what} is in zone {tuple(zone)}, which is not a free zone")
        return int(self.lattice.vertex_of_zone[a * cols + b])

    def zone_of(self, v: int) -> list[int]:
        """Zone ``[row, column]`` of vertex v (as messages name it)."""
        a, b = divmod(int(self.lattice.zone_of_vertex[v]), self.cols)
        return [a, b]

    # the clock ---------------------------------------------------------------------------------

    def step(self, t: float) -> None:
        """Release and give out missions, and plan a step when one is due, at time ``t``
        (with :attr:`ControlOptions.background`: apply the plan step the worker finished, if
        it did, and hand it the next one)."""
        self.t = t
        self._dispatch()
        if self._asked is not None:
            if not self._asked.answer.done():
                return  # the worker is still at it: the fleet goes on with what it has
            self._answered()
        if self._plan_due():
            self._plan()

    @property
    def planning(self) -> bool:
        """Whether a plan step is with the worker (or done and not yet applied)."""
        return self._asked is not None

    def settle(self, timeout: float | None = None) -> None:
        """Wait until the worker has done the plan step it is at (it is applied at the next
        :meth:`step`)."""
        if self._asked is not None:
            self._asked.answer.result(timeout)

    def close(self) -> None:
        """Stop the planning worker (if one runs); a plan step it is at is dropped."""
        if self._worker is not None:
            self._worker.shutdown(wait=True, cancel_futures=True)
            self._worker = None
        self._asked = None

    def _make_planner(self) -> EpibtPlanner | PaperPlanner:
        """A planner on :attr:`plan_lattice` (made anew when zones close or open). One that
        plans in the worker has distance tables of its own: the runtime reads its tables
        meanwhile, and a pool row one thread fills may be one the other is reading."""
        options, n = self.options, self.n
        tables = DistanceTables(self.plan_lattice) if options.background else self.tables
        if options.planner == "epibt":
            # no clock (think=inf, 3 sweeps): the same plans on any machine
            planner = EpibtPlanner(
                self.plan_lattice, n, model="mapf", depth=PLAN_DEPTH, seed=options.seed,
                tables=tables, think=math.inf, sweeps=3, acyclic=True, commit=True, lns=False,
            )  # fmt: skip
            planner.STALL = STALL_STEPS
            planner.ESCAPES = ESCAPES
            # waiting costs a real AGV nothing, a move back and forth a stop, a spin and a
            # start: AGVs wait for their way to open instead of shuttling (unlike on LoRR)
            planner.RESTLESS = False
            return planner
        return PaperPlanner(self.plan_lattice, n, seed=options.seed, tables=tables, turning=False)

    def _plan_due(self) -> bool:
        if self.t < self.next_plan:
            return False
        heading_somewhere = self.working | (self.park >= 0) & (self.park != self.front)
        heading_somewhere |= (self.errand >= 0) & ~self.errand_planned
        return bool((heading_somewhere & (self.pending <= 1)).any())

    # targets -----------------------------------------------------------------------------------

    def _parking(self) -> None:
        """Send each idle AGV to a free parking zone (:func:`~agvtwin.control.places.
        parking_spot`): an AGV left where it finished blocks the station, or seals an aisle."""
        for i in range(self.n):
            if self.absent[i]:
                continue
            if self.mission[i] is not None or self.errand[i] >= 0:
                if self.park[i] >= 0:
                    self.claimed.discard(int(self.park[i]))
                    self.park[i] = -1
                continue
            if self.park[i] >= 0:
                continue
            spot = parking_spot(self.plan_lattice.nbr, self.can_park & ~self.blocked,
                                self.claimed, int(self.front[i]), self.in_the_way)  # fmt: skip
            if spot >= 0:
                self.park[i] = spot
                self.claimed.add(spot)

    def targets(self) -> Goals:
        """What each AGV heads for now: its target, or where it waits its turn for it."""
        return self._held(self._wanted())

    def _held(self, wanted: Goals) -> Goals:
        """``wanted`` with each AGV that waits its turn sent to where it waits."""
        held = self.hold >= 0
        return Goals(
            np.where(held, self.hold, wanted.target).astype(np.int32), wanted.after, wanted.rest
        )

    def _wanted(self) -> Goals:
        """Each AGV's target: the station of its mission, its charger, its parking zone."""
        target = np.where(self.park >= 0, self.park, self.front).astype(np.int32)
        after = np.full(self.n, -1, dtype=np.int32)
        rest = np.zeros(self.n, dtype=np.int64)
        errands = self.errand >= 0
        target[errands] = self.errand[errands]
        for i, m in enumerate(self.mission):
            if m is None:
                continue
            origin, destination = self.stations[m.origin], self.stations[m.destination]
            if self.phase[i] == 0:
                target[i], after[i] = origin, destination
                rest[i] = int(self.tables.row(destination)[origin])
            else:
                target[i] = destination
        return Goals(target, after, rest)

    # a plan step -------------------------------------------------------------------------------

    def _plan(self) -> None:
        """A plan step: targets, then the planner's moves onto the routes (at once, or when
        the worker has them: :meth:`_answered`)."""
        t0 = time.perf_counter()
        self._parking()
        wanted = self._wanted()
        if self._admitting:
            self._admit(wanted.target)
        goals = self._held(wanted)
        for i in sorted(self._unstuck):
            self._unstick_now(i)
        self._unstuck.clear()
        if self.options.background:
            if self._worker is None:
                self._worker = ThreadPoolExecutor(1, thread_name_prefix="agvtwin-plan")
            front, planner = self.front.copy(), self.planner
            answer = self._worker.submit(_step_of, planner, front, goals)
            self._asked = _Asked(planner, front, self.absent.copy(), answer, t0)
            self.next_plan = self.t + self.period
            return
        actions, committed = _step_of(self.planner, self.front, goals)
        self._apply(actions, committed, wanted, t0)

    def _answered(self) -> None:
        """The worker's plan step is done: put it on the routes if it still fits the fleet
        (no AGV's planned position moved meanwhile, the same floor, the same AGVs reachable),
        else drop it (the next plan step starts from the fleet as it is)."""
        asked, self._asked = self._asked, None
        assert asked is not None
        actions, committed = asked.answer.result()
        fits = asked.planner is self.planner and np.array_equal(asked.front, self.front)
        if not (fits and np.array_equal(asked.absent, self.absent)):
            self.dropped += 1
            return
        # the targets as they are now: a mission given meanwhile is not arrived at where the
        # AGV parked
        self._apply(actions, committed, self._wanted(), asked.t0)

    def _apply(
        self,
        actions: NDArray[np.int8],
        committed: list[Escape],
        wanted: Goals,
        t0: float,
    ) -> None:
        """Put a plan step's moves on the routes (AGVs whose routes run ``max_ahead`` ahead,
        and those that would move into a zone whose AGV stays or in a cycle, wait), and the
        station visits of AGVs it brings to their targets."""
        nxt = self.front.copy()
        moving = actions != MOVE_WAIT
        nxt[moving] = self.lattice.nbr[self.front[moving], actions[moving]]
        lagging = self.pending >= self.options.max_ahead  # they wait until they catch up
        lagging |= self.absent
        nxt[lagging] = self.front[lagging]
        nxt = break_cycles(self.front, nxt)
        orders: dict[int, list[object]] = {}  # what each AGV's route gets, as an order says it
        for i in np.flatnonzero(nxt != self.front).tolist():
            self._enter(i, int(nxt[i]), orders)
        self.front = nxt
        for rescue in committed:
            self._commit_plan(rescue.agents, rescue.configs, orders)
        arrived = (self.errand >= 0) & ~self.errand_planned & (self.front == self.errand)
        for i in np.flatnonzero(arrived).tolist():
            self.route[i].append(Dwell(float(self.charge_for[i]), -1, False, charge=True))
            self.errand_planned[i] = True
            self.dirty[i] = True
            orders.setdefault(i, []).append({"charge": self.errand_name[i]})
        for i, m in enumerate(self.mission):
            if m is not None and self.front[i] == wanted.target[i]:
                self.route[i].append(Dwell(self.options.dwell, m.id, bool(self.phase[i] == 1)))
                self.dirty[i] = True
                orders.setdefault(i, []).append({"mission": m.id, "dwell": self.options.dwell})
                self.phase[i] += 1
                if self.phase[i] == 2:
                    self.mission[i] = None
                    self.working[i] = False
        to_go = self.tables.rows[self.tables.slots(wanted.target), self.front]
        nearer = (wanted.target != self.aim) | (to_go < self.best)
        self.aim = wanted.target.astype(np.int64)
        self.best = np.where(nearer, to_go, self.best)
        self.nearer_at = np.where(nearer, self.t, self.nearer_at)
        self.orders = orders
        self.metrics.plan_steps += 1
        self.metrics.plan_seconds += time.perf_counter() - t0
        if not self.options.background:
            self.next_plan = self.t + self.period

    def take_orders(self) -> dict[int, list[object]]:
        """What plan steps appended to the routes since the last call, by AGV."""
        out, self.orders = self.orders, {}
        return out

    @property
    def _admitting(self) -> bool:
        """Whether AGVs take turns for dead ends and stations (EPIBT: the paper's planner
        stays as the paper has it)."""
        return isinstance(self.planner, EpibtPlanner)

    def _admit(self, target: NDArray[np.int32]) -> None:
        """Let AGVs head for targets in dead ends and at stations in turn
        (:func:`agvtwin.planning.admission.admit`); give each one that must wait a holding
        place, a free parking zone on its way, and free it when the AGV's turn comes."""
        asks = (self.working | (self.errand >= 0)) & ~self.absent
        want = np.where(asks, target, -1).astype(np.int32)
        changed = want != self.asking
        self.since[changed] = self.t
        self.admitted[changed] = False
        self.asking = want
        turn, waits_for = admit(self.ends, self.front, want, self.admitted, self.since)
        moved = changed | (turn != self.turn) | (waits_for != self.waits_for)
        for i in range(self.n):
            if turn[i] != GO and not moved[i] and self.hold[i] >= 0:
                continue  # waits on where it waited
            if self.hold[i] >= 0:
                self.claimed.discard(int(self.hold[i]))
                self.hold[i] = -1
            if turn[i] == GO:
                continue
            if stay_put(self.ends, self.front, want, turn == GO, i):
                self.hold[i] = self.front[i]  # in a lane, with one coming in towards it
            elif turn[i] == NEXT:
                self.hold[i] = self._staging_place(i, int(self.ends.mouth[waits_for[i]]))
            else:
                self.hold[i] = self._holding_place(i, int(want[i]))
            self.claimed.add(int(self.hold[i]))
        self.turn, self.waits_for = turn, waits_for
        self.admitted = turn == GO

    def _staging_place(self, i: int, mouth: int) -> int:
        to_mouth = self._to_mouth.get(mouth)
        if to_mouth is None:
            to_mouth = bfs_distances(self.plan_lattice.nbr, mouth).astype(np.int64)
            self._to_mouth[mouth] = to_mouth
        free = (self.ends.part == self.ends.part[mouth]) & ~self.blocked
        free[self.ends.mouth] = False
        free[list(self.stations.values())] = False
        free[np.array(sorted(self.claimed), dtype=np.int64)] = False
        spot = staging_place(self.plan_lattice.nbr, free, self.aside, to_mouth, int(self.front[i]))
        return spot if spot >= 0 else self._holding_place(i, mouth)

    def _holding_place(self, i: int, target: int) -> int:
        others = self.front[np.arange(self.n) != i]
        to_target = self.tables.row(target).astype(np.int64)
        return holding_place(self.plan_lattice.nbr, self.can_park & ~self.blocked,
                             self.in_the_open & ~self.blocked, self.claimed, others,
                             int(self.front[i]), to_target)  # fmt: skip

    def _enter(self, i: int, u: int, orders: dict[int, list[object]]) -> None:
        """Put zone ``u`` next on AGV i's route, queued behind those planned into it before."""
        self.route[i].append(u)
        self.pending[i] += 1
        self.reservations.plan(i, u)
        self.dirty[i] = True
        orders.setdefault(i, []).append(self.zone_of(u))

    def _commit_plan(
        self,
        agents: NDArray[np.int64],
        configs: NDArray[np.int32],
        orders: dict[int, list[object]],
    ) -> None:
        """Put a rescue of the planner's (``configs[t]`` are the ``agents``' zones after step
        t, from their planned positions now) on the routes at once, step by step, so that the
        zone queues keep its order: an AGV enters a zone only after every AGV the plan sends
        through it earlier, however late either drives (the plan's steps are free of conflicts
        and cycles, so that order never deadlocks)."""
        for t in range(1, len(configs)):
            for k in np.flatnonzero(configs[t] != configs[t - 1]).tolist():
                self._enter(int(agents[k]), int(configs[t, k]), orders)
        self.front[agents] = configs[-1]
        for i in agents.tolist():  # an idle AGV the plan moved parks where it left it
            if self.park[i] >= 0 and self.park[i] != self.front[i]:
                self.claimed.discard(int(self.park[i]))
                if int(self.front[i]) not in self.claimed:
                    self.park[i] = self.front[i]
                    self.claimed.add(int(self.front[i]))
                else:
                    self.park[i] = -1

    def _dispatch(self) -> None:
        while self.future and self.future[0].release <= self.t:
            self.waiting.append(self.future.popleft())
            self.metrics.missions_released += 1
        free = np.flatnonzero(~self.working & (self.errand < 0) & ~self.reserved & ~self.absent)
        unserved: deque[Mission] = deque()  # no free AGV can reach them, or no way leads on
        count: NDArray[np.int64] = np.zeros(self.ends.count, dtype=np.int64)
        asking: dict[int, int] = {}
        if self.waiting and free.size and self._admitting:
            count, asking = load(self.ends, self.front, self.asking)
        while self.waiting and free.size:
            m = self.waiting.popleft()
            able = free
            if self.unfit:
                fit = [not ({m.origin, m.destination} & self.unfit.get(int(j), frozenset()))
                       for j in free]  # fmt: skip
                able = free[np.array(fit, dtype=np.bool_)]
                if not able.size:
                    unserved.append(m)  # no free AGV can do its pick and drop
                    continue
            origin = self.stations[m.origin]
            row = self.tables.row(origin)
            k = int(np.argmin(row[self.front[able]]))  # the nearest free AGV (lowest index on ties)
            if self._admitting:  # of those nearly as near, the one idle longest
                near = row[self.front[able]] <= row[self.front[able[k]]] + DISPATCH_SLACK
                k = int(np.flatnonzero(near)[np.argmin(self.since[able[near]])])
            best = int(able[k])
            if self._admitting:
                inside = self.ends.chain(int(self.front[best]))  # it counts there already
                count[inside] -= 1
                room = has_room(self.ends, count, asking, origin)
                count[inside] += 1
                if not room:
                    unserved.append(m)  # its station has its AGVs: sent now, one would wait
                    continue
            on = self.tables.row(self.stations[m.destination])[self.stations[m.origin]]
            if row[self.front[best]] >= UNREACHABLE or on >= UNREACHABLE:
                unserved.append(m)
                continue
            self.mission[best] = m
            self.working[best] = True
            self.nearer_at[best] = self.t
            self.phase[best] = 0
            self.notices.append(Notice(self.t, best, "assigned", m.id))
            asking[origin] = asking.get(origin, 0) + 1
            count[self.ends.chain(origin)] += 1
            self.asking[best], self.since[best], self.admitted[best] = origin, self.t, False
            free = free[free != best]
        self.waiting.extendleft(reversed(unserved))  # in release order, first in line

    # what the vehicles report ------------------------------------------------------------------

    def left(self, i: int, v: int) -> None:
        """AGV i, heading zone v's queue, has left it with its whole footprint: the next AGV's
        turn."""
        nxt = self.reservations.release(i, v)
        if nxt >= 0:
            self.dirty[nxt] = True

    def unqueue(self, i: int, v: int, first: bool = False) -> None:
        """Take AGV i's last (or ``first``) place in zone v's queue (a plan taken back, or a
        zone left that it held a later place in)."""
        head = self.reservations.withdraw(i, v, first)
        if head >= 0:
            self.dirty[head] = True

    def charging_began(self, i: int) -> None:
        """AGV i stands on its charger and charges."""
        self.charging[i] = True
        self.notices.append(Notice(self.t, i, "charging", self.errand_name[i]))

    def charged(self, i: int) -> None:
        """AGV i's charge is over: its errand is done."""
        self.charging[i] = False
        self.errand[i] = -1
        self.errand_planned[i] = False
        self.errand_name[i] = None
        self.notices.append(Notice(self.t, i, "charged"))

    def delivered(self, i: int, mission: int) -> None:
        """AGV i dropped a mission's load at its destination (now, or under an earlier
        master)."""
        self.notices.append(Notice(self.t, i, "delivered", mission))

    # missions, errands and holds ---------------------------------------------------------------

    def send_to_charger(self, i: int, station: str, until_wh: float, seconds: float) -> None:
        """Send AGV i (without a mission) to charge at ``station`` until ``until_wh`` or for
        at most ``seconds``; the second layer plans its way there.

        Raises:
            ParameterError: for an unknown station, or an AGV that has work.
        """
        if station not in self.stations:
            raise ParameterError(f"unknown charging station {station!r}")
        if self.mission[i] is not None or self.errand[i] >= 0:
            raise ParameterError(f"AGV {i} has a mission or errand; send it to charge after it")
        self.errand[i] = self.stations[station]
        self.errand_name[i] = station
        self.errand_planned[i] = False
        self.charge_to[i], self.charge_for[i] = until_wh, seconds
        if self.park[i] >= 0:
            self.claimed.discard(int(self.park[i]))
            self.park[i] = -1

    def add_mission(self, origin: str, destination: str) -> Mission:
        """A mission from ``origin`` to ``destination``, released now.

        Raises:
            ParameterError: for an unknown station, the same station twice, or stations no
                way connects.
        """
        for name in (origin, destination):
            if name not in self.stations:
                known = ", ".join(sorted(self.stations))
                raise ParameterError(f"unknown station {name!r}; the stations are {known}")
        if origin == destination:
            raise ParameterError(f"a mission goes between two stations, not {origin!r} twice")
        a, b = self.stations[origin], self.stations[destination]
        if self.tables.row(b)[a] >= UNREACHABLE:
            raise ParameterError(f"no way leads from station {origin!r} to {destination!r} now")
        m = Mission(max(self.by_id, default=-1) + 1, self.t, origin, destination)
        self.by_id[m.id] = m
        self.future.appendleft(m)  # released now: before every mission still to come
        return m

    def take_out(self, mission: int) -> bool:
        """Take a mission out of the line (released or not) before it is given; False when
        it is not in the line (given already, or unknown)."""
        for line in (self.waiting, self.future):
            for m in line:
                if m.id == mission:
                    line.remove(m)
                    return True
        return False

    def give_back(self, i: int) -> None:
        """AGV i is out of reach: a mission it has not picked up (nor been planned to) goes
        back to the line, first."""
        m = self.mission[i]
        if m is not None and self.phase[i] == 0:
            self.mission[i] = None
            self.working[i] = False
            self.waiting.appendleft(m)
            self.notices.append(Notice(self.t, i, "withdrawn", m.id))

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

    def hold_back(self, i: int, held: bool) -> None:
        """Give AGV i no new missions (``held``), or let it have them again."""
        self.reserved[i] = held

    def keep_from(self, i: int, stations: frozenset[str]) -> None:
        """Give AGV i no mission that picks up or drops at one of ``stations`` (it cannot do
        the actions there); an empty set lets it serve every station again."""
        if stations:
            self.unfit[i] = stations
        else:
            self.unfit.pop(i, None)

    def unstick(self, i: int) -> None:
        """Have the next plan step start an escape (a complete plan, LaCAM, in a region) for
        AGV i, as if it had been stuck for long (EPIBT only; the paper's planner has none)."""
        self._unstuck.add(i)  # the planner is the worker's until the step is asked for

    def _unstick_now(self, i: int) -> None:
        if isinstance(self.planner, EpibtPlanner):
            self.planner.still[i] = max(int(self.planner.still[i]), self.planner.STALL)

    # closed zones --------------------------------------------------------------------------------

    def close_zones(self, closed: NDArray[np.bool_]) -> list[int]:
        """Close exactly the zone vertices ``closed`` to AGVs (and open the others).

        The second layer plans round closed zones from now on (an AGV that stands in one
        stays until it opens). Each AGV whose plan crosses a newly closed zone is cut before
        it (:meth:`Vehicles.cut`: how far it can still stop is the vehicles' side's to say),
        and those planned behind a cut one are cut too. Returns the AGVs replanned.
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
        hit = [i for i in range(self.n) if self.cut(i, newly)]
        hit = list(dict.fromkeys(hit + self.cascade(hit)))
        self.metrics.replans += len(hit)
        for i in hit:
            self.notices.append(Notice(self.t, i, "replanned"))
        self.dirty[:] = True
        return hit

    def cut(self, i: int, closed: NDArray[np.bool_]) -> bool:
        """Cut AGV i's plan before the first zone of ``closed`` on it; False when none is."""
        end = self._below.cut(i, closed)
        if end is None:
            return False
        self.front[i] = end
        return True

    def cascade(self, cut: list[int]) -> list[int]:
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
                if self.cut(j, only):
                    more.append(j)
                    todo.append(j)
        return more

    def drop_route(self, i: int, k: int) -> None:
        """Drop AGV i's route entries from the k-th on, undoing their station visits and
        giving up their places in the zone queues."""
        route = self.route[i]
        while len(route) > k:
            entry = route.pop()
            if isinstance(entry, Dwell):
                self.undo_visit(i, entry)
            else:
                self.unqueue(i, entry)
                self.pending[i] -= 1

    def forget_route(self, i: int) -> None:
        """Drop AGV i's whole route, undoing its station visits but keeping its places in the
        zone queues (an AGV braking hard may reach into them: it gives them up when back)."""
        route = self.route[i]
        while route:
            entry = route.pop()
            if isinstance(entry, Dwell):
                self.undo_visit(i, entry)
            else:
                self.pending[i] -= 1

    def undo_visit(self, i: int, d: Dwell) -> None:
        """A station visit planned for AGV i is taken back: planned again later."""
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

    # what the twin shows ---------------------------------------------------------------------

    def ways(self) -> list[list[int]]:
        """Every AGV's way as the twin shows it: the zones it is in and has taken from its
        plan, its route, then the shortest way on from there to its current target (vertex
        ids)."""
        targets = self.targets().target
        below = self._below
        out = []
        for i in range(self.n):
            way = below.taken(i)
            for e in self.route[i]:
                if isinstance(e, int) and e != way[-1]:
                    way.append(e)
            key = (tuple(way), int(targets[i]), id(self.tables))
            cached = self._ways.get(i)
            if cached is None or cached[0] != key:  # worked out again only when it changed
                cached = (key, self.way_on(way, int(targets[i])))
                self._ways[i] = cached
            out.append(list(cached[1]))
        return out

    def way_on(self, way: list[int], target: int) -> list[int]:
        """``way`` continued by the shortest way on from its last zone to ``target``."""
        row = self.tables.row(target)
        v, nbr = way[-1], self.plan_lattice.nbr
        while row[v] > 0 and row[v] < UNREACHABLE and len(way) < 4 * self.lattice.n_vertices:
            v = next(int(u) for u in nbr[v] if u >= 0 and row[u] == row[v] - 1)
            way.append(v)
        return way

    def released(self, i: int, way: list[int]) -> int:
        """How many zones of AGV i's ``way`` (from :meth:`ways`) ahead it holds: it may drive
        into them now."""
        count = 0
        below = self._below
        for v in way[1:]:
            if not below.holds(i, v):
                break
            count += 1
        return count
