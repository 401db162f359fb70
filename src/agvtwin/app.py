"""The composition root: a scenario in, the simulated fleet, its twin and services wired up.

:func:`build` is the one place where the parts meet: the scenario gives the floor, the fleet
and its missions (:mod:`agvtwin.sim.scenario`), the simulation runs behind the vehicle
adapter (:mod:`agvtwin.adapters.sim`), and the twin (:mod:`agvtwin.twin.runtime`) runs the
services on it and stores its history. Started on a history that already has events, the run
continues where the twin left off: the fleet stands where the twin last saw it, with the
charge it last reported, and the missions not yet delivered are still to do.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from agvtwin.adapters.sim import InjectedFault, SimAdapter
from agvtwin.adapters.vda5050.fleet import Vda5050Fleet
from agvtwin.adapters.vda5050.mqtt import Broker, Client
from agvtwin.adapters.vda5050.orders import INTERFACE
from agvtwin.adapters.vda5050.restart import Takeover
from agvtwin.adapters.vda5050.restart import takeover as take_over_from
from agvtwin.control.master import MasterControl
from agvtwin.floor.model import FloorModel
from agvtwin.maneuver.trajectory import heading_of
from agvtwin.sim.engine import Setup, SimOptions, Simulation
from agvtwin.sim.scenario import Scenario, fleet_identities, resolve
from agvtwin.twin.events import (
    AlarmCleared,
    ChargingStopped,
    Event,
    FaultCleared,
    MissionFinished,
    MissionWithdrawn,
    PauseChanged,
)
from agvtwin.twin.history import History, HistoryError
from agvtwin.twin.model import TwinSnapshot, replay
from agvtwin.twin.runtime import Twin, TwinConfig, recalculation_interval
from agvtwin.twin.services import (
    FaultDetector,
    Kpis,
    OperatorScript,
    ProgressMonitor,
    ReserveCharging,
    Service,
)
from agvtwin.twin.vehicles import VehicleAdapter


@dataclass
class App:
    """A wired-up run: the fleet behind its adapter (the simulation, or vehicles on a broker),
    the twin."""

    scenario: Scenario
    floor: FloorModel
    setup: Setup
    sim: Simulation | None
    """The in-process simulation (None: a real fleet)."""
    adapter: VehicleAdapter
    twin: Twin
    options: SimOptions
    opened: Callable[[], None] = lambda: None
    """Called before the run starts (a real fleet: connect to the broker)."""
    closed: Callable[[], None] = lambda: None

    def run(self, progress: Callable[[float], None] | None = None) -> None:
        """Run to the end of the scenario's duration."""
        self.twin.run(self.options.duration, progress)


def master_control(setup: Setup, options: SimOptions, background: bool = True) -> MasterControl:
    """The second layer for a fleet of real vehicles, on a scenario's setup; it plans in a
    worker thread (``background``) while states come in, unless a test drives it step by step
    on a clock of its own."""
    control = replace(options.control, background=background)
    return MasterControl(setup.graph, setup.stations, setup.starts, setup.missions,
                         setup.params, control)  # fmt: skip


def build(
    scenario: Scenario,
    base: Path,
    agvs: int | None = None,
    duration: float | None = None,
    seed: int | None = None,
    planner: str | None = None,
    history: History | None = None,
    record_every: float | None = None,
    layers: Sequence[str] | None = None,
    latency: float | None = None,
) -> App:
    """Wire a scenario's run (see the module docstring); ``history`` may hold a run to go on
    with."""
    setup, options, floor = resolve(scenario, base, agvs, duration, seed, planner, layers, latency)
    if record_every is not None:
        options = replace(options, record_every=record_every)
    stored = list(history.events()) if history is not None else []  # read once
    if history is not None and stored:
        known = history.info().get("duration")
        if known is not None and known != options.duration:
            # the missions are drawn over the whole run: draw them as the history's run did,
            # and keep those released within this one
            first, _, _ = resolve(scenario, base, agvs, float(known), seed, planner)
            kept = [m for m in first.missions if m.release < options.duration]
            setup = replace(setup, missions=kept)
        setup, options = _resume(history, stored, setup, options, scenario.name)
    sim = Simulation(setup, options)
    t = scenario.twin
    faults = [InjectedFault(f.agv, f.at, f.seconds, f.kind) for f in t.inject]
    adapter = SimAdapter(sim, t.state_interval, faults)
    chargers = _chargers(scenario, setup)
    services = _services(scenario)
    interval = t.recalculation
    if interval == "auto":
        free_m2 = floor.graph.n_free * floor.graph.geometry.zone_size**2
        walkers = len(scenario.obstacles.walkers)
        interval = recalculation_interval(free_m2, sim.n, walkers, setup.params.max_speed)
        interval = max(interval, t.cycle)  # the twin cannot regenerate more often than it steps
    config = TwinConfig(t.cycle, float(interval), t.forget_after)
    twin = Twin(floor, adapter, chargers, setup.params, services, setup.sensor, history, config)
    if history is not None and not twin.resumed:
        history.set_info(
            scenario=scenario.name, seed=options.seed, agvs=sim.n, duration=options.duration,
            battery_wh=setup.params.battery_wh, reserve=t.charging.reserve,
            layers=list(options.link.layers), latency=options.link.latency,
        )  # fmt: skip
    if twin.resumed:  # the twin told its services what the history holds
        twin.record(restart_events(twin.snapshot))
    return App(scenario, floor, setup, sim, adapter, twin, options)


