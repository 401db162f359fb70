"""``agvtwin bench sim``: how much faster than real time the simulation runs.

On a generated 200 x 200-zone floor (1 m zones: storage blocks between two-zone aisles,
a station per 5 AGVs along the aisles) with 10, 100 and 1,000 AGVs at dt = 0.1 s, it measures the
real-time factor (simulated seconds per wall second) of the physical layer alone (kinematics,
safety stop and contact check for the fleet) and of the whole stack (missions, planner,
maneuvers, physics). The goal: the whole stack with 1,000 AGVs at least 100 times faster than
real time on one core.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np

from agvtwin.floor.domain import Pose, ZoneGeometry
from agvtwin.floor.graph import FloorGraph, build_graph
from agvtwin.physical import AgvParams, Command, contacts, fleet, safety_stops, step
from agvtwin.sim.engine import Setup, SimOptions, Simulation
from agvtwin.sim.missions import matrix_missions

SIZE = 200
BLOCK = (2, 8)  # storage block rows x columns, with aisles of two zones around it
AGVS_PER_STATION = 5
"""Stations grow with the fleet (at least 10): with 40 stations for 1,000 AGVs, stations were
busier than a 10 s dwell allows and AGVs queued at them for minutes."""
MISSIONS_PER_AGV_HOUR = 12.0


def generated_floor(size: int = SIZE) -> FloorGraph:
    """A warehouse of ``size x size`` 1 m zones: 2 x 8 storage blocks in a grid of two-zone
    aisles, inside a free border."""
    free = np.ones((size, size), dtype=np.bool_)
    rows, cols = BLOCK
    for a in range(2, size - rows - 2, rows + 2):
        for b in range(2, size - cols - 2, cols + 2):
            free[a : a + rows, b : b + cols] = False
    return build_graph(free, ZoneGeometry(size, size, 1.0, Pose()))


def block_stations(graph: FloorGraph, count: int, seed: int) -> dict[str, tuple[int, int]]:
    """Stations on free zones beside storage blocks (where AGVs load), spread by the seed."""
    free = graph.free
    beside = np.zeros_like(free)
    beside[:-1] |= ~free[1:]
    beside[1:] |= ~free[:-1]
    spots = np.argwhere(free & beside)
    pick = np.random.default_rng(seed).choice(len(spots), size=count, replace=False)
    return {f"s{k}": (int(a), int(b)) for k, (a, b) in enumerate(spots[np.sort(pick)])}


def setup_for(agvs: int, duration: float, seed: int = 0) -> Setup:
    """The benchmark's setup: the generated floor, stations, AGVs spread over it, and a
    mission matrix that keeps every AGV busy (``MISSIONS_PER_AGV_HOUR`` each)."""
    graph = generated_floor()
    stations = block_stations(graph, max(10, agvs // AGVS_PER_STATION), seed)
    names = sorted(stations)
    rate = MISSIONS_PER_AGV_HOUR * agvs / (len(names) * (len(names) - 1))
    matrix = {a: {b: rate for b in names if b != a} for a in names}
    spare = graph.free.copy()
    for a, b in stations.values():
        spare[a, b] = False
    zones = np.argwhere(spare)
    pick = np.sort(np.random.default_rng(seed).choice(len(zones), size=agvs, replace=False))
    starts = [(int(a), int(b)) for a, b in zones[pick]]
    missions = matrix_missions(matrix, duration, seed)
    return Setup(graph, stations, starts, [0] * agvs, AgvParams(), missions)


@dataclass(frozen=True)
class SimRun:
    """The figures of one benchmark run."""

    part: str
    agvs: int
    sim_seconds: float
    wall_seconds: float
    real_time_factor: float
    missions_completed: int | None
    collisions: int | None
    deadlocks: int | None


def physical_only(agvs: int, duration: float, dt: float = 0.1, seed: int = 0) -> SimRun:
    """The physical layer alone: every AGV driving along a gentle curve, with the safety stop
    and the contact check every step, as in the whole stack."""
    params = AgvParams()
    rng = np.random.default_rng(seed)
    side = np.sqrt(agvs) * 3.0
    state = fleet(rng.random(agvs) * side, rng.random(agvs) * side, rng.random(agvs) * 6.3, params)
    v = np.full(agvs, params.max_speed)
    omega = rng.normal(0, 0.2, agvs)
    none = np.zeros(agvs, dtype=np.bool_)
    ticks = round(duration / dt)
    t0 = time.perf_counter()
    for _ in range(ticks):
        brake = safety_stops(state, v, params, dt)
        state = step(state, Command(v, omega, brake, none), dt, params)
        contacts(state, params)  # measured, as in the whole stack; random drivers do touch
    wall = time.perf_counter() - t0
    return SimRun("physical layer", agvs, duration, wall, duration / wall, None, None, None)


def whole_stack(
    agvs: int, duration: float, seed: int = 0, progress: Callable[[float], None] | None = None
) -> SimRun:
    """The whole stack on the generated floor (setup before the clock starts)."""
    setup = setup_for(agvs, duration, seed)
    sim = Simulation(setup, SimOptions(duration=duration, seed=seed))
    t0 = time.perf_counter()
    metrics = sim.run(progress)
    wall = time.perf_counter() - t0
    return SimRun(
        "whole stack", agvs, sim.t, wall, sim.t / wall, metrics.missions_completed,
        metrics.collisions, metrics.deadlocks,
    )  # fmt: skip


def warm_up() -> None:
    """Load or compile the kernels, so that no run's clock pays for it."""
    physical_only(4, 1.0)
    whole_stack(4, 1.0)


def as_dicts(runs: list[SimRun]) -> list[dict[str, object]]:
    """Rows for JSON or CSV."""
    return [asdict(r) for r in runs]
