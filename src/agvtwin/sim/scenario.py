"""Scenario files: a floor, its stations, a fleet and its missions in one YAML file.

A scenario names everything a simulation needs; :func:`load_scenario` validates the file with
pydantic (every problem is reported with its path in the file, e.g.
``fleet.agv.max_speed: Input should be greater than 0``) and :func:`resolve` turns it into the
engine's :class:`~agvtwin.sim.engine.Setup`. The package ships scenarios by name
(:func:`shipped_scenarios`); ``agvtwin scenarios`` lists them.

```yaml
name: my-hall
floor: {map: maps/hall.yaml, zone_size: 1.0}   # a path relative to this file, or "example"
stations:
  - {name: press, zone: [4, 7]}                 # zone (row, column) ...
  - {name: dock, x: 12.5, y: 3.5}               # ... or a world position in metres
  - {name: rack, zone: [2, 3], parameters: {stationType: rack, loadType: EPAL}}  # VDA 5050
fleet: {count: 4, agv: {max_speed: 1.2}}        # starts: zones or station names (optional)
missions:
  per_hour: {press: {dock: 20}, dock: {press: 20}}
  dwell: 10
duration: 3600
```
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import fields
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal, TypeVar

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from agvtwin.errors import AgvtwinError, describe_validation_error
from agvtwin.floor.example import example_map_path
from agvtwin.floor.model import FloorModel, FloorOptions, load_floor
from agvtwin.physical.model import AgvParams
from agvtwin.physical.sensor import RangeSensor
from agvtwin.sim.engine import SIM_PLANNERS, Setup, SimOptions
from agvtwin.sim.link import LinkOptions
from agvtwin.sim.missions import listed_missions, matrix_missions
from agvtwin.sim.world import Pallet, Walker, World

HEADINGS = {"E": 0, "S": 1, "W": 2, "N": 3}


M = TypeVar("M", bound=BaseModel)


class ScenarioError(AgvtwinError):
    """A scenario file is missing, not YAML, or does not describe a runnable scenario."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class FloorSpec(_Strict):
    """The floor: a map file and how to cut it into zones."""

    map: str = "example"
    zone_size: Annotated[float, Field(gt=0)] = 1.0
    wait: Annotated[float, Field(ge=0)] = 1.0
    free_fraction: Annotated[float, Field(gt=0, le=1)] = 1.0
    align: bool = False
    largest_component: bool = True


class StationSpec(_Strict):
    """A named place: by zone ``[row, column]`` or by world position ``x``, ``y`` (metres).

    ``parameters`` go with the ``pick`` and ``drop`` actions a VDA 5050 vehicle does there,
    as the specification names them (``stationType``, ``loadType``, ``loadId``, ...): a
    vehicle whose factsheet requires one the station does not give is not sent there."""

    name: Annotated[str, Field(min_length=1)]
    kind: str = "station"
    zone: tuple[int, int] | None = None
    x: float | None = None
    y: float | None = None
    parameters: dict[Annotated[str, Field(min_length=1)], str | bool | int | float] = {}

    @model_validator(mode="after")
    def _one_position(self) -> StationSpec:
        by_zone = self.zone is not None
        by_position = self.x is not None or self.y is not None
        if by_zone == by_position or (by_position and (self.x is None or self.y is None)):
            raise ValueError("give either zone: [row, column] or both x and y")
        return self


class AgvSpec(_Strict):
    """AGV parameters (any left out keep the MiR100-like defaults)."""

    max_speed: Annotated[float, Field(gt=0)] = AgvParams.max_speed
    acceleration: Annotated[float, Field(gt=0)] = AgvParams.acceleration
    brake_deceleration: Annotated[float, Field(gt=0)] = AgvParams.brake_deceleration
    lateral_acceleration: Annotated[float, Field(gt=0)] = AgvParams.lateral_acceleration
    turn_rate: Annotated[float, Field(gt=0)] = AgvParams.turn_rate
    footprint_radius: Annotated[float, Field(gt=0)] = AgvParams.footprint_radius
    safety_gap: Annotated[float, Field(ge=0)] = AgvParams.safety_gap
    can_spin: bool = AgvParams.can_spin
    battery_wh: Annotated[float, Field(gt=0)] = AgvParams.battery_wh
    idle_w: Annotated[float, Field(ge=0)] = AgvParams.idle_w
    wh_per_m: Annotated[float, Field(ge=0)] = AgvParams.wh_per_m
    charging_w: Annotated[float, Field(gt=0)] = AgvParams.charging_w


