"""The twin changes only through events, by a pure reducer, and can be rebuilt from them."""

import pytest

from agvtwin.twin.events import (
    ChargingStarted,
    ChargingStopped,
    FaultRaised,
    MapUpdated,
    MissionAssigned,
    MissionFinished,
    PathPlanned,
    StateReported,
    TwinError,
    VehicleIdentified,
    ZoneBlocked,
    ZoneUnblocked,
    from_record,
    to_record,
)
from agvtwin.twin.model import Status, TwinSnapshot, apply, replay


def _report(t: float, agv: str = "a1", charge: float = 900.0) -> StateReported:
    return StateReported(t, agv, 1.0, 2.0, 0.5, 0.3, charge, 10.0 * t, (3, 4))


EVENTS = [
    _report(0.0),
    MissionAssigned(1.0, "a1", 7),
    PathPlanned(1.0, "a1", ((3, 4), (3, 5), (4, 5))),
    _report(5.0, charge=890.0),
    ZoneBlocked(6.0, (9, 9)),
    MapUpdated(7.0, 1, ((9, 9),)),
    MissionFinished(8.0, "a1", 7),
    ChargingStarted(9.0, "a1", "charger-1"),
    _report(10.0, "a2"),
    ZoneUnblocked(11.0, (9, 9)),
    ChargingStopped(12.0, "a1"),
]


def test_a_state_report_introduces_an_agv_and_updates_its_twin() -> None:
    s = apply(TwinSnapshot(), _report(2.0))
    later = apply(s, _report(6.0, charge=850.0))
    agv = later.agvs["a1"]
    assert (agv.zone, agv.charge_wh, agv.odometer_m, agv.operating_s) == ((3, 4), 850.0, 60.0, 4.0)
    assert s.agvs["a1"].charge_wh == 900.0  # the old snapshot is as it was
    assert agv.status is Status.IDLE and later.events == 2


def test_missions_paths_charging_and_faults_set_the_status() -> None:
    s = replay(EVENTS[:3])
    assert s.agvs["a1"].status is Status.BUSY and len(s.agvs["a1"].path) == 3
    s = replay(EVENTS[:8])
    assert s.agvs["a1"].status is Status.CHARGING and s.agvs["a1"].path == ()
    s = apply(s, FaultRaised(9.5, "a1", "bumper"))
    assert s.agvs["a1"].status is Status.FAULT


def test_replay_until_a_time_rebuilds_the_twin_as_it_was_then() -> None:
    at_seven = replay(EVENTS, until=7.0)
    assert at_seven.blocked == {(9, 9)} and at_seven.map_version == 1
    assert at_seven.agvs["a1"].mission == 7 and "a2" not in at_seven.agvs
    end = replay(EVENTS)
    assert end.blocked == frozenset() and set(end.agvs) == {"a1", "a2"}


@pytest.mark.parametrize(
    ("event", "message"),
    [
        (MissionAssigned(20.0, "ghost", 1), "unknown AGV 'ghost'"),
        (_report(0.5), "events must arrive in time order"),
        (MapUpdated(20.0, 1), "not newer"),
        (ChargingStopped(20.0, "nobody"), "unknown AGV 'nobody'"),
    ],
)
def test_events_that_cannot_apply_are_refused_and_change_nothing(event, message) -> None:
    s = replay(EVENTS)
    with pytest.raises(TwinError, match=message):
        apply(s, event)
    assert s == replay(EVENTS)


def test_a_mission_delivered_after_the_next_was_given_keeps_the_next() -> None:
    s = apply(replay(EVENTS, until=7.0), MissionAssigned(7.5, "a1", 8))
    s = apply(s, MissionFinished(8.0, "a1", 7))
    assert s.agvs["a1"].mission == 8 and s.agvs["a1"].delivered == 1
    s = apply(s, MissionFinished(9.0, "a1", 8))
    assert s.agvs["a1"].mission is None and s.agvs["a1"].delivered == 2


def test_a_charger_takes_one_agv_at_a_time() -> None:
    s = apply(replay(EVENTS), ChargingStarted(20.0, "a1", "c9"))
    s = apply(s, ChargingStarted(21.0, "a2", "c8"))  # another charger: fine
    with pytest.raises(TwinError, match="taken by AGV 'a1'"):
        apply(s, ChargingStarted(22.0, "a2", "c9"))


def test_an_agv_is_known_by_its_manufacturer_and_serial_number_once_identified() -> None:
    s = replay(EVENTS, until=7.0)
    assert (s.agvs["a1"].manufacturer, s.agvs["a1"].serial_number) == (None, None)
    s = apply(s, VehicleIdentified(7.5, "a1", None, "SN-42"))  # its manufacturer not heard yet
    assert (s.agvs["a1"].manufacturer, s.agvs["a1"].serial_number) == (None, "SN-42")
    s = apply(s, VehicleIdentified(8.0, "a1", "ACME", "SN-42"))
    s = apply(s, _report(9.0))  # a state report keeps who it is
    assert (s.agvs["a1"].manufacturer, s.agvs["a1"].serial_number) == ("ACME", "SN-42")
    with pytest.raises(TwinError, match="unknown AGV 'ghost'"):
        apply(s, VehicleIdentified(9.5, "ghost", "ACME", "SN-1"))


def test_every_event_survives_a_record_round_trip() -> None:
    identified = [VehicleIdentified(1.0, "a1", "ACME", "SN-42"),
                  VehicleIdentified(1.0, "a1", None, "SN-42")]  # fmt: skip
    for event in [*EVENTS, FaultRaised(1.0, "a1", "lost"), *identified]:
        assert from_record(to_record(event)) == event


@pytest.mark.parametrize(
    ("record", "message"),
    [
        ({"type": "Teleported", "t": 0}, "unknown event type"),
        ({"type": "ZoneBlocked", "t": 0, "zone": [1, 2], "colour": "red"}, "unexpected field"),
        ({"type": "ZoneBlocked", "t": 0}, "ZoneBlocked"),
        ({"type": "ZoneBlocked", "t": 0, "zone": [1, 2, 3]}, "ZoneBlocked"),
    ],
)
def test_malformed_records_are_refused_with_a_clear_error(record, message) -> None:
    with pytest.raises(TwinError, match=message):
        from_record(record)
