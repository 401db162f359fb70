"""The twin's services, each on a hand-made twin: charging, progress monitor, faults, KPIs."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from types import MappingProxyType

import pytest

from agvtwin.errors import ParameterError
from agvtwin.physical.model import AgvParams
from agvtwin.twin.events import (
    AlarmRaised,
    ChargingStarted,
    ChargingStopped,
    Event,
    FaultRaised,
    MissionAssigned,
    MissionFinished,
    StateReported,
)
from agvtwin.twin.model import AgvTwin, TwinSnapshot, apply
from agvtwin.twin.services import (
    FaultDetector,
    Kpis,
    ProgressMonitor,
    ReserveCharging,
    deviation,
)
from tests.planning.conftest import floor

P = AgvParams()
GRAPH = floor(["..........", "..........", ".........."])  # 10 m x 3 m, 1 m zones


@dataclass
class FakeFleet:
    """A vehicle adapter that only writes down what it was told."""

    held: dict[str, bool] = field(default_factory=dict)
    sent: list[tuple[str, str]] = field(default_factory=list)
    resolved: list[str] = field(default_factory=list)
    now: float = 0.0
    limits: dict[str, float] = field(default_factory=dict)

    def silent_after(self, agv: str) -> float | None:
        return self.limits.get(agv)

    def hold_back(self, agv: str, held: bool) -> None:
        self.held[agv] = held

    def send_to_charger(self, agv: str, charger: str, until_wh: float, seconds: float) -> None:
        self.sent.append((agv, charger))

    def resolve(self, agv: str) -> None:
        self.resolved.append(agv)


@dataclass
class FakeTwin:
    snapshot: TwinSnapshot
    adapter: FakeFleet = field(default_factory=FakeFleet)
    graph: object = GRAPH
    chargers: dict = field(default_factory=lambda: {"c-near": (0, 1), "c-far": (0, 9)})
    params: AgvParams = P
    recorded: list[Event] = field(default_factory=list)

    def record(self, events) -> None:
        for e in events:
            self.snapshot = apply(self.snapshot, e)
            self.recorded.append(e)


def _twin(t: float, *agvs: AgvTwin) -> FakeTwin:
    return FakeTwin(TwinSnapshot(t=t, agvs=MappingProxyType({a.id: a for a in agvs})))


def _agv(name: str, wh: float, zone=(1, 1), **kw) -> AgvTwin:
    a, b = zone
    return AgvTwin(name, x=b + 0.5, y=-(a + 0.5), zone=zone, charge_wh=wh, seen=kw.pop("seen", 0.0),
                   **kw)  # fmt: skip


def test_charging_holds_back_a_low_agv_and_sends_it_to_the_nearest_free_charger() -> None:
    low = 0.15 * P.battery_wh + 5.0
    twin = _twin(0.0, _agv("a", low, mission=4), _agv("b", 900.0))
    service = ReserveCharging()
    service.step(twin)
    assert twin.adapter.held == {"a": True} and twin.adapter.sent == []  # first its mission
    twin.snapshot = replace(twin.snapshot, agvs=MappingProxyType(
        {"a": _agv("a", low), "b": _agv("b", 900.0)}))  # fmt: skip
    service.step(twin)
    assert twin.adapter.sent == [("a", "c-near")]


def test_an_agv_an_operator_sends_charges_after_its_mission_and_not_twice() -> None:
    twin = _twin(0.0, _agv("a", 900.0, mission=4))  # far above any reserve
    service = ReserveCharging()
    assert service.request("a")
    service.step(twin)
    assert twin.adapter.held == {"a": True} and twin.adapter.sent == []  # first its mission
    twin.snapshot = replace(twin.snapshot, agvs=MappingProxyType({"a": _agv("a", 900.0)}))
    service.step(twin)
    assert twin.adapter.sent == [("a", "c-near")]
    assert not service.request("a")  # on its way already


def test_chargers_take_one_agv_each_and_the_lowest_charge_goes_first() -> None:
    agvs = [_agv(n, wh) for n, wh in (("a", 150.0), ("b", 120.0), ("c", 140.0))]
    twin = _twin(0.0, *agvs)
    service = ReserveCharging()
    service.step(twin)
    assert twin.adapter.sent == [("b", "c-near"), ("c", "c-far")]  # "a" waits in line
    assert service.summary()["waiting_for_charger"] == 1


def test_the_charge_estimate_counts_distance_and_time() -> None:
    service = ReserveCharging()
    agv = _agv("a", 500.0)
    assert service.estimate(agv, P) == 500.0
    later = replace(agv, seen=3600.0, odometer_m=1000.0)
    expected = 500.0 - P.idle_w - P.wh_per_m * 1000.0
    assert service.estimate(later, P) == pytest.approx(expected)


def test_an_agv_is_released_to_work_once_charged_even_within_one_period() -> None:
    twin = _twin(0.0, _agv("a", 100.0))
    service = ReserveCharging()
    service.step(twin)
    assert twin.adapter.sent == [("a", "c-near")]
    # the charge begins and ends between two steps of the service: it hears of both
    service.observe([ChargingStarted(1.0, "a", "c-near"), ChargingStopped(1.5, "a")])
    twin.snapshot = replace(twin.snapshot, t=2.0, agvs=MappingProxyType({"a": _agv("a", 300.0)}))
    service.step(twin)
    assert twin.adapter.held["a"] is False and service.charges == 1 and service.sent == {}


def test_an_agv_the_fleet_refuses_to_send_keeps_no_charger() -> None:
    twin = _twin(0.0, _agv("a", 100.0))

    def busy(agv: str, charger: str, until_wh: float, seconds: float) -> None:
        raise ParameterError(f"AGV {agv} has a mission or errand")

    twin.adapter.send_to_charger = busy  # type: ignore[method-assign]
    service = ReserveCharging()
    service.step(twin)
    assert service.sent == {}  # not taken: the next step tries again


def test_no_progress_raises_an_alarm_and_asks_for_the_complete_planner() -> None:
    path = ((1, 1), (1, 2), (1, 3))
    monitor = ProgressMonitor(after=60.0)
    twin = _twin(0.0, _agv("a", 900.0, mission=1, path=path))
    monitor.step(twin)
    twin.snapshot = replace(twin.snapshot, t=61.0)
    monitor.step(twin)
    assert [type(e) for e in twin.recorded] == [AlarmRaised] and twin.adapter.resolved == ["a"]
    nearer = _agv("a", 900.0, mission=1, path=path[1:], alarm="no progress")
    twin.snapshot = replace(twin.snapshot, t=62.0, agvs=MappingProxyType({"a": nearer}))
    monitor.step(twin)
    assert twin.snapshot.agvs["a"].alarm is None and monitor.summary()["cleared"] == 1


def test_moving_without_getting_nearer_is_no_progress_either() -> None:
    monitor = ProgressMonitor(after=30.0)
    there, back = ((1, 1), (1, 2), (1, 3)), ((1, 2), (1, 1), (1, 2), (1, 3))
    twin = _twin(0.0, _agv("a", 900.0, mission=1, path=there))
    for t in range(0, 40, 2):  # shuttles: odometer up, never fewer zones left
        path = there if t % 4 == 0 else back
        alarm = twin.snapshot.agvs["a"].alarm
        moved = _agv("a", 900.0, mission=1, path=path, odometer_m=float(t), alarm=alarm)
        twin.snapshot = replace(twin.snapshot, t=float(t), agvs=MappingProxyType({"a": moved}))
        monitor.step(twin)
    assert monitor.alarms == 1


def test_a_silent_agv_is_marked_faulty_and_well_again_when_it_reports() -> None:
    detector = FaultDetector(silent_after=3.0)
    twin = _twin(10.0, _agv("a", 900.0, seen=5.0))
    detector.step(twin)
    assert isinstance(twin.recorded[0], FaultRaised) and "silent" in twin.recorded[0].reason
    back = replace(twin.snapshot.agvs["a"], seen=11.0)
    twin.snapshot = replace(twin.snapshot, t=11.0, agvs=MappingProxyType({"a": back}))
    detector.step(twin)
    assert twin.snapshot.agvs["a"].fault is None


def test_the_monitor_clears_its_own_alarms_not_another_services() -> None:
    monitor = ProgressMonitor(after=60.0)
    twin = _twin(10.0, _agv("a", 900.0, alarm="cannot serve 2 of 9 stations"))
    monitor.step(twin)
    assert twin.snapshot.agvs["a"].alarm is not None and not twin.recorded


def test_a_fleet_that_stops_reporting_falls_silent_by_the_clock_not_the_last_event() -> None:
    detector = FaultDetector(silent_after=3.0)
    twin = _twin(10.0, _agv("a", 900.0, seen=9.5), _agv("b", 900.0, zone=(1, 5), seen=10.0))
    twin.adapter.now = 14.0  # the broker is down: no event since t = 10
    detector.step(twin)
    assert {e.agv for e in twin.recorded if isinstance(e, FaultRaised)} == {"a", "b"}


def test_each_agv_is_silent_after_the_limit_its_adapter_gives_by_its_rhythm() -> None:
    detector = FaultDetector(silent_after=3.0)
    twin = _twin(20.0, _agv("a", 900.0, seen=0.0), _agv("b", 900.0, zone=(1, 5), seen=0.0))
    twin.adapter.limits["a"] = 37.5  # it reports every 30 s
    detector.step(twin)
    assert [e.agv for e in twin.recorded if isinstance(e, FaultRaised)] == ["b"]


def test_a_fault_raised_by_another_is_left_for_it_to_clear() -> None:
    detector = FaultDetector(retry_after=30.0)
    twin = _twin(100.0, _agv("a", 900.0, seen=100.0, fault="rejects its orders: orderError"))
    detector.step(twin)
    assert twin.snapshot.agvs["a"].fault is not None and not twin.recorded


def test_an_agv_standing_with_its_way_released_is_stuck_but_not_one_waiting_for_it() -> None:
    detector = FaultDetector(stuck_after=60.0)
    path = ((1, 1), (1, 2))
    alone = _twin(0.0, _agv("a", 900.0, mission=1, path=path, released=1))
    queued = _twin(0.0, _agv("a", 900.0, mission=1, path=path, released=0))
    for twin in (alone, queued):
        for t in (0.0, 30.0, 61.0):
            agvs = {k: replace(v, seen=t) for k, v in twin.snapshot.agvs.items()}
            twin.snapshot = replace(twin.snapshot, t=t, agvs=MappingProxyType(agvs))
            detector.step(twin)
    assert alone.snapshot.agvs["a"].fault is not None
    assert alone.snapshot.agvs["a"].fault.startswith("stuck")
    assert queued.snapshot.agvs["a"].fault is None


def test_an_agv_that_waited_its_turn_is_not_stuck_the_moment_its_way_opens() -> None:
    detector = FaultDetector(stuck_after=60.0)
    path = ((1, 1), (1, 2))
    twin = _twin(0.0, _agv("a", 900.0, mission=1, path=path, released=0))
    for t, released in ((0.0, 0), (50.0, 0), (99.0, 0), (100.0, 1), (120.0, 1), (161.0, 1)):
        agv = replace(twin.snapshot.agvs["a"], seen=t, released=released)
        twin.snapshot = replace(twin.snapshot, t=t, agvs=MappingProxyType({"a": agv}))
        detector.step(twin)
        if t <= 120.0:  # 120 s standing, only 21 of them with its way open
            assert twin.snapshot.agvs["a"].fault is None, t
    assert twin.snapshot.agvs["a"].fault is not None  # 62 s with its way open: stuck


def test_deviation_is_the_distance_outside_the_zones_of_its_way() -> None:
    on_way = _agv("a", 900.0, path=((1, 1), (1, 2)))
    assert deviation(on_way, GRAPH) == 0.0
    off = replace(on_way, y=on_way.y + 1.2)  # 1.2 m north of the zone centre: 0.7 m outside
    assert deviation(off, GRAPH) == pytest.approx(0.7)
    detector = FaultDetector(tolerance=0.5)
    twin = _twin(0.0, off)
    detector.step(twin)
    assert twin.snapshot.agvs["a"].fault.startswith("deviation")


def _reports(t: float) -> list[Event]:
    """Both AGVs of the KPI tests standing in zone (1, 1) and (1, 5) at time t."""
    return [StateReported(t, "a", 1.5, -1.5, 0.0, 0.0, 900.0, 0.0, (1, 1)),
            StateReported(t, "b", 5.5, -1.5, 0.0, 0.0, 900.0, 0.0, (1, 5))]  # fmt: skip


def _kpi_events(t: float) -> list[Event]:
    """What the KPI tests' twin records at second t: a's mission 1 from 0 s to 10 s."""
    events = _reports(t)
    if t == 0:
        events.append(MissionAssigned(t, "a", 1))
    if t == 10:
        events.append(MissionFinished(t, "a", 1))
    return events


def test_kpis_count_missions_utilisation_and_congestion() -> None:
    kpis = Kpis()
    twin = _twin(0.0)
    for t in range(11):
        events = _kpi_events(float(t))
        twin.record(events)
        kpis.observe(events)
        kpis.step(twin)
    s = kpis.summary()
    assert s["mean_mission_seconds"] == 10.0
    assert s["utilisation"] == {"a": 0.9, "b": 0.0}
    assert s["congested_zones"][0] == {"zone": [1, 1], "waiting_seconds": 9.0}
    assert s["throughput_per_hour"] == pytest.approx(360.0)
    assert (s["from_seconds"], s["to_seconds"], s["missions_delivered"]) == (0.0, 10.0, 1)


def test_kpis_of_a_resumed_twin_cover_its_history_too() -> None:
    """The history (0 to 10 s) reaches the service through observe before its first step,
    as a resumed twin gives it; the run goes on live to 20 s with a second mission."""
    history = [e for t in range(11) for e in _kpi_events(float(t))]
    kpis = Kpis()
    kpis.observe(history)
    twin = _twin(0.0)
    twin.record(history)
    for t in range(11, 21):
        events = _reports(float(t))
        if t == 12:
            events.append(MissionAssigned(t, "b", 2))
        if t == 18:
            events.append(MissionFinished(t, "b", 2))
        twin.record(events)
        kpis.observe(events)
        kpis.step(twin)
    s = kpis.summary()
    assert (s["from_seconds"], s["to_seconds"], s["missions_delivered"]) == (0.0, 20.0, 2)
    assert s["throughput_per_hour"] == pytest.approx(2 / 20 * 3600)  # not 2 in 10 s
    assert s["mean_mission_seconds"] == pytest.approx((10.0 + 6.0) / 2)
    assert s["utilisation"] == {"a": 0.45, "b": 0.3}  # 9 s and 6 s of 20
    assert sum(kpis.present.values()) == pytest.approx(2 * 20.0)  # both AGVs, all along