Share = Annotated[float, Field(ge=0, le=1)]


NAME = r"^[A-Za-z0-9][A-Za-z0-9._:-]*$"
"""What an AGV's name in the twin may be (it is part of the API's paths)."""
TOPIC_LEVEL = r"^[^/$#+]+$"
"""What a VDA 5050 topic level may be (no ``/``, ``$``, ``#`` or ``+``)."""


class VehicleSpec(_Strict):
    """One VDA 5050 vehicle of the fleet: its manufacturer and serial number, as its topics
    and headers carry them, and its name in the twin (default: its serial number, or
    ``MANUFACTURER:SERIAL`` when another vehicle has that serial number too)."""

    manufacturer: Annotated[str, Field(pattern=TOPIC_LEVEL)]
    serial_number: Annotated[str, Field(pattern=TOPIC_LEVEL)]
    name: Annotated[str, Field(pattern=NAME)] | None = None


class FleetSpec(_Strict):
    """The fleet: how many AGVs, where they start (zones or station names; default: spread
    over free zones that are not stations, by the seed), their heading, their batteries'
    state of charge at the start (one share for all, or one per AGV) and parameters. With
    ``vehicles`` (VDA 5050: each vehicle's manufacturer and serial number) the fleet is
    those, and ``count`` their number; else the master drives ``agv-1``, ``agv-2``, ...
    of whichever manufacturer is heard first."""

    count: Annotated[int, Field(ge=1)] = 1
    starts: list[tuple[int, int] | str] | None = None
    heading: Literal["E", "S", "W", "N"] = "E"
    charge: Share | list[Share] = 1.0
    agv: AgvSpec = AgvSpec()
    vehicles: Annotated[list[VehicleSpec], Field(min_length=1)] | None = None

    @model_validator(mode="before")
    @classmethod
    def _count_the_vehicles(cls, data: Any) -> Any:
        if isinstance(data, dict) and isinstance(data.get("vehicles"), list):
            data = {"count": len(data["vehicles"]), **data}
        return data

    @model_validator(mode="after")
    def _vehicles_are_the_fleet(self) -> FleetSpec:
        if self.vehicles is None:
            return self
        if self.count != len(self.vehicles):
            raise ValueError(f"count is {self.count}, but {len(self.vehicles)} vehicles are listed")
        pairs = [(v.manufacturer, v.serial_number) for v in self.vehicles]
        twice = sorted({f"{m}/{s}" for m, s in pairs if pairs.count((m, s)) > 1})
        if twice:
            raise ValueError(f"vehicles listed twice: {', '.join(twice)}")
        names = vehicle_names(self.vehicles)
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise ValueError(f"vehicle names given twice: {', '.join(twice)}")
        return self

    @model_validator(mode="after")
    def _starts_match(self) -> FleetSpec:
        if self.starts is not None and len(self.starts) != self.count:
            raise ValueError(f"{len(self.starts)} starts given for {self.count} AGVs")
        if isinstance(self.charge, list) and len(self.charge) != self.count:
            raise ValueError(f"{len(self.charge)} charges given for {self.count} AGVs")
        return self


def vehicle_names(vehicles: Sequence[VehicleSpec]) -> list[str]:
    """The listed vehicles' names in the twin: each one's ``name``, else its serial number,
    else (another has that serial number too) ``MANUFACTURER:SERIAL``."""
    serials = [v.serial_number for v in vehicles]
    return [
        v.name or (v.serial_number if serials.count(v.serial_number) == 1
                   else f"{v.manufacturer}:{v.serial_number}")
        for v in vehicles
    ]  # fmt: skip


