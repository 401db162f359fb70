"""What the page shows, computed from the twin (agvtwin.gui.view), and the paper planner's
waiting strategy as the page draws it."""

from __future__ import annotations

import math

import pytest

from agvtwin.adapters.sim import SimAdapter
from agvtwin.floor.domain import Pose, ZoneGeometry
from agvtwin.gui import view
from agvtwin.physical import AgvParams
from agvtwin.sim.engine import Setup, SimOptions, Simulation
from agvtwin.sim.missions import listed_missions
from agvtwin.twin.events import MapUpdated, StateReported, ZoneBlocked
from agvtwin.twin.model import AgvTwin
from tests.planning.conftest import floor


def test_poses_on_a_turned_floor_draw_in_zone_units() -> None:
    geometry = ZoneGeometry(4, 6, 0.5, Pose(10.0, 20.0, math.pi / 2))  # columns point north
    x, y = geometry.centres(1, 3)  # zone (1, 3): column 3.5, row 1.5 in zone units
    col, row, angle = view.grid_pose(geometry, float(x), float(y), math.pi / 2)
    assert (col, row) == (pytest.approx(3.5), pytest.approx(1.5))
    assert angle == pytest.approx(0.0)  # heading along the columns: to the right on screen


def test_the_page_colours_an_agv_by_what_it_does() -> None:
    assert view.agv_state(AgvTwin("a", fault="stuck"), 0.0) == "fault"
    assert view.agv_state(AgvTwin("a", paused=True, charger="c"), 0.0) == "paused"
    assert view.agv_state(AgvTwin("a", charger="c"), 0.0) == "charging"
    assert view.agv_state(AgvTwin("a", mission=3), 0.5) == "moving"
    assert view.agv_state(AgvTwin("a", mission=3), 0.0) == "waiting"
    assert view.agv_state(AgvTwin("a"), 0.0) == "idle"
    assert view.agv_detail(AgvTwin("a", mission=3, speed=0.5), 100.0)["state"] == "moving"


def test_the_log_leaves_out_state_reports_and_names_what_happened() -> None:
    assert view.event_line(1, StateReported(0.0, "a", 0, 0, 0, 0, 0, 0)) is None
    assert view.event_line(2, MapUpdated(1.0, 1, ((3, 3),), ((3, 3),), ())) is None
    replanned = view.event_line(3, MapUpdated(2.0, 2, ((3, 3),), ((3, 3),), ("agv-1",)))
    assert replanned is not None and "1 AGVs replanned" in replanned["text"]
    line = view.event_line(7, ZoneBlocked(3.0, (4, 5)))
    assert line is not None and line["seq"] == 7 and "[4, 5] blocked" in line["text"]


def test_the_page_says_who_a_vehicle_is_by_its_manufacturer_and_serial_number() -> None:
    from agvtwin.twin.events import VehicleIdentified

    detail = view.agv_detail(AgvTwin("agv-1", manufacturer="ACME", serial_number="SN-42"), 100.0)
    assert (detail["manufacturer"], detail["serial_number"]) == ("ACME", "SN-42")
    assert detail["vehicle"] == "ACME / SN-42"
    line = view.event_line(4, VehicleIdentified(1.0, "agv-1", "ACME", "SN-42"))
    assert line is not None and line["text"] == "agv-1 is ACME / SN-42"
    assert "manufacturer not heard yet" in view.vehicle_label(None, "SN-42")
    assert view.agv_detail(AgvTwin("agv-2"), 100.0)["vehicle"] == "not identified yet"


def test_the_paper_planner_shows_its_waiting_zones_and_collision_areas() -> None:
    layout = ["#.#######", "........."]  # head-on in a corridor: one must wait for the other
    stations = {"west": (1, 0), "east": (1, 8)}
    missions = listed_missions([(0.0, "east", "west"), (0.0, "west", "east")])
    setup = Setup(floor(layout), stations, [(1, 1), (1, 7)], [0, 0], AgvParams(), missions)
    adapter = SimAdapter(Simulation(setup, SimOptions(duration=120.0, planner="paper")))
    seen = []
    while adapter.now < 100.0 and not seen:
        adapter.advance(adapter.now + 1.0)
        seen = adapter.waiting()
    name, waiting_zone, collision_area = seen[0]
    assert name in ("agv-1", "agv-2") and waiting_zone != collision_area
    assert abs(waiting_zone[1] - collision_area[1]) == 1 and waiting_zone[0] == 1  # next zone


def test_a_twin_resumed_from_its_history_lets_its_paused_agvs_go() -> None:
    from agvtwin.app import restart_events
    from agvtwin.twin.events import PauseChanged
    from agvtwin.twin.model import TwinSnapshot, apply

    snap = apply(TwinSnapshot(), StateReported(1.0, "agv-1", 0, 0, 0, 0, 100, 0))
    snap = apply(snap, PauseChanged(2.0, "agv-1", True))
    assert PauseChanged(2.0, "agv-1", False) in restart_events(snap)
