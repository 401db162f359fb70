"""The second control layer in the engine: missions to AGVs, the lifelong planner's steps
onto routes and zone queues, turns for dead ends and stations, parking, charging errands, the
way each AGV is shown to take.
"""

from __future__ import annotations

import math
import time
from collections import deque

import numpy as np
from numpy.typing import NDArray

from agvtwin.errors import ParameterError
from agvtwin.planning.admission import GO, NEXT, admit, has_room, load, stay_put
from agvtwin.planning.lattice import UNREACHABLE, bfs_distances
from agvtwin.planning.lifelong import (
    MOVE_WAIT,
    DistanceTables,
    EpibtPlanner,
    Goals,
    PaperPlanner,
)
from agvtwin.planning.topology import dead_ends
from agvtwin.sim.missions import Mission
from agvtwin.sim.reservations import Reservations
from agvtwin.sim.state import (
    ESCAPES,
    PLAN_DEPTH,
    PLAN_PERIOD,
    STALL_STEPS,
    Dwell,
    EngineState,
    Notice,
    Setup,
    SimOptions,
)
from agvtwin.sim.traffic import break_cycles, parking_zones, passable_round, traffic_flow

FLOW_STEPS = 10
"""Steps further an idle AGV rather drives to park out of the busiest way (the zones the
missions' shortest ways cross most). Only idle AGVs: one waiting its turn waits on its way
(also sent off the busy ways, 20 AGVs on the AWS warehouse at 2.5x missions moved 100
missions an hour instead of 132)."""

DISPATCH_SLACK = 4
"""Zones further than the nearest free AGV that another may stand and still take a mission,
when it has been idle longer: with idle AGVs parked off the busy ways, the nearest was always
one of those just done, and one parked further off never got work again."""

STAGING_DETOUR = 3
"""Steps further from a dead end's mouth an AGV first in line rather waits, to wait off a
passage (where it would stand in the way of the one coming out)."""