def build_fleet(
    scenario: Scenario,
    base: Path,
    broker: Broker,
    agvs: int | None = None,
    duration: float | None = None,
    seed: int | None = None,
    planner: str | None = None,
    history: History | None = None,
    interface: str = INTERFACE,
) -> App:
    """Wire the twin to a VDA 5050 fleet on ``broker``: the scenario gives the floor, the
    stations, the missions and the fleet (the vehicles it lists by manufacturer and serial
    number, else ``agv-1``, ``agv-2``, ... of the manufacturer heard first); the vehicles say
    where they are. The second layer runs in the master
    (:class:`~agvtwin.control.master.MasterControl`), the same planner and services as with the
    simulation. Started on a history that holds a run (the master was stopped or killed),
    it goes on from it (:mod:`agvtwin.adapters.vda5050.restart`): its time goes on from the
    history's last, the missions delivered are not given again, and those the vehicles had
    are settled from what each reports (delivered, carried on, or given again)."""
    names, vehicles = fleet_identities(scenario.fleet, agvs)
    setup, options, floor = resolve(scenario, base, agvs, duration, seed, planner)
    stored = list(history.events()) if history is not None else []  # read once
    takeover = None
    if history is not None and stored:
        known = history.info().get("duration")
        if known is not None and known != options.duration:  # missions drawn as before
            first, _, _ = resolve(scenario, base, agvs, float(known), seed, planner)
            setup = replace(setup, missions=[m for m in first.missions
                                             if m.release < options.duration])  # fmt: skip
        everything = list(setup.missions)
        setup, options, takeover = _take_over(history, stored, setup, options, scenario.name,
                                              names)  # fmt: skip
    master = master_control(setup, options)
    sites = {s.name: s.parameters for s in scenario.stations if s.kind != "charger"}
    fleet = Vda5050Fleet(master, names, scenario.name, interface=interface, stations=sites,
                         vehicles=vehicles)  # fmt: skip
    if takeover is not None:
        master.control.by_id.update({m.id: m for m in everything})  # done and taken over
        fleet.take_over(takeover)
    client = Client(broker, f"agvtwin-master-{os.getpid()}", on_message=fleet.receive,
                    subscriptions=fleet.subscriptions())  # fmt: skip
    fleet.publisher = client
    t = scenario.twin
    services = _services(scenario)
    config = TwinConfig(t.cycle, max(t.cycle, 2.0), t.forget_after)  # no scans: no regeneration
    twin = Twin(floor, fleet, _chargers(scenario, setup), setup.params, services, None, history,
                config)  # fmt: skip
    fleet.on_params = twin.use_params
    if twin.resumed:  # what the new master does not go on with (its missions: see above)
        lost = restart_events(twin.snapshot)
        twin.record([e for e in lost if not isinstance(e, MissionWithdrawn | PauseChanged)])
    if history is not None:
        runs = [*(takeover.runs if takeover is not None else ()), fleet.run]
        history.set_info(scenario=scenario.name, seed=options.seed, agvs=master.n,
                         duration=options.duration, battery_wh=setup.params.battery_wh,
                         reserve=t.charging.reserve, fleet=str(broker),
                         master_runs=sorted(runs))  # fmt: skip

    def closed() -> None:
        client.stop()
        master.close()

    return App(scenario, floor, setup, None, fleet, twin, options, client.start, closed)


def _chargers(scenario: Scenario, setup: Setup) -> dict[str, tuple[int, int]]:
    return {s.name: setup.stations[s.name] for s in scenario.stations if s.kind == "charger"}


