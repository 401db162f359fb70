"""The front door of the second control layer: ``plan(instance, options) -> PlanResult``.

Every planner runs on the same prepared data (compact vertex ids, one distance table per goal),
and every plan it returns is validated before it leaves this module: a planner bug raises
:class:`~agvtwin.errors.PlanValidationError` instead of reaching a vehicle.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from agvtwin.errors import ParameterError, PlanError
from agvtwin.floor.domain import Pose, ZoneGeometry
from agvtwin.floor.graph import build_graph
from agvtwin.planning.domain import Instance, PlanOptions, PlanResult
from agvtwin.planning.lacam import plan_lacam
from agvtwin.planning.lattice import UNREACHABLE, Lattice, distance_table, lattice_of
from agvtwin.planning.paper import plan_paper
from agvtwin.planning.pibt import plan_pibt
from agvtwin.planning.refine import plan_prioritized, refine
from agvtwin.planning.validate import validate_plan


@dataclass(frozen=True, eq=False)
class Prepared:
    """An instance in the planners' terms."""

    lattice: Lattice
    dist: NDArray[np.int32]
    starts: NDArray[np.int32]
    goals: NDArray[np.int32]


@dataclass
class Outcome:
    """What a planner hands back to :func:`plan` (vertex ids)."""

    configs: NDArray[np.int32] | None
    solved: bool
    time_to_first: float | None = None
    deadlock: bool = False
    info: dict[str, Any] = field(default_factory=dict)


def prepare(instance: Instance) -> Prepared:
    """Vertex ids and distance tables; raises PlanError for a goal an AGV cannot reach."""
    lattice = lattice_of(instance.graph)
    starts = lattice.vertices(instance.starts)
    goals = lattice.vertices(instance.goals)
    dist = distance_table(lattice, goals)
    unreachable = dist[np.arange(starts.size), starts] >= UNREACHABLE
    if unreachable.any():
        i = int(np.flatnonzero(unreachable)[0])
        raise PlanError(
            f"AGV {i} cannot reach its goal {instance.graph.zone(int(instance.goals[i]))} from "
            f"{instance.graph.zone(int(instance.starts[i]))}: they lie in different parts of "
            "the floor"
        )
    return Prepared(lattice, dist, starts, goals)


def _paper(p: Prepared, options: PlanOptions) -> Outcome:
    out = plan_paper(p.lattice.nbr, p.dist, p.starts, p.goals, options.time_limit)
    zone = p.lattice.zone_of_vertex
    waits = [  # in zones, like everything that leaves the planner
        replace(
            w,
            waiting_zone=int(zone[w.waiting_zone]),
            collision_area=tuple(int(zone[v]) for v in w.collision_area),
        )
        for w in out.waits
    ]
    info: dict[str, Any] = {
        "waits": len(waits),
        "wait_list": waits,
        "replans": out.replans,
        "timed_out": out.timed_out,
    }
    if out.deadlock:
        info["deadlock_agents"] = list(out.deadlock_agents)
        info["collision_area"] = [int(z) for z in p.lattice.zones(np.array(out.collision_area))]
    return Outcome(
        out.configs if out.solved else None, out.solved, deadlock=out.deadlock, info=info
    )


def _pibt(p: Prepared, options: PlanOptions) -> Outcome:
    configs, solved = plan_pibt(
        p.lattice.nbr, p.dist, p.starts, p.goals, options.time_limit, options.seed
    )
    return Outcome(configs if solved else None, solved, info={"steps": int(configs.shape[0] - 1)})


def _lacam_with(star: bool, lns: bool) -> Callable[[Prepared, PlanOptions], Outcome]:
    def run(p: Prepared, options: PlanOptions) -> Outcome:
        t0 = time.perf_counter()
        deadline = t0 + options.time_limit
        out = plan_lacam(
            p.lattice.nbr,
            p.dist,
            p.starts,
            p.goals,
            options.time_limit,
            options.seed,
            star=star,
            improve_for=LACAM_SHARE * options.time_limit if lns else None,
        )
        info: dict[str, Any] = {
            "nodes": out.nodes,
            "iterations": out.iterations,
            "optimal": out.optimal,
        }
        configs = out.configs
        if lns and configs is not None and not out.optimal and time.perf_counter() < deadline:
            configs, accepted = refine(
                p.lattice.nbr, p.dist, configs, p.goals, deadline, options.seed
            )
            info["lns_accepted"] = accepted
        return Outcome(configs, out.solved, out.time_to_first, info=info)

    return run