def fleet_identities(
    fleet: FleetSpec, count: int | None = None
) -> tuple[list[str], list[tuple[str | None, str]]]:
    """The fleet's names in the twin and each AGV's manufacturer (None: the first heard) and
    serial number; ``count`` overrides the scenario's number of AGVs where none are listed.

    Raises:
        ScenarioError: for a ``count`` other than the number of listed vehicles.
    """
    if fleet.vehicles is None:
        n = fleet.count if count is None else count
        names = [f"agv-{k + 1}" for k in range(n)]
        return names, [(None, name) for name in names]
    if count is not None and count != len(fleet.vehicles):
        raise ScenarioError(f"the scenario lists {len(fleet.vehicles)} vehicles: the fleet is "
                            f"those, not {count} AGVs")  # fmt: skip
    names = vehicle_names(fleet.vehicles)
    return names, [(v.manufacturer, v.serial_number) for v in fleet.vehicles]


class PalletSpec(_Strict):
    """A pallet put down in ``zone`` at ``appear`` s and taken away at ``remove`` s."""

    zone: tuple[int, int]
    appear: Annotated[float, Field(ge=0)] = 0.0
    remove: Annotated[float, Field(gt=0)] | None = None
    size: Annotated[float, Field(gt=0)] = 0.8

    @model_validator(mode="after")
    def _in_order(self) -> PalletSpec:
        if self.remove is not None and self.remove <= self.appear:
            raise ValueError(f"remove ({self.remove} s) must come after appear ({self.appear} s)")
        return self


class WalkerSpec(_Strict):
    """A person walking through ``waypoints`` (zones) from ``start`` s."""

    waypoints: Annotated[list[tuple[int, int]], Field(min_length=1)]
    speed: Annotated[float, Field(gt=0)] = 1.0
    radius: Annotated[float, Field(gt=0)] = 0.3
    start: Annotated[float, Field(ge=0)] = 0.0
    loop: bool = True


class ObstacleSpec(_Strict):
    """Things on the floor that are not on the map: the twin learns of them from the AGVs'
    range sensors."""

    pallets: list[PalletSpec] = []
    walkers: list[WalkerSpec] = []


class SensorSpec(_Strict):
    """The AGVs' range sensor."""

    range: Annotated[float, Field(gt=0)] = 5.0
    fov: Annotated[float, Field(gt=0, le=360)] = 270.0
    rays: Annotated[int, Field(ge=1)] = 91
    period: Annotated[float, Field(gt=0)] = 0.5


class ChargingSpec(_Strict):
    """The charging service (see :class:`agvtwin.twin.services.ReserveCharging`)."""

    reserve: Share = 0.15
    target: Share = 0.6
    max_seconds: Annotated[float, Field(gt=0)] = 1800.0

    @model_validator(mode="after")
    def _target_above_reserve(self) -> ChargingSpec:
        if self.target < self.reserve + 0.05:
            raise ValueError(
                f"target ({self.target}) must be at least 0.05 above reserve ({self.reserve}): "
                "an AGV charged to its reserve would be sent back to charge at once"
            )
        return self


class MonitorSpec(_Strict):
    """The deadlock and livelock monitor."""

    after: Annotated[float, Field(gt=0)] = 120.0


class FaultSpec(_Strict):
    """Fault detection."""

    silent_after: Annotated[float, Field(gt=0)] = 3.0
    stuck_after: Annotated[float, Field(gt=0)] = 90.0
    tolerance: Annotated[float, Field(gt=0)] = 0.5


class InjectSpec(_Strict):
    """A fault to inject into a simulated AGV (index from 0): ``silent`` (stops reporting)
    or ``stall`` (stops moving), from ``at`` for ``seconds``."""

    agv: Annotated[int, Field(ge=0)]
    at: Annotated[float, Field(ge=0)]
    seconds: Annotated[float, Field(gt=0)]
    kind: Literal["silent", "stall"] = "silent"