class SecondLayer(EngineState):
    """Missions, plans and zone queues of the engine's fleet (a mixin over its state)."""

    def _start_second_layer(self, setup: Setup, options: SimOptions) -> NDArray[np.int32]:
        """Set up the second layer's state for ``setup``'s fleet and missions (after
        :attr:`lattice`); returns the AGVs' start vertices.

        Raises:
            ParameterError: for stations or starts outside the free zones, two AGVs in one
                zone, missions between unknown or unconnected stations.
        """
        n = len(setup.starts)
        self.n = n
        self.stations = {
            name: self._vertex(z, f"station {name}") for name, z in setup.stations.items()
        }
        starts = np.array(
            [self._vertex(z, f"AGV {i} start") for i, z in enumerate(setup.starts)], dtype=np.int32
        )
        if len(set(starts.tolist())) < n:
            raise ParameterError("two AGVs start in the same zone: give every AGV its own zone")
        for m in setup.missions:
            for name in (m.origin, m.destination):
                if name not in self.stations:
                    raise ParameterError(f"mission {m.id} names an unknown station {name!r}")
        self.tables = DistanceTables(self.lattice)
        for a, b in sorted({(m.origin, m.destination) for m in setup.missions}):
            if self.tables.row(self.stations[b])[self.stations[a]] >= UNREACHABLE:
                raise ParameterError(
                    f"missions go from station {a!r} to {b!r}, which no way connects on this floor"
                )
        self.blocked = np.zeros(self.lattice.n_vertices, dtype=np.bool_)
        """Zones closed to AGVs (by the twin, from a new map, or by an operator)."""
        self.plan_lattice = self.lattice
        """What the second layer plans on: the floor without the edges into closed zones."""
        self.planner = self._make_planner()
        self.front = starts.copy()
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
        for m in setup.missions:
            key = (self.stations[m.origin], self.stations[m.destination])
            trips[key] = trips.get(key, 0) + 1
        flow = traffic_flow(self.lattice.nbr, {b: self.tables.row(b) for _, b in trips}, trips)
        self.in_the_way = np.rint(FLOW_STEPS * flow / max(flow.max(), 1.0)).astype(np.int64)
        # steps a parking zone counts as further away for the traffic that crosses it
        self.hold = np.full(n, -1, dtype=np.int64)  # where a held AGV waits its turn (-1: none)
        self.future: deque[Mission] = deque(sorted(setup.missions, key=lambda m: m.release))
        self.by_id = {m.id: m for m in setup.missions}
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
        self.pending = np.zeros(n, dtype=np.int64)  # zone entries on each route
        self.t = options.start
        self.reservations = Reservations(self.lattice.n_vertices, lambda: self.t)
        for i, v in enumerate(starts.tolist()):
            self.reservations.seed(i, v)
        return starts

    def _make_planner(self) -> EpibtPlanner | PaperPlanner:
        """A planner on :attr:`plan_lattice` (made anew when zones close or open)."""
        options, n = self.options, self.n
        if options.planner == "epibt":
            # no clock (think=inf, 3 sweeps): the same plans on any machine
            planner = EpibtPlanner(
                self.plan_lattice, n, model="mapf", depth=PLAN_DEPTH, seed=options.seed,
                tables=self.tables, think=math.inf, sweeps=3, acyclic=True, commit=True, lns=False,
            )  # fmt: skip
            planner.STALL = STALL_STEPS
            planner.ESCAPES = ESCAPES
            # waiting costs a real AGV nothing, a move back and forth a stop, a spin and a
            # start: AGVs wait for their way to open instead of shuttling (unlike on LoRR)
            planner.RESTLESS = False
            return planner
        return PaperPlanner(
            self.plan_lattice, n, seed=options.seed, tables=self.tables, turning=False
        )

    def _plan_due(self) -> bool:
        if self.t < self.next_plan:
            return False
        heading_somewhere = self.working | (self.park >= 0) & (self.park != self.front)
        heading_somewhere |= (self.errand >= 0) & ~self.errand_planned
        return bool((heading_somewhere & (self.pending <= 1)).any())

    def _parking(self) -> None:
        """Send each idle AGV to the nearest free parking zone: in the open, not a station,
        and with no other AGV parked beside it, so that traffic can pass between parked AGVs
        (an AGV left where it finished blocks the station, or seals an aisle); zones on the
        missions' busy ways count as :data:`FLOW_STEPS` further. When every such zone is
        taken, zones beside parked AGVs are used too."""
        nbr = self.plan_lattice.nbr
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
            free = self.can_park & ~self.blocked
            taken = np.array(sorted(self.claimed), dtype=np.int64)
            free[taken] = False
            spaced = free.copy()
            if taken.size:
                beside = nbr[taken].ravel()
                spaced[beside[beside >= 0]] = False
            choice = spaced if spaced.any() else free
            if not choice.any():
                continue
            here = int(self.front[i])
            dist = bfs_distances(nbr, here).astype(np.int64) + self.in_the_way
            dist = np.where(choice, dist, UNREACHABLE)
            spot = int(np.argmin(dist))
            if dist[spot] >= UNREACHABLE:
                continue
            self.park[i] = spot
            self.claimed.add(spot)

    def _targets(self) -> Goals:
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

    def _plan(self) -> None:
        t0 = time.perf_counter()
        self._parking()
        wanted = self._wanted()
        if self._admitting:
            self._admit(wanted.target)
        goals = self._held(wanted)
        heading = np.zeros(self.n, dtype=np.int64)
        actions = self.planner.step(self.front, heading, goals)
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
        if isinstance(self.planner, EpibtPlanner):
            for rescue in self.planner.committed:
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
        if self.link.crosses("order"):
            for i, nodes in orders.items():
                self.link.send("order", {"agv": i, "nodes": nodes})
        self.metrics.plan_steps += 1
        self.metrics.plan_seconds += time.perf_counter() - t0
        self.next_plan = self.t + PLAN_PERIOD * self.size / self.params.max_speed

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
        """Where AGV i waits first in line for the dead end at ``mouth``: the free zone
        nearest the mouth, beside the way in but not on it (nor on a station or another dead
        end's mouth), so that it goes in as soon as the one inside is out."""
        to_mouth = self._to_mouth.get(mouth)
        if to_mouth is None:
            to_mouth = bfs_distances(self.plan_lattice.nbr, mouth).astype(np.int64)
            self._to_mouth[mouth] = to_mouth
        free = (self.ends.part == self.ends.part[mouth]) & ~self.blocked
        free[self.ends.mouth] = False
        free[list(self.stations.values())] = False
        free[np.array(sorted(self.claimed), dtype=np.int64)] = False
        here = bfs_distances(self.plan_lattice.nbr, int(self.front[i])).astype(np.int64)
        steps = to_mouth + np.where(self.aside, 0, STAGING_DETOUR)  # off the passages first
        ok = free & (to_mouth < UNREACHABLE) & (here < UNREACHABLE)
        if not ok.any():
            return self._holding_place(i, mouth)
        order = np.lexsort((here, np.where(ok, steps, UNREACHABLE)))  # nearest the mouth first
        return int(order[0])

    def _holding_place(self, i: int, target: int) -> int:
        """Where AGV i waits its turn for ``target``: the free parking zone that lengthens its
        way there least, with no other AGV parked or waiting beside it where one is left (its
        own zone when it stands on one). When every parking zone is taken, any free zone
        outside dead ends and off their mouths; where it is only when there is none."""
        here = int(self.front[i])
        taken = np.array(sorted(self.claimed), dtype=np.int64)
        free = self.can_park & ~self.blocked
        free[taken] = False
        spaced = free.copy()
        if taken.size:
            beside = self.plan_lattice.nbr[taken].ravel()
            spaced[beside[beside >= 0]] = False
        detour = bfs_distances(self.plan_lattice.nbr, here).astype(np.int64)
        detour += self.tables.row(target)
        anywhere = self.in_the_open & ~self.blocked
        anywhere[taken] = False
        anywhere[self.front[np.arange(self.n) != i]] = False
        for choice in (spaced, free, anywhere):
            if choice[here]:
                return here
            cost = np.where(choice, detour, UNREACHABLE)
            spot = int(np.argmin(cost))
            if cost[spot] < UNREACHABLE:
                return spot
        return here

    def _enter(self, i: int, u: int, orders: dict[int, list[object]]) -> None:
        """Put zone ``u`` next on AGV i's route, queued behind those planned into it before."""
        self.route[i].append(u)
        self.pending[i] += 1
        self.reservations.plan(i, u)
        self.dirty[i] = True
        orders.setdefault(i, []).append(self._zone_of(u))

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

    def ways(self) -> list[list[int]]:
        """Every AGV's way as the twin shows it: the zones it is in and holds, its planned
        route, then the shortest way on from there to its current target (vertex ids)."""
        targets = self._targets().target
        return [self._way(i, int(targets[i])) for i in range(self.n)]

    def _way(self, i: int, target: int) -> list[int]:
        way = [int(self.zone[i])]
        if self.exit[i] >= 0 and self.cut_at[i] < 0:
            way.append(int(self.exit[i]))
        way += [e for _, _, e in self.todo[i] if e >= 0]
        way += [e for e in self.route[i] if isinstance(e, int)]
        return self._way_on(way, target)

    def _way_on(self, way: list[int], target: int) -> list[int]:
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
        for v in way[1:]:
            if not self._holds(i, v):
                break
            count += 1
        return count

    def unstick(self, i: int) -> None:
        """Have the next plan step start an escape (a complete plan, LaCAM, in a region) for
        AGV i, as if it had been stuck for long (EPIBT only; the paper's planner has none)."""
        if isinstance(self.planner, EpibtPlanner):
            self.planner.still[i] = max(int(self.planner.still[i]), self.planner.STALL)