def _prioritized(p: Prepared, options: PlanOptions) -> Outcome:
    configs = plan_prioritized(
        p.lattice.nbr, p.dist, p.starts, p.goals, options.time_limit, options.seed
    )
    return Outcome(configs, configs is not None)


PLANNERS: dict[str, Callable[[Prepared, PlanOptions], Outcome]] = {
    "paper": _paper,
    "pibt": _pibt,
    "prioritized": _prioritized,
    "lacam": _lacam_with(star=True, lns=True),
    "lacam-star": _lacam_with(star=True, lns=False),
    "lacam-first": _lacam_with(star=False, lns=False),
}
"""Planners by name:

- ``paper``: Dijkstra per AGV plus the waiting strategy, the paper's baseline;
- ``pibt``: PIBT with swap; fast, incomplete;
- ``prioritized``: prioritised planning with space-time A*, random restarts;
- ``lacam``: LaCAM* (complete), which searches on for a share of the time after its first
  plan (and proves small instances optimal), then an LNS refiner for the rest of the time;
- ``lacam-star``: LaCAM* alone until the time limit;
- ``lacam-first``: LaCAM, which stops at its first plan.
"""

LACAM_SHARE = 0.2
"""Share of the time limit that ``lacam`` gives LaCAM* after the first plan, before LNS."""


def _trimmed(zones: NDArray[np.int64]) -> NDArray[np.int64]:
    """The plan without trailing steps in which nobody moves any more."""
    moving = np.flatnonzero((zones != zones[-1]).any(axis=1))
    return zones[: int(moving.max(initial=-1)) + 2]


_compiled = False


def compile_kernels() -> None:
    """Compile (or load from numba's cache) every planner kernel once per process, on a tiny
    floor, so that the time limit is spent planning, not compiling."""
    global _compiled
    if _compiled:
        return
    _compiled = True
    free = np.ones((3, 5), dtype=bool)
    geometry = ZoneGeometry(3, 5, 1.0, Pose())
    tiny = Instance(build_graph(free, geometry), np.array([0, 4]), np.array([4, 0]))
    p = prepare(tiny)
    for planner in PLANNERS.values():
        planner(p, PlanOptions(time_limit=0.05))


def plan(instance: Instance, options: PlanOptions = PlanOptions()) -> PlanResult:
    """Plan collision-free paths for every AGV of an instance.

    Raises:
        ParameterError: for an unknown planner or a bad time limit.
        PlanError: when an AGV cannot reach its goal at all.
        PlanValidationError: if a planner produced an invalid plan (a bug, never a user error).
    """
    planner = PLANNERS.get(options.planner)
    if planner is None:
        raise ParameterError(
            f"unknown planner {options.planner!r}; choose one of {', '.join(PLANNERS)}"
        )
    if not (math.isfinite(options.time_limit) and options.time_limit > 0):
        raise ParameterError(
            f"time limit must be a finite number of seconds > 0, got {options.time_limit}"
        )
    compile_kernels()
    t0 = time.perf_counter()
    prepared = prepare(instance)
    t_planner = time.perf_counter()
    # the time limit covers the whole call, distance tables included
    remaining = max(1e-3, options.time_limit - (t_planner - t0))
    out = planner(prepared, replace(options, time_limit=remaining))
    comp_time = time.perf_counter() - t0
    n = instance.n_agents
    if out.solved and out.configs is not None:
        zones = _trimmed(prepared.lattice.zones(out.configs).astype(np.int64))
        validate_plan(instance, zones)
    else:
        zones = np.empty((0, n), dtype=np.int64)
    # time to the first plan counts from the call, distance tables included
    first = comp_time if out.time_to_first is None else t_planner - t0 + out.time_to_first
    info = dict(out.info)
    lengths = prepared.dist[np.arange(n), prepared.starts].astype(np.int64)
    info["soc_lb"] = int(lengths.sum())
    info["makespan_lb"] = int(lengths.max(initial=0))
    return PlanResult(
        zones,
        out.solved and out.configs is not None,
        options.planner,
        comp_time,
        first,
        out.deadlock,
        info,
    )