def _services(scenario: Scenario) -> list[Service]:
    """The services a scenario's twin runs."""
    t = scenario.twin
    services: list[Service] = [
        ReserveCharging(t.charging.reserve, t.charging.target, t.charging.max_seconds),
        ProgressMonitor(t.monitor.after),
        FaultDetector(t.faults.silent_after, t.faults.stuck_after, t.faults.tolerance),
        Kpis(),
    ]
    if t.operator:
        actions: list[tuple[float, str, tuple[int, int]]] = []
        for a in t.operator:
            zone = a.block if a.block is not None else a.unblock
            assert zone is not None  # the scenario model checks one of the two is given
            actions.append((a.at, "block" if a.block is not None else "unblock", zone))
        services.append(OperatorScript(sorted(actions)))
    return services


def restart_events(snap: TwinSnapshot) -> list[Event]:
    """What a fleet started afresh from a twin's last state has lost: its missions (they are
    given again), its charging, its faults and alarms (the services look again), its
    pauses."""
    out: list[Event] = []
    for name, agv in sorted(snap.agvs.items()):
        if agv.mission is not None:
            out.append(MissionWithdrawn(snap.t, name, agv.mission))
        if agv.charger is not None:
            out.append(ChargingStopped(snap.t, name))
        if agv.fault is not None:
            out.append(FaultCleared(snap.t, name))
        if agv.alarm is not None:
            out.append(AlarmCleared(snap.t, name))
        if agv.paused:
            out.append(PauseChanged(snap.t, name, False))
    return out


def _same_run(
    history: History, stored: list[Event], options: SimOptions, scenario_name: str
) -> TwinSnapshot:
    """The twin in ``history`` (its ``stored`` events), checked to be of the same scenario
    and seed, and short of ``options.duration``."""
    info = history.info()
    asked = {"scenario": scenario_name, "seed": options.seed}
    for key, value in asked.items():
        if key in info and info[key] != value:
            raise HistoryError(
                f"{history.target}: the history is of a run with {key} {info[key]!r}, this one "
                f"has {value!r}; continue with the same (the missions depend on it) or use a "
                "new database"
            )
    snap = replay(stored)
    if snap.t >= options.duration:
        raise HistoryError(
            f"{history.target}: the history already reaches {snap.t:g} s; to go on, give a "
            f"duration beyond that (--duration)"
        )
    return snap


def _take_over(
    history: History,
    stored: list[Event],
    setup: Setup,
    options: SimOptions,
    scenario_name: str,
    names: Sequence[str],
) -> tuple[Setup, SimOptions, Takeover]:
    """The setup and options of a VDA 5050 master that goes on from an earlier run in
    ``history`` (its ``stored`` events), and what it takes over: the AGVs start where the
    twin last saw them, the missions delivered or given by then are not in the line."""
    snap = _same_run(history, stored, options, scenario_name)
    strangers = sorted(set(snap.agvs) - set(names))
    if strangers:
        raise HistoryError(
            f"{history.target}: the history is of a fleet with {strangers[0]}, which this "
            f"one ({', '.join(names)}) has not; use a new database or the same fleet"
        )
    takeover = take_over_from(stored, history.info().get("master_runs", []))
    starts = list(setup.starts)
    for k, name in enumerate(names):
        agv = snap.agvs.get(name)
        if agv is not None and agv.zone is not None:
            starts[k] = agv.zone
    done = takeover.delivered | takeover.given()
    missions = [m for m in setup.missions if m.id not in done]
    return (
        replace(setup, starts=starts, missions=missions),
        replace(options, start=snap.t),
        takeover,
    )


def _resume(
    history: History, stored: list[Event], setup: Setup, options: SimOptions, scenario_name: str
) -> tuple[Setup, SimOptions]:
    """The setup and options that go on from the twin in ``history`` (its ``stored``
    events)."""
    snap = _same_run(history, stored, options, scenario_name)
    names = [f"agv-{i + 1}" for i in range(len(setup.starts))]
    if set(snap.agvs) != set(names):
        raise HistoryError(
            f"{history.target}: the history is of a fleet of {len(snap.agvs)} AGVs, the "
            f"scenario has {len(names)}; use a new database or the same scenario"
        )
    starts: list[tuple[int, int]] = []
    headings: list[int] = []
    charges: list[float] = []
    odometers: list[float] = []
    for name in names:
        agv = snap.agvs[name]
        assert agv.zone is not None
        starts.append(agv.zone)
        yaw = agv.yaw - setup.graph.geometry.corner.yaw  # the zone grid's frame
        headings.append(heading_of(yaw))
        charges.append(agv.charge_wh / setup.params.battery_wh)
        odometers.append(agv.odometer_m)
    delivered = {e.mission for e in stored if isinstance(e, MissionFinished)}
    missions = [
        replace(m, release=max(m.release, snap.t)) for m in setup.missions if m.id not in delivered
    ]
    setup = replace(
        setup, starts=starts, headings=headings, charges=charges, missions=missions,
        odometers=odometers,
    )  # fmt: skip
    return setup, replace(options, start=snap.t)
