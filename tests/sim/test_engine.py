"""The whole stack in one process: plans, maneuvers and physics stay consistent."""

import numpy as np
import pytest

from agvtwin.errors import ParameterError
from agvtwin.physical import AgvParams, contacts
from agvtwin.sim.engine import Setup, SimOptions, Simulation
from agvtwin.sim.missions import listed_missions, matrix_missions
from agvtwin.sim.report import report
from agvtwin.sim.traffic import break_cycles
from tests.planning.conftest import floor


def _run(layout, stations, starts, missions, duration=300.0, planner="epibt", params=None):
    setup = Setup(
        floor(layout), stations, starts, [0] * len(starts), params or AgvParams(), missions
    )
    sim = Simulation(setup, SimOptions(duration=duration, planner=planner, dwell=2.0))
    _rows, cols = setup.graph.shape
    worst = 0
    while sim.ticks < round(duration / sim.options.dt):
        sim.tick()
        a = np.floor(-sim.state.y / 1.0).astype(int)
        b = np.floor(sim.state.x / 1.0).astype(int)
        worst = max(worst, np.bincount(a * cols + b).max())  # AGV centres per zone
        assert contacts(sim.state, sim.params) == 0
    return sim, worst


def test_agvs_pass_each_other_through_a_one_lane_corridor_without_contact() -> None:
    layout = ["#.#######", "........."]  # one lane with a passing bay at its west end
    stations = {"west": (1, 0), "east": (1, 8)}
    missions = listed_missions([(0.0, "east", "west"), (0.0, "west", "east")] * 2)
    sim, worst = _run(layout, stations, [(1, 1), (1, 7)], missions, duration=240.0)
    assert worst == 1
    assert sim.metrics.missions_completed == 4 and sim.metrics.deadlocks == 0
    assert sim.planner.escapes >= 1  # the head-on meeting needs a complete plan


SMALL = ["........", "..##..#.", "........", ".#..##..", "........"]
SMALL_STATIONS = {"a": (0, 0), "b": (4, 7), "c": (0, 7), "d": (4, 0)}
SMALL_RATES = {"a": {"b": 30.0}, "b": {"c": 30.0}, "c": {"d": 30.0}, "d": {"a": 30.0}}
SMALL_STARTS = [(2, 1), (2, 3), (2, 5), (2, 7)]


def test_a_small_floor_runs_missions_with_zero_collisions_and_no_deadlock() -> None:
    missions = matrix_missions(SMALL_RATES, 600, 1)
    sim, worst = _run(SMALL, SMALL_STATIONS, SMALL_STARTS, missions, 600.0)
    assert worst == 1 and sim.metrics.collisions == 0 and sim.metrics.deadlocks == 0
    assert sim.metrics.missions_completed >= 10
    figures = report(sim, 1.0)
    assert figures["collisions"] == 0 and figures["distance_m"] > 0
    share = np.array(figures["zone_occupancy"]["share"])
    assert share.shape == (5, 8) and share.sum() == pytest.approx(4.0, rel=0.01)  # 4 AGVs


def test_the_paper_baseline_deadlocks_head_on_in_a_corridor_and_the_monitor_counts_it() -> None:
    layout = ["#.#######", "........."]
    stations = {"west": (1, 0), "east": (1, 8)}
    missions = listed_missions([(0.0, "east", "west"), (0.0, "west", "east")])
    sim, worst = _run(layout, stations, [(1, 1), (1, 7)], missions, 300.0, "paper")
    assert worst == 1 and sim.metrics.collisions == 0
    assert sim.metrics.deadlocks >= 1 and sim.metrics.missions_completed < 2


def test_the_same_seed_gives_the_same_run() -> None:
    layout = ["......", "......", "......"]
    stations = {"a": (0, 0), "b": (2, 5)}
    missions = matrix_missions({"a": {"b": 60.0}, "b": {"a": 60.0}}, 120, 3)
    first, _ = _run(layout, stations, [(1, 0), (1, 5)], missions, 120.0)
    again, _ = _run(layout, stations, [(1, 0), (1, 5)], missions, 120.0)
    assert np.array_equal(first.state.x, again.state.x)
    assert first.metrics.mission_seconds == again.metrics.mission_seconds


def test_zones_too_small_for_the_footprint_are_refused() -> None:
    setup = Setup(floor(["...."]), {}, [(0, 0)], [0], AgvParams(footprint_radius=0.5), [])
    with pytest.raises(ParameterError, match="larger than the footprint"):
        Simulation(setup)


def test_a_cycle_of_agvs_moving_into_each_others_zones_waits() -> None:
    front = np.array([0, 1, 2, 3, 7], dtype=np.int32)
    # 0 -> 1 -> 2 -> 0 is a cycle; 3 follows 7, which moves into a free zone
    nxt = np.array([1, 2, 0, 7, 8], dtype=np.int32)
    out = break_cycles(front, nxt)
    assert out.tolist() == [0, 1, 2, 7, 8]
    # an AGV moving into the zone of one that stays must wait, and so must its follower
    assert break_cycles(front, np.array([1, 1, 1, 3, 7])).tolist() == [0, 1, 2, 3, 7]


def test_stuck_agvs_far_apart_get_escapes_at_the_same_time() -> None:
    # two one-lane corridors, each with a passing bay at its west end and two AGVs head-on
    layout = ["#.#######", ".........", "#########", "#.#######", "........."]
    stations = {"w1": (1, 0), "e1": (1, 8), "w2": (4, 0), "e2": (4, 8)}
    missions = listed_missions(
        [(0.0, "e1", "w1"), (0.0, "w1", "e1"), (0.0, "e2", "w2"), (0.0, "w2", "e2")] * 2
    )
    setup = Setup(
        floor(layout), stations, [(1, 1), (1, 7), (4, 1), (4, 7)], [0] * 4, AgvParams(), missions
    )
    sim = Simulation(setup, SimOptions(duration=240.0, dwell=2.0))
    together = 0
    while sim.ticks < 2400:
        sim.tick()
        together = max(together, len(sim.planner.running))
    assert together == 2 and sim.metrics.missions_completed == 8
    assert sim.metrics.collisions == 0 and sim.metrics.deadlocks == 0
