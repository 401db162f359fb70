"""The whole stack in one process: plans, maneuvers and physics stay consistent."""

import time

import numpy as np
import pytest

from agvtwin.control.traffic import break_cycles, parking_zones
from agvtwin.errors import ParameterError
from agvtwin.maneuver.machine import Kind
from agvtwin.physical import AgvParams, contacts
from agvtwin.planning.lattice import lattice_of
from agvtwin.sim.engine import Setup, SimOptions, Simulation
from agvtwin.sim.missions import listed_missions, matrix_missions
from agvtwin.sim.report import report
from tests.planning.conftest import floor


def _run(
    layout, stations, starts, missions, duration=300.0, planner="epibt", params=None, hook=None
):
    """Run tick by tick and check the execution layer's promises at every tick: each AGV's
    footprint lies only over free zones that the AGV holds (heads their queue), no two
    footprints touch, and no AGV drives faster than its maneuver allows."""
    setup = Setup(
        floor(layout), stations, starts, [0] * len(starts), params or AgvParams(), missions
    )
    sim = Simulation(setup, SimOptions(duration=duration, planner=planner, dwell=2.0))
    free = setup.graph.free
    radius = sim.params.footprint_radius
    worst = 0
    while sim.ticks < round(duration / sim.options.dt):
        sim.tick()
        if hook is not None:
            hook(sim)
        x, y = sim.state.x, sim.state.y
        for i in range(sim.n):
            for a, b in _under(x[i], y[i], radius, free.shape):
                assert free[a, b], f"AGV {i} reaches into a wall zone {(a, b)} at {sim.t:.1f} s"
                v = sim.lattice.vertex_of_zone[a * free.shape[1] + b]
                assert sim.control.reservations.head[v] == i, (
                    f"AGV {i} reaches into {(a, b)} unheld at {sim.t:.1f} s"
                )
        turning = np.isin(sim.fleet.kind, [int(Kind.LEFT), int(Kind.RIGHT)])
        assert np.all(sim.state.v[turning] <= sim.fleet.limit[turning] + 0.05)
        assert np.all(sim.state.v <= sim.params.max_speed + 1e-9)
        cells = np.floor(-y).astype(int) * free.shape[1] + np.floor(x).astype(int)
        worst = max(worst, np.bincount(cells).max())  # AGV centres per zone
        assert contacts(sim.state, sim.params) == 0
    return sim, worst


def _under(x: float, y: float, radius: float, shape: tuple[int, int]) -> list[tuple[int, int]]:
    """The 1 m zones a circle overlaps (grid frame: zone (a, b) spans x in [b, b+1], y in
    [-(a+1), -a])."""
    a0, b0 = int(np.floor(-y)), int(np.floor(x))
    out = []
    for a in range(a0 - 1, a0 + 2):
        for b in range(b0 - 1, b0 + 2):
            dx = max(b - x, 0.0, x - (b + 1))
            dy = max(-(a + 1) - y, 0.0, y + a)
            if dx * dx + dy * dy < radius * radius - 1e-9:
                assert 0 <= a < shape[0] and 0 <= b < shape[1], "off the floor"
                out.append((a, b))
    return out


def test_agvs_pass_each_other_through_a_one_lane_corridor_without_contact() -> None:
    layout = ["#.#######", "........."]  # one lane with a passing bay at its west end
    stations = {"west": (1, 0), "east": (1, 8)}
    missions = listed_missions([(0.0, "east", "west"), (0.0, "west", "east")] * 2)
    sim, worst = _run(layout, stations, [(1, 1), (1, 7)], missions, duration=240.0)
    assert worst == 1
    assert sim.metrics.missions_completed == 4 and sim.metrics.deadlocks == 0
    assert sim.control.planner.escapes >= 1  # the head-on meeting needs a complete plan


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


def test_a_run_with_escapes_is_the_same_on_a_slow_machine(monkeypatch) -> None:
    layout = ["#.#######", "........."]
    stations = {"west": (1, 0), "east": (1, 8)}
    missions = listed_missions([(0.0, "east", "west"), (0.0, "west", "east")] * 2)
    first, _ = _run(layout, stations, [(1, 1), (1, 7)], missions, 240.0)
    assert first.control.planner.escapes >= 1
    clock = [0.0]

    def racing() -> float:  # every reading of the clock ten seconds later than the last
        clock[0] += 10.0
        return clock[0]

    monkeypatch.setattr(time, "perf_counter", racing)
    again, _ = _run(layout, stations, [(1, 1), (1, 7)], missions, 240.0)
    assert np.array_equal(first.state.x, again.state.x)
    assert first.metrics.mission_seconds == again.metrics.mission_seconds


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