class OperatorSpec(_Strict):
    """An operator's action at ``at`` seconds: ``block`` or ``unblock`` a zone."""

    at: Annotated[float, Field(ge=0)]
    block: tuple[int, int] | None = None
    unblock: tuple[int, int] | None = None

    @model_validator(mode="after")
    def _one(self) -> OperatorSpec:
        if (self.block is None) == (self.unblock is None):
            raise ValueError("give either block: [row, column] or unblock: [row, column]")
        return self


class LinkSpec(_Strict):
    """The link between twin and vehicles (see :mod:`agvtwin.sim.link`): ``latency``
    seconds one way, and ``feedback`` seconds between pose reports when the twin runs the
    first layer."""

    latency: Annotated[float, Field(ge=0, le=10)] = 0.0
    feedback: Annotated[float, Field(gt=0, le=10)] = 0.1


class TwinSpec(_Strict):
    """The digital twin: timing (``recalculation``: seconds between regenerations of the
    graph, or ``auto`` from the floor's size and how many AGVs and people move on it), the
    AGVs' sensors, the services, faults to inject into simulated AGVs, an operator's
    scripted block and unblock actions, and which control layers run in the twin
    (``layers``: ``[second]``, the AGVs do their maneuvers on board, or ``[first, second]``,
    the twin sends trajectories) with the ``link`` to the vehicles."""

    layers: list[Literal["first", "second"]] = ["second"]
    link: LinkSpec = LinkSpec()
    cycle: Annotated[float, Field(gt=0)] = 0.5
    recalculation: Annotated[float, Field(gt=0)] | Literal["auto"] = "auto"
    forget_after: Annotated[float, Field(gt=0)] = 30.0
    state_interval: Annotated[float, Field(gt=0)] = 1.0
    sensor: SensorSpec | None = SensorSpec()
    charging: ChargingSpec = ChargingSpec()
    monitor: MonitorSpec = MonitorSpec()
    faults: FaultSpec = FaultSpec()
    inject: list[InjectSpec] = []
    operator: list[OperatorSpec] = []

    @model_validator(mode="after")
    def _second_in_twin(self) -> TwinSpec:
        if sorted(set(self.layers)) not in (["second"], ["first", "second"]):
            raise ValueError(
                f"layers {self.layers} cannot run in the twin: give [second] (the AGVs do "
                "their maneuvers on board) or [first, second] (the twin sends trajectories); "
                "the second layer always runs in the twin, it plans for the whole fleet"
            )
        return self

    @model_validator(mode="after")
    def _heard_often_enough(self) -> TwinSpec:
        if self.faults.silent_after <= self.state_interval + self.cycle:
            raise ValueError(
                f"faults.silent_after ({self.faults.silent_after} s) must be longer than "
                f"state_interval plus cycle ({self.state_interval + self.cycle:g} s), or every "
                "AGV would count as silent between its reports"
            )
        return self


class ListedMission(_Strict):
    """One mission: released ``at`` seconds, picked up at ``origin``, delivered to ``to``."""

    at: Annotated[float, Field(ge=0)] = 0.0
    origin: str
    destination: str


class MissionSpec(_Strict):
    """Missions: ``per_hour[origin][destination]`` (the origin/destination matrix), a
    ``list``, or both; ``dwell`` seconds at each station."""

    per_hour: dict[str, dict[str, Annotated[float, Field(ge=0)]]] = {}
    listed: Annotated[list[ListedMission], Field(alias="list")] = []
    dwell: Annotated[float, Field(ge=0)] = 10.0


