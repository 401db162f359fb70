"""The running twin on a small floor: scans close the zone under a pallet and the fleet goes
round it, operators block zones, faults are planned around, batteries are charged, and the
history is the twin."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from agvtwin.app import App, build
from agvtwin.errors import ParameterError, UnchangedError
from agvtwin.sim.scenario import load_scenario
from agvtwin.twin.events import (
    ChargingStarted,
    ChargingStopped,
    Event,
    FaultCleared,
    FaultRaised,
    MapUpdated,
    MissionAssigned,
    MissionFinished,
    StateReported,
    VehicleIdentified,
)
from agvtwin.twin.history import History
from agvtwin.twin.model import TwinSnapshot, replay
from agvtwin.twin.runtime import recalculation_interval
from agvtwin.twin.services import Kpis, ReserveCharging
from tests.conftest import write_ros_map, zones_image

# Two corridors joined at both ends: from a to b the top one is 7 zones, the bottom one 11.
LAYOUT = ["........", ".######.", "........"]


def _scenario(tmp: Path, **extra: object) -> Path:
    write_ros_map(tmp, zones_image(LAYOUT, px=10), resolution=0.1)
    spec = {
        "name": "loop",
        "floor": {"map": "map.yaml", "zone_size": 1.0},
        "stations": [{"name": "a", "zone": [0, 0]}, {"name": "b", "zone": [0, 7]},
                     {"name": "c", "kind": "charger", "zone": [2, 3]}],
        "fleet": {"count": 2, "starts": [[2, 0], [2, 7]]},
        "missions": {"per_hour": {"a": {"b": 40}, "b": {"a": 40}}, "dwell": 2},
        "duration": 240,
        "twin": {"recalculation": 2.0, "sensor": {"range": 6.0, "rays": 121}},
        **extra,
    }  # fmt: skip
    path = tmp / "loop.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


def _app(path: Path, history: History | None = None, duration: float | None = None) -> App:
    return build(load_scenario(path), path.parent, duration=duration, history=history)


def _events(app: App) -> list[Event]:
    seen: list[Event] = []
    app.twin.subscribe(lambda _s, events: seen.extend(events))
    return seen


def test_a_pallet_the_agvs_see_closes_its_zone_and_every_agv_goes_round_it(tmp_path) -> None:
    pallet = {"pallets": [{"zone": [0, 4], "appear": 10, "remove": 150}]}
    app = _app(_scenario(tmp_path, obstacles=pallet))
    events = _events(app)
    app.run()
    updates = [e for e in events if isinstance(e, MapUpdated)]
    closing = [e for e in updates if (0, 4) in e.closed]
    assert closing and closing[0].t >= 10.0
    closed_from = closing[0].t
    reopened = [e.t for e in updates if e.t > closed_from and (0, 4) not in e.closed]
    assert reopened and reopened[0] >= 150.0  # the pallet was seen until it was taken away
    entered = [e for e in events if isinstance(e, StateReported) and e.zone == (0, 4)
               and closed_from <= e.t < reopened[0]]  # fmt: skip
    assert entered == []
    twin = app.twin.summary()
    assert twin["replans"] >= 1 and twin["not_yet_replanned"] == []
    assert twin["replanned_in_time"] == twin["replans"]
    assert twin["max_replan_latency_seconds"] <= 2.0
    m = app.sim.metrics
    assert m.collisions == 0 and m.obstacle_contacts == 0 and m.missions_completed >= 4


def test_an_operator_block_closes_a_zone_for_the_fleet_until_it_is_unblocked(tmp_path) -> None:
    app = _app(_scenario(tmp_path), duration=120.0)
    events = _events(app)
    app.twin.run(5.0)
    app.twin.block((0, 4))
    assert app.twin.snapshot.blocked == {(0, 4)}
    v = app.sim.lattice.vertex_of_zone[0 * app.sim.cols + 4]
    assert app.sim.control.blocked[v]
    app.twin.run(100.0)
    inside = [e for e in events if isinstance(e, StateReported) and e.zone == (0, 4)]
    assert inside == [] and app.sim.metrics.missions_completed >= 1  # a single lane now
    app.twin.unblock((0, 4))
    assert not app.sim.control.blocked[v] and app.twin.snapshot.blocked == frozenset()
    with pytest.raises(ParameterError, match="not a free zone"):
        app.twin.block((1, 3))


def test_a_bad_event_is_rejected_and_the_twin_goes_on_as_it_was(tmp_path) -> None:
    app = _app(_scenario(tmp_path), duration=10.0)
    app.twin.run(5.0)
    before = app.twin.snapshot
    app.twin.record([MissionAssigned(6.0, "no-such-agv", 1)])
    assert app.twin.snapshot == before and app.twin.rejected == 1
    app.twin.run(10.0)
    assert app.twin.snapshot.t >= 9.5


def test_a_silent_agv_is_marked_faulty_planned_around_and_well_again(tmp_path) -> None:
    inject = {"inject": [{"agv": 0, "at": 20, "seconds": 15, "kind": "silent"}]}
    path = _scenario(tmp_path, twin={"sensor": None, **inject})
    app = _app(path, duration=60.0)
    events = _events(app)
    closed_while_silent: list[bool] = []
    app.twin.subscribe(lambda s, _e: closed_while_silent.append(
        s.agvs["agv-1"].fault is not None and bool(app.sim.control.blocked.any())))  # fmt: skip
    app.run()
    raised = [e for e in events if isinstance(e, FaultRaised)]
    assert [e.agv for e in raised] == ["agv-1"] and "silent" in raised[0].reason
    assert 22.0 <= raised[0].t <= 24.0  # 3 s after its last state (before 20 s), by the clock
    cleared = [e for e in events if isinstance(e, FaultCleared)]
    assert cleared and 35.0 <= cleared[0].t <= 37.0
    assert any(closed_while_silent)  # its zone was closed to the others meanwhile


def test_a_low_battery_agv_charges_and_none_runs_low(tmp_path) -> None:
    extra = {"twin": {"sensor": None, "charging": {"reserve": 0.15, "target": 0.2}}}
    path = _scenario(tmp_path, **extra)
    spec = yaml.safe_load(path.read_text())
    spec["fleet"]["charge"] = [0.155, 0.9]
    path.write_text(yaml.safe_dump(spec))
    app = _app(path, duration=600.0)
    events = _events(app)
    app.run()
    started = [e for e in events if isinstance(e, ChargingStarted)]
    stopped = [e for e in events if isinstance(e, ChargingStopped)]
    assert [(e.agv, e.charger) for e in started] == [("agv-1", "c")]
    assert stopped and stopped[0].t > started[0].t
    assert app.sim.metrics.min_soc > 0.14
    assert app.twin.summary()["charging"]["charges"] == 1


def test_the_history_replays_to_the_twin_itself(tmp_path) -> None:
    history = History(str(tmp_path / "twin.db"))
    app = _app(_scenario(tmp_path), history=history, duration=60.0)
    app.run()
    rebuilt: TwinSnapshot = replay(history.events())
    assert rebuilt == app.twin.snapshot and rebuilt.events == history.count()


def test_the_recalculation_interval_shrinks_with_more_agvs_and_people_on_a_floor() -> None:
    quiet = recalculation_interval(800.0, 4, 0, 1.5)
    busy = recalculation_interval(800.0, 16, 0, 1.5)
    people = recalculation_interval(800.0, 16, 4, 1.5)
    assert 0.5 <= people < busy < quiet <= 10.0
    assert recalculation_interval(1e6, 1, 0, 1.5) == 10.0
    with pytest.raises(ParameterError):
        recalculation_interval(0.0, 1, 0, 1.5)


def test_an_auto_interval_comes_from_the_floor_and_the_fleet(tmp_path) -> None:
    app = _app(_scenario(tmp_path, twin={"recalculation": "auto", "sensor": None}), duration=1.0)
    expected = recalculation_interval(float(app.floor.graph.n_free), 2, 0, 1.5)  # 1 m zones
    assert app.floor.graph.n_free == 18
    assert app.twin.config.recalculation == pytest.approx(max(expected, 0.5))


def test_a_stalled_agv_with_its_way_released_is_found_stuck_and_tried_again(tmp_path) -> None:
    extra = {"sensor": None, "faults": {"stuck_after": 15},
             "inject": [{"agv": 0, "at": 5, "seconds": 60, "kind": "stall"}]}  # fmt: skip
    app = _app(_scenario(tmp_path, twin=extra), duration=120.0)
    events = _events(app)
    app.run()
    raised = [e for e in events if isinstance(e, FaultRaised)]
    assert raised and raised[0].agv == "agv-1" and raised[0].reason.startswith("stuck")
    assert 20.0 <= raised[0].t <= 40.0
    assert any(isinstance(e, FaultCleared) for e in events)
    assert app.sim.state.odometer[0] > 1.0  # it drove on once the stall was over


def test_what_a_silent_agv_did_reaches_the_twin_when_it_is_heard_again(tmp_path) -> None:
    inject = {"inject": [{"agv": 0, "at": 5, "seconds": 60, "kind": "silent"}]}
    app = _app(_scenario(tmp_path, twin={"sensor": None, **inject}), duration=150.0)
    app.run()
    delivered = sum(a.delivered for a in app.twin.snapshot.agvs.values())
    assert delivered == app.sim.metrics.missions_completed >= 2
    assert app.twin.rejected == 0


def test_a_scenarios_operator_blocks_and_unblocks_zones_at_set_times(tmp_path) -> None:
    operator = [{"at": 10, "block": [0, 4]}, {"at": 60, "unblock": [0, 4]}]
    app = _app(_scenario(tmp_path, twin={"sensor": None, "operator": operator}), duration=80.0)
    events = _events(app)
    app.run()
    kinds = [(type(e).__name__, e.t) for e in events if type(e).__name__.startswith("Zone")]
    assert [k for k, _ in kinds] == ["ZoneBlocked", "ZoneUnblocked"]
    assert 10.0 <= kinds[0][1] <= 10.5 and 60.0 <= kinds[1][1] <= 60.5
    inside = [e for e in events if isinstance(e, StateReported) and e.zone == (0, 4)
              and kinds[0][1] < e.t < kinds[1][1]]  # fmt: skip
    assert inside == [] and app.twin.summary()["operator"] == {"actions": 2}


def test_an_operator_action_that_changes_nothing_is_refused_and_stores_no_event(
    tmp_path,
) -> None:
    history = History(str(tmp_path / "twin.db"))
    app = _app(_scenario(tmp_path, twin={"sensor": None}), history=history, duration=60.0)
    twin = app.twin
    twin.run(5.0)
    twin.block((0, 4))
    twin.pause("agv-1", True)
    twin.charge("agv-2")
    stored = history.count()
    refused = [
        (lambda: twin.block((0, 4), strict=True), r"zone \(0, 4\) is blocked already"),
        (lambda: twin.unblock((0, 2), strict=True), r"zone \(0, 2\) is not blocked"),
        (lambda: twin.pause("agv-1", True), "agv-1 is paused already"),
        (lambda: twin.pause("agv-2", False), "agv-2 is not paused"),
        (lambda: twin.charge("agv-2"), "agv-2 is asked to charge already"),
    ]
    for action, says in refused:
        with pytest.raises(UnchangedError, match=says):
            action()
    assert history.count() == stored and twin.snapshot.events == stored
    twin.block((0, 4))  # a script's repeat: skipped, nothing stored either
    twin.unblock((0, 2))
    assert history.count() == stored
    twin.pause("agv-1", False)
    twin.unblock((0, 4))
    charging = next(s for s in twin.services if isinstance(s, ReserveCharging))
    while "agv-2" not in charging.sent and twin.snapshot.t < 60.0:
        twin.step()
    assert "agv-2" in charging.sent  # sent to the charger: asked again, it says so
    with pytest.raises(UnchangedError, match=r"agv-2 is (on its way to|charging at) c already"):
        twin.charge("agv-2")


def test_a_scenarios_operator_that_repeats_an_action_stores_it_once(tmp_path) -> None:
    operator = [{"at": 10, "block": [0, 4]}, {"at": 20, "block": [0, 4]},
                {"at": 30, "unblock": [0, 4]}, {"at": 40, "unblock": [0, 4]}]  # fmt: skip
    app = _app(_scenario(tmp_path, twin={"sensor": None, "operator": operator}), duration=50.0)
    events = _events(app)
    app.run()
    kinds = [type(e).__name__ for e in events if type(e).__name__.startswith("Zone")]
    assert kinds == ["ZoneBlocked", "ZoneUnblocked"]
    assert app.twin.summary()["operator"] == {"actions": 4}  # the script went on


def test_the_kpis_of_a_resumed_run_cover_the_whole_run(tmp_path) -> None:
    path = _scenario(tmp_path, twin={"sensor": None})
    db = str(tmp_path / "twin.db")
    _app(path, history=History(db)).twin.run(120.0)  # then the process dies
    app = _app(path, history=History(db))
    assert app.twin.resumed
    app.run()
    stored = list(History(db).events())
    finished = [e for e in stored if isinstance(e, MissionFinished)]
    assert [e for e in finished if e.t < 120.0] and [e for e in finished if e.t > 120.0]
    assigned: dict[int, float] = {}
    for e in stored:
        if isinstance(e, MissionAssigned):
            assigned.setdefault(e.mission, e.t)
    k = app.twin.summary()["kpis"]
    assert k["from_seconds"] <= 1.0 and k["to_seconds"] >= 239.0
    assert k["missions_delivered"] == len(finished)
    assert k["missions_delivered"] == sum(a.delivered for a in app.twin.snapshot.agvs.values())
    hours = (k["to_seconds"] - k["from_seconds"]) / 3600.0
    assert k["throughput_per_hour"] == pytest.approx(len(finished) / hours)
    times = [e.t - assigned[e.mission] for e in finished]
    assert k["mean_mission_seconds"] == pytest.approx(sum(times) / len(times))
    kpis = next(s for s in app.twin.services if isinstance(s, Kpis))
    assert sum(kpis.present.values()) == pytest.approx(2 * 240.0, abs=4.0)  # AGV-seconds
    assert sum(kpis.seen.values()) == pytest.approx(2 * 240.0, abs=4.0)


def test_each_agv_is_identified_once_and_a_resumed_twin_keeps_who_it_is(tmp_path) -> None:
    path = _scenario(tmp_path, twin={"sensor": None})
    db = str(tmp_path / "twin.db")
    _app(path, history=History(db)).twin.run(20.0)
    app = _app(path, history=History(db), duration=40.0)
    app.run()
    stored = list(History(db).events())
    identified = [(e.agv, e.manufacturer, e.serial_number) for e in stored
                  if isinstance(e, VehicleIdentified)]  # fmt: skip
    # the simulated AGVs are agvtwin's, their names their serial numbers, as agv-sim's are
    assert identified == [("agv-1", "agvtwin", "agv-1"), ("agv-2", "agvtwin", "agv-2")]
    assert all(e.t < 20.0 for e in stored if isinstance(e, VehicleIdentified))
    agv = replay(stored).agvs["agv-2"]
    assert (agv.manufacturer, agv.serial_number) == ("agvtwin", "agv-2")


def test_a_manufacturer_heard_later_is_recorded_when_the_twin_learns_it(tmp_path) -> None:
    app = _app(_scenario(tmp_path, twin={"sensor": None}), duration=60.0)
    makers: dict[str, str] = {}
    app.adapter.identity = lambda agv: (makers.get(agv), f"SN-{agv[-1]}")  # type: ignore[method-assign]
    events = _events(app)
    app.twin.run(5.0)
    makers["agv-1"] = "ACME"  # agv-1 spoke: its manufacturer is known now
    app.twin.run(10.0)
    identified = [(e.agv, e.manufacturer, e.serial_number) for e in events
                  if isinstance(e, VehicleIdentified)]  # fmt: skip
    assert identified == [("agv-1", None, "SN-1"), ("agv-2", None, "SN-2"),
                          ("agv-1", "ACME", "SN-1")]  # fmt: skip
    agvs = app.twin.snapshot.agvs
    assert (agvs["agv-1"].manufacturer, agvs["agv-1"].serial_number) == ("ACME", "SN-1")
    assert (agvs["agv-2"].manufacturer, agvs["agv-2"].serial_number) == (None, "SN-2")