def test_parking_zones_are_the_open_zones_traffic_passes_round_as_a_mask() -> None:
    # a 5 x 5 hall with a one-lane aisle off its west side: only the hall's inner zones
    # have four free neighbours and a way round them
    lat = lattice_of(floor(["..........", "#####.....", "#####.....", "#####.....",
                            "#####....."]))  # fmt: skip
    ok = parking_zones(lat, stations=[])
    assert ok.dtype == np.bool_  # a mask: ~ok is "not a parking zone"
    at = lambda a, b: int(lat.vertex_of_zone[a * 10 + b])  # noqa: E731
    assert {at(a, b) for a in (1, 2, 3) for b in (6, 7, 8)} == set(np.flatnonzero(ok).tolist())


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
        together = max(together, len(sim.control.planner.running))
    assert together == 2 and sim.metrics.missions_completed == 8
    assert sim.metrics.collisions == 0 and sim.metrics.deadlocks == 0


def test_time_steps_longer_than_the_controller_is_tuned_for_are_refused() -> None:
    with pytest.raises(ParameterError, match=r"at most 0\.1 s"):
        SimOptions(dt=0.2)


def test_agvs_that_cannot_turn_on_the_spot_are_refused() -> None:
    setup = Setup(floor(["...."]), {}, [(0, 0)], [0], AgvParams(can_spin=False), [])
    with pytest.raises(ParameterError, match="turn on the spot"):
        Simulation(setup)


def _vertex(sim: Simulation, a: int, b: int) -> int:
    return int(sim.lattice.vertex_of_zone[a * sim.cols + b])


def test_an_agv_heading_into_a_zone_that_closes_goes_back_and_round_it() -> None:
    layout = ["........", "........", "........"]
    stations = {"w": (1, 0), "e": (1, 7)}
    closed: dict[str, float] = {}
    inside_after: list[int] = []

    def close_ahead(sim: Simulation) -> None:
        v = _vertex(sim, 1, 4)
        if (
            not closed and sim.fleet.exit[0] == v and sim.fleet.sigma[0] > 0.2
        ):  # on its way into (1, 4)
            mask = np.zeros(sim.lattice.n_vertices, bool)
            mask[v] = True
            assert sim.close_zones(mask) == [0]
            closed["t"] = sim.t
            assert sim.fleet.cut_at[0] == v and not sim.control.route[0] and not sim.fleet.todo[0]
        elif closed and not sim.fleet.detouring[0] and sim.fleet.cut_at[0] < 0:
            ways = [e for e in sim.control.route[0] if isinstance(e, int)] + [
                int(sim.fleet.exit[0])
            ]
            assert v not in ways  # planned round it from now on
            x, y = sim.state.x[0], sim.state.y[0]
            if 4 <= x <= 5 and -2 <= y <= -1:
                inside_after.append(sim.ticks)

    missions = listed_missions([(0.0, "w", "e")])
    sim, _ = _run(layout, stations, [(1, 1)], missions, 120.0, hook=close_ahead)
    assert closed, "the AGV never headed into (1, 4)"
    assert sim.metrics.missions_completed == 1 and not inside_after
    assert sim.metrics.replans == 1 and sim.metrics.map_changes == 1


def test_closing_zones_replans_every_agv_whose_route_crosses_them() -> None:
    missions = matrix_missions(SMALL_RATES, 300, 2)
    seen: list[bool] = []

    def close_centre(sim: Simulation) -> None:
        if sim.ticks == 600:
            mask = np.zeros(sim.lattice.n_vertices, bool)
            mask[[_vertex(sim, 2, 3), _vertex(sim, 2, 4)]] = True
            sim.close_zones(mask)
            for i in range(sim.n):
                ways = [e for e in sim.control.route[i] if isinstance(e, int)]
                ways += [e for _, _, e in sim.fleet.todo[i] if e >= 0]
                if sim.fleet.cut_at[i] < 0:
                    ways.append(int(sim.fleet.exit[i]))
                seen.append(bool(mask[[w for w in ways if w >= 0]].any()))
        if sim.ticks == 2400:  # open again
            sim.close_zones(np.zeros(sim.lattice.n_vertices, bool))

    sim, worst = _run(SMALL, SMALL_STATIONS, SMALL_STARTS, missions, 300.0, hook=close_centre)
    assert seen and not any(seen)
    assert worst == 1 and sim.metrics.collisions == 0 and sim.metrics.missions_completed >= 4


