"""Floors where a local planner locks up for good: the fleet must still deliver every mission.

Each case is a class of floor that real plants have (an aisle closed at one end, a one-lane
passage between two halls), small enough to run in seconds; the checks of ``_run`` (zones
held, no contact) hold at every tick.
"""

from agvtwin.sim.missions import listed_missions
from tests.sim.test_engine import _run


def _delivered_all(sim, missions) -> None:
    assert sim.metrics.missions_completed == len(missions), (
        f"{sim.metrics.missions_completed} of {len(missions)} missions delivered by {sim.t:.0f} s"
    )
    assert sim.metrics.collisions == 0


def test_more_agvs_wanting_into_a_one_lane_dead_end_than_it_holds_deliver_every_mission() -> None:
    # a hall with an aisle five zones deep, closed at its end, two stations inside it
    layout = ["..........", "..........", "#####.####", "#####.####", "#####.####",
              "#####.####", "#####.####"]  # fmt: skip
    stations = {"deep": (6, 5), "shelf": (4, 5), "west": (0, 0), "east": (0, 9)}
    missions = listed_missions(
        [
            (0.0, "west", "deep"),
            (0.0, "east", "deep"),
            (0.0, "west", "shelf"),
            (0.0, "deep", "east"),
            (5.0, "shelf", "west"),
            (5.0, "east", "shelf"),
            (10.0, "deep", "west"),
            (10.0, "shelf", "east"),
        ]
    )
    starts = [(0, 2), (1, 3), (0, 6), (1, 7), (1, 1), (1, 8)]
    sim, worst = _run(layout, stations, starts, missions, duration=900.0)
    assert worst == 1
    _delivered_all(sim, missions)


def test_two_streams_meeting_in_a_one_lane_passage_deliver_every_mission() -> None:
    # two halls joined by a passage one zone wide and ten long; its one passing place is
    # at its west end, far from where the streams meet
    layout = ["....##########....", "....##########....", "..................",
              "....#.########....", "....##########...."]  # fmt: skip
    stations = {"w1": (0, 0), "w2": (4, 0), "e1": (0, 17), "e2": (4, 17)}
    trips = [(0.0, "w1", "e1"), (0.0, "w2", "e2"), (0.0, "e1", "w1"), (0.0, "e2", "w2")]
    missions = listed_missions(trips + [(t + 20.0, a, b) for t, a, b in trips])
    starts = [(1, 1), (3, 1), (1, 2), (1, 16), (3, 16), (1, 15)]
    sim, worst = _run(layout, stations, starts, missions, duration=900.0)
    assert worst == 1
    _delivered_all(sim, missions)


def test_a_fleet_larger_than_its_parking_places_off_the_lanes_delivers_every_mission() -> None:
    # two loops of one-lane aisles sharing the middle one: no zone off the lanes to park in,
    # ten AGVs on 34 zones, and stations at the corners and on the shared aisle
    layout = ["............", ".####.#####.", ".####.#####.", "............"]
    stations = {"nw": (0, 0), "ne": (0, 11), "sw": (3, 0), "se": (3, 11), "mid": (2, 5)}
    trips = [(0.0, "nw", "se"), (0.0, "ne", "sw"), (0.0, "sw", "mid"), (0.0, "mid", "ne")]
    trips += [(15.0, "se", "nw"), (15.0, "sw", "ne"), (30.0, "mid", "sw"), (30.0, "ne", "mid")]
    missions = listed_missions(trips)
    starts = [(0, 2), (0, 4), (0, 7), (0, 9), (3, 2), (3, 4), (3, 7), (3, 9), (1, 0), (1, 11)]
    sim, worst = _run(layout, stations, starts, missions, duration=900.0)
    assert worst == 1
    _delivered_all(sim, missions)
