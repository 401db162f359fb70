"""One run of a study: a scenario with the run's settings, simulated through its twin, and
what it measured. A pure function of the run (same run, same seed: same figures, on any
machine or worker), so that it may run in any process of a pool or a cluster.
"""

from __future__ import annotations

import time
import traceback
from pathlib import Path
from typing import Any

import numpy as np

from agvtwin.app import build
from agvtwin.sim.engine import Simulation
from agvtwin.sim.report import report
from agvtwin.sim.scenario import Scenario, load_scenario
from agvtwin.study.spec import Run, StudyError

FIGURES = (
    "missions_released", "missions_completed", "throughput_per_hour", "mean_mission_seconds",
    "p95_mission_seconds", "deadlocks", "collisions", "safety_stops", "charging_events",
    "min_soc", "replans", "distance_m", "energy_wh", "plan_seconds", "sim_seconds",
    "wall_seconds",
)  # fmt: skip
"""The figures of :func:`agvtwin.sim.report.report` a study keeps for each run (``deadlocks``
counts the times an AGV was stuck for the scenario's ``deadlock_after`` seconds, a queue at a
busy station included)."""

STALLED_SHARE = 0.25
"""A run ends *deadlocked* when an AGV with work has made no progress for this share of the
run (and at least ``deadlock_after``): stuck for good, not waiting its turn."""


def with_settings(scenario: Scenario, run: Run) -> Scenario:
    """The scenario as the run changes it: its chargers (the first k kept), zone size,
    mission rate (the missions-per-hour matrix scaled) and W."""
    update: dict[str, Any] = {}
    floor: dict[str, float] = {}
    if (size := run.value("zone_size")) is not None:
        floor["zone_size"] = size
    if (wait := run.value("wait")) is not None:
        floor["wait"] = wait
    if floor:
        update["floor"] = scenario.floor.model_copy(update=floor)
    if (rate := run.value("mission_rate")) is not None:
        if not scenario.missions.per_hour:
            raise StudyError(f"{run.scenario} has no missions per hour for mission_rate to scale")
        scaled = {a: {b: n * rate for b, n in row.items()}
                  for a, row in scenario.missions.per_hour.items()}  # fmt: skip
        update["missions"] = scenario.missions.model_copy(update={"per_hour": scaled})
    if (count := run.value("chargers")) is not None:
        chargers = [s for s in scenario.stations if s.kind == "charger"]
        k = int(count)
        if k > len(chargers):
            raise StudyError(
                f"{run.scenario} has {len(chargers)} charger(s); the study asks for {k}: add "
                "chargers to the scenario (stations of kind charger)"
            )
        dropped = {s.name for s in chargers[k:]}
        update["stations"] = [s for s in scenario.stations if s.name not in dropped]
    return scenario.model_copy(update=update) if update else scenario


def run_one(run: Run) -> dict[str, Any]:
    """Simulate ``run`` and return its row: the settings, the figures, the fleet's state of
    charge over time (``soc``: ``[t, mean, min]`` every ``soc_every`` seconds) and the share
    of time an AGV stood in each zone (``occupancy``, rows x columns).

    Raises:
        StudyError (or any error of the scenario): the caller records it as a failed run.
    """
    path = Path(run.path)
    scenario = with_settings(load_scenario(path), run)
    app = build(scenario, path.parent, run.agvs, run.duration, run.seed, run.planner)
    sim = app.sim
    assert sim is not None  # build() simulates
    battery = sim.setup.params.battery_wh
    soc: list[list[float]] = []
    next_sample = [0.0]

    def sample(t: float) -> None:
        if t + 1e-9 >= next_sample[0]:
            share = sim.state.charge_wh / battery
            soc.append([round(t, 1), round(float(share.mean()), 4), round(float(share.min()), 4)])
            next_sample[0] += run.soc_every

    sample(sim.t)
    t0 = time.perf_counter()
    app.run(sample)
    figures = report(sim, time.perf_counter() - t0)
    row: dict[str, Any] = settings(run)
    row.update({name: figures[name] for name in FIGURES})
    stalled = stalled_seconds(sim)
    window = max(sim.options.deadlock_after, STALLED_SHARE * (sim.t - sim.options.start))
    row["stuck_at_end"] = int((stalled >= sim.options.deadlock_after).sum())
    row["deadlocked"] = bool((stalled >= window).any())
    row["alarms"] = app.twin.summary()["monitor"]["alarms"]  # type: ignore[index]
    row["soc"] = soc
    occupancy = figures["zone_occupancy"]
    assert isinstance(occupancy, dict)
    row["occupancy"] = occupancy["share"]
    return row


def stalled_seconds(sim: Simulation) -> np.ndarray[Any, np.dtype[np.float64]]:
    """How long each AGV has gone without progress at the end of the run: standing with a
    route to drive, or with work and getting no nearer its station (0 for the idle)."""
    c = sim.control
    since = np.minimum(sim.last_progress, np.where(c.working, c.nearer_at, sim.t))
    return np.asarray(sim.t - since, dtype=np.float64)


def settings(run: Run) -> dict[str, Any]:
    """The columns that say which run a row is."""
    row: dict[str, Any] = {"key": run.key, "scenario": run.scenario, "planner": run.planner,
                           "agvs": run.agvs, "seed": run.seed}  # fmt: skip
    row.update({name: value for name, value in run.parameters})
    return row


def run_safely(run: Run) -> dict[str, Any]:
    """:func:`run_one`, with an error turned into a failed row (``error`` and ``trace``)
    instead of raised: one bad run must not end a study."""
    try:
        row = run_one(run)
    except Exception as exc:  # recorded, and the study goes on
        row = settings(run)
        row["error"] = f"{type(exc).__name__}: {exc}"
        row["trace"] = traceback.format_exc(limit=8)
        return row
    row["error"] = None
    return row