class Scenario(_Strict):
    """A whole scenario file."""

    name: str = "scenario"
    description: str = ""
    floor: FloorSpec = FloorSpec()
    stations: list[StationSpec] = []
    fleet: FleetSpec = FleetSpec()
    missions: MissionSpec = MissionSpec()
    planner: Literal[SIM_PLANNERS] = "epibt"  # type: ignore[valid-type]
    seed: int = 0
    duration: Annotated[float, Field(gt=0)] = 3600.0
    dt: Annotated[float, Field(gt=0, le=0.1)] = 0.1
    deadlock_after: Annotated[float, Field(gt=0)] = 120.0
    obstacles: ObstacleSpec = ObstacleSpec()
    twin: TwinSpec = TwinSpec()

    @model_validator(mode="after")
    def _names(self) -> Scenario:
        names = [s.name for s in self.stations]
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise ValueError(f"station names must be unique; given twice: {', '.join(twice)}")
        known = set(names)
        used = {(a, "missions.per_hour") for a in self.missions.per_hour}
        used |= {(b, "missions.per_hour") for row in self.missions.per_hour.values() for b in row}
        used |= {(m.origin, "missions.list") for m in self.missions.listed}
        used |= {(m.destination, "missions.list") for m in self.missions.listed}
        used |= {(s, "fleet.starts") for s in self.fleet.starts or [] if isinstance(s, str)}
        unknown = sorted(f"{n!r} ({where})" for n, where in used if n not in known)
        if unknown:
            raise ValueError(f"unknown station(s): {', '.join(unknown)}")
        return self


def shipped_scenarios() -> dict[str, Path]:
    """The scenarios that ship with the package, by name."""
    folder = resources.files("agvtwin") / "data" / "scenarios"
    found: dict[str, Path] = {}
    for entry in sorted(folder.iterdir(), key=lambda e: e.name):
        if entry.name.endswith(".yaml"):
            found[entry.name.removesuffix(".yaml")] = Path(str(entry))
    return found


def find_scenario(name_or_path: str) -> Path:
    """A shipped scenario's file by name, or the given path."""
    shipped = shipped_scenarios()
    if name_or_path in shipped:
        return shipped[name_or_path]
    path = Path(name_or_path)
    if not path.is_file():
        raise ScenarioError(
            f"{name_or_path}: no such scenario file, and not a shipped scenario "
            f"({', '.join(shipped)}); see `agvtwin scenarios`"
        )
    return path


def load_scenario(path: Path) -> Scenario:
    """Read and validate a scenario file."""
    return load_yaml_model(path, Scenario, ScenarioError, "scenario", "name:, floor:, fleet:")


def load_yaml_model(
    path: Path, model: type[M], error: type[AgvtwinError], noun: str, keys: str
) -> M:
    """Read a YAML file into ``model``; every problem raises ``error`` with a message naming
    the file (and, for the model's checks, each field: see ``describe_validation_error``).
    ``noun`` and ``keys`` say what the file is (``scenario``, ``name:, floor:, fleet:``)."""
    try:
        raw = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise error(f"{path}: cannot read the {noun} ({exc.strerror})") from exc
    except yaml.YAMLError as exc:
        raise error(f"{path}: not valid YAML ({exc})") from exc
    if not isinstance(raw, dict):
        raise error(f"{path}: a {noun} is a YAML mapping ({keys}, ...)")
    try:
        return model.model_validate(raw)
    except ValidationError as exc:
        raise error(describe_validation_error(str(path), exc)) from exc


def map_path(scenario: Scenario, base: Path) -> Path:
    """The scenario's map file (``example``: the built-in factory floor)."""
    if scenario.floor.map == "example":
        return example_map_path()
    path = Path(scenario.floor.map)
    return path if path.is_absolute() else base / path


