"""The second layer's runtime on its own: plan steps made in the worker thread."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from agvtwin.control.runtime import Control, ControlOptions
from agvtwin.control.words import Mission
from tests.planning.conftest import floor

LAYOUT = ["........", "........", "........"]
STATIONS = {"a": (0, 0), "b": (0, 7)}
STARTS = [(2, 0), (2, 7)]
MISSIONS = [Mission(0, 0.0, "a", "b"), Mission(1, 0.0, "b", "a")]


class Standing:
    """Vehicles that take nothing from their routes: the routes show every plan step."""

    def __init__(self, control: Control) -> None:
        self.control = control

    def holds(self, i: int, v: int) -> bool:
        return self.control.reservations.holds(i, v)

    def taken(self, i: int) -> list[int]:
        return [int(self.control.starts[i])]

    def cut(self, i: int, closed: NDArray[np.bool_]) -> int | None:
        return None


def _control(background: bool) -> Control:
    c = Control(
        floor(LAYOUT), STATIONS, STARTS, MISSIONS, 1.0, ControlOptions(background=background)
    )
    c.attach(Standing(c))
    return c


def _routes(c: Control) -> list[list[object]]:
    return [list(r) for r in c.route]


def test_a_plan_step_made_in_the_worker_is_the_one_made_at_once_and_applied_a_step_later() -> None:
    at_once, worker = _control(False), _control(True)
    try:
        at_once.step(0.0)
        worker.step(0.0)
        assert worker.planning and not any(worker.route)  # asked for, not yet applied
        worker.settle(timeout=60)
        worker.step(0.1)
        assert not worker.planning and worker.dropped == 0
        assert _routes(worker) == _routes(at_once) and any(at_once.route)
        assert np.array_equal(worker.front, at_once.front)
    finally:
        worker.close()


def test_a_plan_step_the_fleet_moved_on_from_is_dropped_and_planned_again() -> None:
    c = _control(True)
    try:
        c.step(0.0)
        closed = np.zeros(c.lattice.n_vertices, dtype=np.bool_)
        closed[c.lattice.vertex_of_zone[1 * 8 + 3]] = True  # the floor changed meanwhile
        c.close_zones(closed)
        c.settle(timeout=60)
        c.step(0.1)
        assert c.dropped == 1 and not any(c.route)  # planned on the floor as it was: dropped
        for k in range(2, 40):
            c.step(k * 0.1)
            c.settle(timeout=60)
        planned = {e for r in c.route for e in r if isinstance(e, int)}
        assert planned and not closed[list(planned)].any()
    finally:
        c.close()
