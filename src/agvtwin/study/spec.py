"""What-if study files: a matrix of scenarios x planners x fleet sizes x parameter values x
seeds, and the runs it expands to.

A study file (YAML)::

    name: fleet-sizing
    scenarios: [aws-warehouse]          # shipped names, or files relative to the study file
    planners: [epibt]
    agvs: [10, 20, 30]
    parameters:                         # optional; each a list of values, all combined
      chargers: [1, 2]                  # keep the first k of the scenario's chargers
      zone_size: [1.0]                  # metres (stations and starts given by x, y move along)
      mission_rate: [1.0, 1.5]          # times the scenario's missions per hour
      wait: [1.0]                       # W of eq. (1): the cost of waiting in a zone
    seeds: [0, 1]
    duration: 1800                      # simulated seconds per run (default: the scenario's)
    target_throughput: 300              # missions per hour the report sizes the fleet for

:func:`expand` turns it into :class:`Run` s, each named by a :attr:`Run.key` that stays the
same from one expansion to the next (what a resumed study skips by).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from agvtwin.errors import AgvtwinError
from agvtwin.sim.engine import SIM_PLANNERS
from agvtwin.sim.scenario import ScenarioError, find_scenario, load_yaml_model

PARAMETERS = ("chargers", "zone_size", "mission_rate", "wait")
"""The parameters a study may vary (besides scenario, planner, fleet size and seed)."""


class StudyError(AgvtwinError):
    """A study file is missing, malformed or names what does not exist."""


class Parameters(BaseModel):
    """The values each varied parameter takes (left out: the scenario's own)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    chargers: list[Annotated[int, Field(ge=0)]] | None = None
    zone_size: list[Annotated[float, Field(gt=0)]] | None = None
    mission_rate: list[Annotated[float, Field(gt=0)]] | None = None
    wait: list[Annotated[float, Field(ge=0)]] | None = None

    @field_validator("chargers", "zone_size", "mission_rate", "wait")
    @classmethod
    def _not_empty(cls, values: list[float] | None) -> list[float] | None:
        if values is not None and not values:
            raise ValueError("give at least one value, or leave the parameter out")
        if values is not None and len(set(values)) != len(values):
            raise ValueError("a value is given twice")
        return values


class Study(BaseModel):
    """A whole study file."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: Annotated[str, Field(min_length=1)]
    description: str = ""
    scenarios: Annotated[list[str], Field(min_length=1)]
    planners: Annotated[list[Literal[SIM_PLANNERS]], Field(min_length=1)]  # type: ignore[valid-type]
    agvs: Annotated[list[Annotated[int, Field(ge=1)]], Field(min_length=1)]
    parameters: Parameters = Parameters()
    seeds: Annotated[list[int], Field(min_length=1)] = [0]
    duration: Annotated[float, Field(gt=0)] | None = None
    target_throughput: Annotated[float, Field(gt=0)] | None = None
    soc_every: Annotated[float, Field(gt=0)] = 60.0
    """Seconds between the samples of the fleet's state of charge."""


@dataclass(frozen=True)
class Run:
    """One cell of the matrix: a scenario file run with these settings."""

    scenario: str
    """The scenario's name (for tables)."""
    path: str
    """Its file."""
    planner: str
    agvs: int
    seed: int
    duration: float | None
    parameters: tuple[tuple[str, float], ...] = ()
    soc_every: float = 60.0

    @property
    def key(self) -> str:
        """The run's name: every setting that makes it this run, readable."""
        settings = [self.scenario, self.planner, f"agvs={self.agvs}"]
        settings += [f"{name}={value:g}" for name, value in self.parameters]
        settings += [f"seed={self.seed}"]
        if self.duration is not None:
            settings.append(f"duration={self.duration:g}")
        return "|".join(settings)

    def value(self, name: str) -> float | None:
        """The value this run gives parameter ``name`` (None: the scenario's own)."""
        return dict(self.parameters).get(name)


def load_study(path: Path) -> Study:
    """Read and check a study file; its scenarios must exist."""
    study = load_yaml_model(path, Study, StudyError, "study", "name:, scenarios:, planners:")
    for name in study.scenarios:
        scenario_path(name, path.parent)  # every scenario is there before anything runs
    return study


def scenario_path(name: str, base: Path) -> Path:
    """A study's scenario: a shipped one by name, else a file relative to the study."""
    candidate = Path(name) if Path(name).is_absolute() else base / name
    try:
        return find_scenario(str(candidate) if candidate.is_file() else name)
    except ScenarioError as exc:
        raise StudyError(f"scenario {name!r} of the study: {exc}") from exc


def expand(study: Study, base: Path) -> list[Run]:
    """Every run of the study, in a fixed order (scenario, planner, parameters, fleet size,
    seed)."""
    varied = [(name, getattr(study.parameters, name)) for name in PARAMETERS]
    varied = [(name, values) for name, values in varied if values is not None]
    names = [name for name, _ in varied]
    runs = []
    for scenario in study.scenarios:
        path = scenario_path(scenario, base)
        label = path.stem
        for planner in study.planners:
            for values in itertools.product(*(v for _, v in varied)):
                parameters = tuple(zip(names, (float(v) for v in values), strict=True))
                for agvs in study.agvs:
                    for seed in study.seeds:
                        runs.append(Run(label, str(path), planner, agvs, seed, study.duration,
                                        parameters, study.soc_every))  # fmt: skip
    return runs
