"""``agvtwin bench mapf``: planners on the MovingAI benchmark, against the lower bounds.

For each map and number of agents: success rate, time to the first solution, final sum of costs
and makespan over their 4-connected lower bounds, and (for the paper's planner) the share of
instances it deadlocks on. Every solution has passed the validator inside :func:`plan`.
"""

from __future__ import annotations

import statistics
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass
from pathlib import Path

from agvtwin.errors import PlanValidationError
from agvtwin.floor.model import load_floor
from agvtwin.planning import Instance, PlanOptions, plan
from agvtwin.planning.scen import read_scen


@dataclass(frozen=True)
class Case:
    """One benchmark instance: a map, a scenario file and the first N of its agents."""

    map_name: str
    scen_name: str
    agents: int


def default_suite() -> list[Case]:
    """The suite of the one-shot planning issue."""
    cases = [
        Case("random-32-32-20", f"random-32-32-20-random-{s}", n)
        for s in (1, 2)
        for n in (100, 200, 300, 400)
    ]
    cases += [Case("random-32-32-10", "random-32-32-10-random-1", n) for n in (100, 200, 400)]
    cases += [
        Case("warehouse-10-20-10-2-1", f"warehouse-10-20-10-2-1-random-{s}", n)
        for n in (200, 500, 1000)
        for s in range(1, 26)
    ]
    cases += [Case("den520d", "den520d-random-1", n) for n in (200, 500, 1000)]
    return cases


def quick_suite() -> list[Case]:
    """A few instances of each map, for a first look in minutes."""
    return [Case("random-32-32-20", "random-32-32-20-random-1", n) for n in (100, 200, 400)] + [
        Case("random-32-32-10", "random-32-32-10-random-1", 400),
        Case("warehouse-10-20-10-2-1", "warehouse-10-20-10-2-1-random-1", 500),
        Case("den520d", "den520d-random-1", 500),
    ]


def light_suite() -> list[Case]:
    """Light traffic (5 to 50 AGVs), where the paper says its planner works."""
    sizes = (5, 10, 20, 50)
    cases = [
        Case("random-32-32-20", f"random-32-32-20-random-{s}", n) for s in (1, 2) for n in sizes
    ]
    cases += [
        Case("warehouse-10-20-10-2-1", f"warehouse-10-20-10-2-1-random-{s}", n)
        for n in sizes
        for s in range(1, 11)
    ]
    cases += [Case("den520d", "den520d-random-1", n) for n in sizes]
    return cases


def smoke_suite() -> list[Case]:
    """One small instance: checks that the benchmark runs (used by the tests)."""
    return [Case("random-32-32-20", "random-32-32-20-random-1", 20)]


SUITES: dict[str, Callable[[], list[Case]]] = {
    "default": default_suite,
    "quick": quick_suite,
    "light": light_suite,
    "smoke": smoke_suite,
}


@dataclass(frozen=True)
class Run:
    """The outcome of one planner on one case."""

    planner: str
    map_name: str
    scen_name: str
    agents: int
    solved: bool
    deadlock: bool
    time_to_first_s: float
    comp_time_s: float
    soc: int
    soc_lb: int
    makespan: int
    makespan_lb: int
    error: str = ""


def run_case(shared: Path, case: Case, planner: str, time_limit: float, seed: int) -> Run:
    """Plan one case and report it."""
    bench = shared / "benchmarks" / "movingai"
    graph = load_floor(bench / "maps" / f"{case.map_name}.map").graph
    scen = read_scen(bench / "scen" / f"{case.scen_name}.scen")
    m = graph.shape[1]
    n = case.agents
    instance = Instance(
        graph,
        scen.starts[:n, 0] * m + scen.starts[:n, 1],
        scen.goals[:n, 0] * m + scen.goals[:n, 1],
    )
    try:
        result = plan(instance, PlanOptions(planner=planner, time_limit=time_limit, seed=seed))
    except PlanValidationError as exc:  # a planner bug: record it loudly, go on with the suite
        return Run(
            planner,
            case.map_name,
            case.scen_name,
            n,
            False,
            False,
            float("nan"),
            float("nan"),
            0,
            0,
            0,
            0,
            error=str(exc),
        )
    return Run(
        planner,
        case.map_name,
        case.scen_name,
        n,
        result.solved,
        result.deadlock,
        result.time_to_first,
        result.comp_time,
        result.sum_of_costs,
        result.info["soc_lb"],
        result.makespan,
        result.info["makespan_lb"],
    )


def run_suite(
    shared: Path, cases: list[Case], planners: list[str], time_limit: float, seed: int
) -> Iterator[Run]:
    """Every planner on every case, one after the other (planners use one core each).

    plan() compiles its kernels before its clock starts, so no run pays for compiling."""
    for planner in planners:
        for case in cases:
            yield run_case(shared, case, planner, time_limit, seed)


@dataclass(frozen=True)
class Row:
    """Figures of one planner on one map and number of agents."""

    planner: str
    map_name: str
    agents: int
    instances: int
    success: float
    deadlock_share: float
    first_mean_s: float
    first_max_s: float
    soc_ratio: float
    makespan_ratio: float


def summarise(runs: list[Run]) -> list[Row]:
    """One row per planner, map and agent count; ratios over the solved instances."""
    groups: dict[tuple[str, str, int], list[Run]] = {}
    for r in runs:
        groups.setdefault((r.planner, r.map_name, r.agents), []).append(r)
    rows = []
    for (planner, map_name, agents), group in groups.items():
        solved = [r for r in group if r.solved]
        nan = float("nan")
        rows.append(
            Row(
                planner,
                map_name,
                agents,
                len(group),
                len(solved) / len(group),
                sum(r.deadlock for r in group) / len(group),
                statistics.fmean(r.time_to_first_s for r in solved) if solved else nan,
                max((r.time_to_first_s for r in solved), default=nan),
                statistics.fmean(r.soc / r.soc_lb for r in solved) if solved else nan,
                statistics.fmean(r.makespan / r.makespan_lb for r in solved) if solved else nan,
            )
        )
    return rows


def as_dicts(items: list[Run] | list[Row]) -> list[dict[str, object]]:
    """Dataclasses as plain dictionaries, for JSON and CSV."""
    return [asdict(x) for x in items]