def test_an_agv_sent_to_a_charger_charges_to_its_target_and_gets_no_mission_meanwhile() -> None:
    layout = ["......", "......"]
    stations = {"c": (0, 5), "a": (1, 0), "b": (1, 5)}
    setup = Setup(floor(layout), stations, [(0, 0)], [0], AgvParams(),
                  listed_missions([(5.0, "a", "b")]), charges=[0.2])  # fmt: skip
    sim = Simulation(setup, SimOptions(duration=400.0, dwell=2.0))
    target = 0.25 * sim.params.battery_wh
    sim.control.hold_back(0, True)
    sim.control.send_to_charger(0, "c", target, 600.0)
    with pytest.raises(ParameterError, match="unknown charging station"):
        sim.control.send_to_charger(0, "nowhere", target, 600.0)
    sim.run()
    what = [(n.what, n.value) for n in sim.control.notices]
    assert what == [("charging", "c"), ("charged", None)]
    charged_at = sim.control.notices[1].t
    assert sim.state.charge_wh[0] >= target - 1.0 and sim.metrics.charging_events == 1
    assert sim.metrics.missions_completed == 0  # held back all along
    assert charged_at < 400.0


def test_an_empty_battery_stops_the_agv() -> None:
    layout = ["......"]
    setup = Setup(floor(layout), {"a": (0, 0), "b": (0, 5)}, [(0, 1)], [0], AgvParams(),
                  listed_missions([(0.0, "a", "b")]), charges=[0.0])  # fmt: skip
    sim = Simulation(setup, SimOptions(duration=60.0))
    sim.run()
    assert sim.state.odometer[0] == 0.0 and sim.metrics.min_soc == 0.0


def test_a_fast_agv_whose_route_is_cut_within_its_braking_distance_never_leaves_its_zones() -> None:
    layout = ["..........", "..........", ".........."]
    stations = {"w": (1, 0), "e": (1, 9)}
    closed: list[float] = []

    def close_two_ahead(sim: Simulation) -> None:  # _run checks every tick: only held zones
        if not closed and sim.fleet.exit[0] == _vertex(sim, 1, 5) and sim.fleet.sigma[0] > 0.85:
            assert sim.state.v[0] > 1.2  # at speed, less than its braking distance away
            mask = np.zeros(sim.lattice.n_vertices, bool)
            mask[_vertex(sim, 1, 6)] = True
            sim.close_zones(mask)
            closed.append(sim.t)

    missions = listed_missions([(0.0, "w", "e")])
    sim, _ = _run(layout, stations, [(1, 0)], missions, 120.0, hook=close_two_ahead)
    assert closed and sim.metrics.missions_completed == 1 and sim.metrics.collisions == 0


def test_agvs_planned_behind_a_cut_agv_are_cut_too_and_go_on_when_the_zone_opens() -> None:
    layout = ["............"]
    stations = {"w": (0, 0), "x": (0, 1), "e": (0, 11), "f": (0, 10)}
    events: dict[str, float] = {}

    def close_and_open(sim: Simulation) -> None:
        if (
            "closed" not in events
            and sim.control.front[0] >= _vertex(sim, 0, 8)
            and sim.control.phase[0] == 1
        ):
            mask = np.zeros(sim.lattice.n_vertices, bool)
            mask[int(sim.control.front[0])] = True
            assert sorted(sim.close_zones(mask)) == [0, 1]  # the one behind is cut as well
            assert len(set(sim.control.front.tolist())) == 2  # no two AGVs planned into one zone
            events["closed"] = sim.t
        elif "closed" in events and "open" not in events and sim.t > events["closed"] + 5:
            sim.close_zones(np.zeros(sim.lattice.n_vertices, bool))
            events["open"] = sim.t

    missions = listed_missions([(0.0, "x", "e"), (0.0, "w", "f")])
    sim, _ = _run(layout, stations, [(0, 2), (0, 0)], missions, 200.0, hook=close_and_open)
    assert "open" in events
    assert sim.metrics.missions_completed == 2 and sim.metrics.deadlocks == 0