def resolve(
    scenario: Scenario,
    base: Path,
    agvs: int | None = None,
    duration: float | None = None,
    seed: int | None = None,
    planner: str | None = None,
    layers: Sequence[str] | None = None,
    latency: float | None = None,
) -> tuple[Setup, SimOptions, FloorModel]:
    """The engine's setup and options for a scenario (maps relative to ``base``), with
    command-line overrides of the fleet size, duration, seed, planner, the control layers in
    the twin and the link's latency."""
    f = scenario.floor
    floor = load_floor(
        map_path(scenario, base),
        FloorOptions(
            zone_size=f.zone_size, free_fraction=f.free_fraction, wait=f.wait, align=f.align,
            largest_component=f.largest_component,
        ),
    )  # fmt: skip
    graph = floor.graph
    stations: dict[str, tuple[int, int]] = {}
    for s in scenario.stations:
        if s.zone is not None:
            stations[s.name] = (int(s.zone[0]), int(s.zone[1]))
        else:
            assert s.x is not None and s.y is not None  # the model checks one of the two is given
            za, zb = graph.geometry.locate(s.x, s.y)
            stations[s.name] = (int(za), int(zb))
    for name, (a, b) in stations.items():
        rows, cols = graph.shape
        if not (0 <= a < rows and 0 <= b < cols and graph.free[a, b]):
            raise ScenarioError(
                f"station {name!r} is in zone ({a}, {b}), which is not a free zone of the floor "
                f"({rows} x {cols} zones of {f.zone_size:g} m)"
            )
    seed = scenario.seed if seed is None else seed
    count = scenario.fleet.count if agvs is None else agvs
    starts = _starts(scenario, stations, graph.free, count, seed, agvs is not None)
    params = AgvParams(
        **{fl.name: getattr(scenario.fleet.agv, fl.name) for fl in fields(AgvParams)}
    )
    duration = scenario.duration if duration is None else duration
    per_hour = scenario.missions.per_hour
    missions = matrix_missions(per_hour, duration, seed) if per_hour else []
    listed = [(m.at, m.origin, m.destination) for m in scenario.missions.listed]
    missions = listed_missions([(m.release, m.origin, m.destination) for m in missions] + listed)
    charge = scenario.fleet.charge
    charges = [float(c) for c in charge] if isinstance(charge, list) else [float(charge)] * count
    if len(charges) != count:  # the fleet was resized (--agvs): the list over again
        charges = [charges[i % len(charges)] for i in range(count)]
    obstacles = scenario.obstacles
    world = None
    if obstacles.pallets or obstacles.walkers or scenario.twin.sensor is not None:
        world = World(
            ~floor.grid.free_mask(), floor.grid.resolution, floor.zones.row0, floor.zones.col0,
            [Pallet((p.zone[0], p.zone[1]), p.appear, p.remove, p.size) for p in obstacles.pallets],
            [Walker(tuple((a, b) for a, b in w.waypoints), w.speed, w.radius, w.start, w.loop)
             for w in obstacles.walkers],
        )  # fmt: skip
    sensor = None
    if (spec := scenario.twin.sensor) is not None:
        sensor = RangeSensor(spec.range, spec.fov, spec.rays, spec.period)
    setup = Setup(
        graph, stations, starts, [HEADINGS[scenario.fleet.heading]] * count, params, missions,
        charges, world, sensor,
    )  # fmt: skip
    link = scenario.twin.link
    link_options = LinkOptions(
        tuple(scenario.twin.layers if layers is None else layers),
        link.latency if latency is None else latency, link.feedback,
    )  # fmt: skip
    options = SimOptions(
        dt=scenario.dt, duration=duration, dwell=scenario.missions.dwell,
        deadlock_after=scenario.deadlock_after, planner=planner or scenario.planner, seed=seed,
        link=link_options,
    )  # fmt: skip
    return setup, options, floor


def _starts(
    scenario: Scenario,
    stations: dict[str, tuple[int, int]],
    free: np.ndarray[Any, np.dtype[np.bool_]],
    count: int,
    seed: int,
    resized: bool,
) -> list[tuple[int, int]]:
    given = scenario.fleet.starts
    if given is not None and not resized:
        return [stations[s] if isinstance(s, str) else (int(s[0]), int(s[1])) for s in given]
    spare = free.copy()
    for a, b in stations.values():
        spare[a, b] = False
    zones = np.argwhere(spare)
    if count > len(zones):
        raise ScenarioError(
            f"{count} AGVs do not fit on the {len(zones)} free zones that are not stations"
        )
    pick = np.sort(np.random.default_rng(seed).choice(len(zones), size=count, replace=False))
    return [(int(a), int(b)) for a, b in zones[pick]]
