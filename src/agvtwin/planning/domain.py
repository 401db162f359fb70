"""The words of the second control layer: instances, configurations, plans.

A planning instance is a floor graph with one start and one goal zone per AGV. A configuration
holds one zone per AGV; a plan is the sequence of configurations, one per discrete step, from
the starts to the goals. Zones are the floor's flat indices ``a*m + b`` throughout, so a plan
can be checked against the graph and drawn on the map without translation.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from agvtwin.errors import PlanError
from agvtwin.floor.graph import FloorGraph

Config = NDArray[np.int64]
"""One zone (flat index) per AGV: shape ``(N,)``."""

Plan = NDArray[np.int64]
"""Configurations over time: shape ``(T + 1, N)``; row 0 is the starts, the last row the goals."""


@dataclass(frozen=True, eq=False)
class Instance:
    """What to plan: a floor and, per AGV, a start and a goal zone.

    Raises:
        PlanError: if a start or goal is not a free zone, or two AGVs share a start or a goal.
    """

    graph: FloorGraph
    starts: Config
    goals: Config

    def __post_init__(self) -> None:
        for name, given in (("starts", self.starts), ("goals", self.goals)):
            array = np.asarray(given)
            if array.size and not np.issubdtype(array.dtype, np.integer):
                raise PlanError(f"{name} must be zone indices (integers), not {array.dtype}")
            if array.ndim != 1:
                raise PlanError(f"{name} must be a flat list of zone indices, one per AGV")
        starts = np.asarray(self.starts, dtype=np.int64)
        goals = np.asarray(self.goals, dtype=np.int64)
        object.__setattr__(self, "starts", starts)
        object.__setattr__(self, "goals", goals)
        if starts.shape != goals.shape or starts.ndim != 1:
            raise PlanError(f"{starts.size} starts but {goals.size} goals: one of each per AGV")
        for name, zones in (("start", starts), ("goal", goals)):
            bad = [int(z) for z in zones if not self.graph.is_free(int(z))]
            if bad:
                agent = int(np.flatnonzero(zones == bad[0])[0])
                where = self.graph.zone(bad[0]) if 0 <= bad[0] < self.graph.n_zones else bad[0]
                raise PlanError(
                    f"AGV {agent}'s {name} zone {where} is not a free zone of the floor"
                )
            values, counts = np.unique(zones, return_counts=True)
            if (counts > 1).any():
                zone = int(values[np.argmax(counts > 1)])
                agents = np.flatnonzero(zones == zone).tolist()
                raise PlanError(
                    f"AGVs {agents} share the {name} zone {self.graph.zone(zone)}; each needs "
                    "its own"
                )

    @property
    def n_agents(self) -> int:
        """Number of AGVs."""
        return int(self.starts.size)


@dataclass(frozen=True)
class PlanOptions:
    """Per-call options of :func:`agvtwin.planning.plan`.

    Attributes:
        planner: name of the planner (see :data:`agvtwin.planning.PLANNERS`).
        time_limit: seconds the planner may spend (anytime planners improve until then).
        seed: seed of every random choice, so that a plan can be reproduced.
    """

    planner: str = "lacam"
    time_limit: float = 10.0
    seed: int = 0


@dataclass(frozen=True, eq=False)
class PlanResult:
    """What a planner returns.

    Attributes:
        plan: ``(T + 1, N)`` zones per step, validated; empty ``(0, N)`` when not solved.
        solved: True when ``plan`` leads every AGV to its goal.
        planner: the planner's name.
        comp_time: seconds spent planning.
        time_to_first: seconds until the first solution (anytime planners), else ``comp_time``.
        deadlock: True when the planner gave up because AGVs block each other for good
            (the ``paper`` planner's failure mode).
        info: planner-specific figures (expanded nodes, iterations, ...).
    """

    plan: Plan
    solved: bool
    planner: str
    comp_time: float
    time_to_first: float
    deadlock: bool = False
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def makespan(self) -> int:
        """Steps until the last AGV arrives for good (0 when not solved)."""
        return max(0, int(self.plan.shape[0]) - 1) if self.solved else 0

    @property
    def sum_of_costs(self) -> int:
        """Sum over AGVs of the step after which each stays at its goal for good."""
        if not self.solved:
            return 0
        return int(arrival_times(self.plan).sum())


def arrival_times(plan: Plan) -> NDArray[np.int64]:
    """Per AGV, the first step from which it stays at its goal until the end of the plan."""
    at_goal = plan == plan[-1]
    # the last step at which an AGV is not at its goal, plus one
    away = ~at_goal
    last_away = np.where(away.any(axis=0), plan.shape[0] - 1 - np.argmax(away[::-1], axis=0), -1)
    return (last_away + 1).astype(np.int64)
