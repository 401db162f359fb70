"""The second control layer's words: missions, route entries, steps, notices, what a run
counts, and :class:`Vehicles`, what the layer asks of the vehicles below it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class Mission:
    """One transport order.

    Attributes:
        id: its number, in release order.
        release: seconds after the start at which it becomes known.
        origin: the station it is picked up at.
        destination: the station it is delivered to.
    """

    id: int
    release: float
    origin: str
    destination: str


@dataclass(frozen=True)
class Dwell:
    """A route entry: stop at the zone centre for ``seconds`` (a station visit; on a charger,
    ``mission`` is -1 and the AGV charges until its target or the time is up)."""

    seconds: float
    mission: int
    delivery: bool
    charge: bool = False


@dataclass(frozen=True)
class Step:
    """One node of an AGV's order: drive into zone ``vertex``, or (``dwell`` given) stand
    there for a station visit. ``index`` counts the AGV's steps since its order began (node
    ``index`` has sequence id ``2 * index``)."""

    index: int
    vertex: int
    dwell: Dwell | None = None

    @property
    def action(self) -> str | None:
        """The visit's action: ``pick``, ``drop``, ``charge`` (None: a zone entry)."""
        if self.dwell is None:
            return None
        if self.dwell.charge:
            return "charge"
        return "drop" if self.dwell.delivery else "pick"


@dataclass(frozen=True)
class Notice:
    """Something the fleet did that the twin hears of (the second layer's outbox).

    ``what`` is one of ``assigned`` (``value``: the mission), ``delivered`` (the mission),
    ``withdrawn`` (the mission), ``charging`` (the charger's name), ``charged``,
    ``replanned`` (the zone that was closed).
    """

    t: float
    agv: int
    what: str
    value: int | str | None = None


@dataclass
class Metrics:
    """What a run measured: the second layer counts missions, plan steps and closures, the
    vehicles below it collisions, stops and charges."""

    missions_released: int = 0
    missions_completed: int = 0
    mission_seconds: list[float] = field(default_factory=list)
    collisions: int = 0
    obstacle_contacts: int = 0
    safety_stops: int = 0
    deadlocks: int = 0
    plan_steps: int = 0
    plan_seconds: float = 0.0
    charging_events: int = 0
    replans: int = 0
    map_changes: int = 0
    min_soc: float = 1.0


class Vehicles(Protocol):
    """What the second layer asks of the layer below it: the simulated fleet's first layer
    (:class:`agvtwin.sim.first_layer.FirstLayer`), or vehicles that run their own and report
    (:class:`agvtwin.control.master.MasterControl`).

    Each AGV's planned steps wait in :attr:`agvtwin.control.runtime.Control.route` until the
    vehicles' side takes them (from the front); what it has taken is its own.
    """

    def holds(self, i: int, v: int) -> bool:
        """Whether AGV i may drive into zone v now, as the vehicle knows it."""
        ...

    def taken(self, i: int) -> list[int]:
        """The zones AGV i stands in and has taken from its plan, in order (vertex ids)."""
        ...

    def cut(self, i: int, closed: NDArray[np.bool_]) -> int | None:
        """Cut what AGV i has taken of its plan (and, through the second layer, its route)
        before the first zone of ``closed`` on it; returns the zone where its plan now ends,
        None when no closed zone lies on it (nothing is cut)."""
        ...
