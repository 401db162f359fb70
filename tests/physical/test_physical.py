"""The physical layer: kinematic limits, battery, tracking, and the safety stop."""

import numpy as np
import pytest

from agvtwin.errors import ParameterError
from agvtwin.physical import (
    AgvParams,
    Command,
    Reference,
    contacts,
    fleet,
    safety_stops,
    step,
    track,
)

P = AgvParams()


def _command(n: int, v: float, omega: float = 0.0, brake=None, charging=None) -> Command:
    return Command(
        np.full(n, v), np.full(n, omega),
        np.zeros(n, bool) if brake is None else brake,
        np.zeros(n, bool) if charging is None else charging,
    )  # fmt: skip


def test_speed_follows_the_command_within_acceleration_and_maximum() -> None:
    s = fleet(np.zeros(3), np.zeros(3), np.zeros(3), P)
    speeds = []
    for _ in range(60):
        s = step(s, _command(3, 5.0), 0.1, P)
        speeds.append(s.v[0])
    assert np.all(np.diff(speeds) <= P.acceleration * 0.1 + 1e-12)
    assert max(speeds) == pytest.approx(P.max_speed)
    assert s.odometer[0] == pytest.approx(s.x[0])


def test_a_constant_turn_drives_on_a_circle() -> None:
    s = fleet(np.zeros(1), np.zeros(1), np.zeros(1), P)
    s = s.__class__(**{**s.__dict__, "v": np.array([0.5])})  # already at 0.5 m/s
    for _ in range(200):
        s = step(s, _command(1, 0.5, 1.0), 0.01 * np.pi, P)  # a full circle of radius 0.5 m
    assert (s.x[0], s.y[0]) == pytest.approx((0.0, 0.0), abs=1e-9)


def test_battery_drains_with_time_and_distance_and_fills_while_charging() -> None:
    s = fleet(np.zeros(2), np.zeros(2), np.zeros(2), P, charge=0.5)
    drive = step(s, _command(2, 1.0), 10.0, P)
    assert drive.charge_wh[0] < s.charge_wh[0]
    assert drive.energy_wh[0] == pytest.approx(
        P.idle_w * 10 / 3600 + P.wh_per_m * drive.odometer[0]
    )
    hour = step(s, _command(2, 0.0, charging=np.array([True, False])), 3600.0, P)
    assert hour.charge_wh[0] == pytest.approx(s.charge_wh[0] + P.charging_w - P.idle_w)
    charged = step(s, _command(2, 0.0, charging=np.array([True, False])), 7200.0, P)
    assert charged.charge_wh[0] == pytest.approx(P.battery_wh)  # full, never over
    assert charged.charge_wh[1] < s.charge_wh[1]


def test_the_safety_stop_fires_when_a_stopped_agv_blocks_the_way() -> None:
    # AGV 0 drives east at full speed towards AGV 1, which stands 3 m ahead; AGV 2 is beside
    # the lane and must not stop anyone
    s = fleet(np.array([0.0, 3.0, 1.5]), np.array([0.0, 0.0, 1.2]), np.zeros(3), P)
    s = s.__class__(**{**s.__dict__, "v": np.array([P.max_speed, 0.0, 0.0])})
    fired = False
    for _ in range(80):
        stop = safety_stops(s, np.array([P.max_speed, 0.0, 0.0]), P, 0.1)
        fired |= bool(stop[0])
        assert not stop[1] and not stop[2]
        s = step(s, _command(3, 0.0, brake=stop) if stop.any() else
                 Command(np.array([P.max_speed, 0, 0.0]), np.zeros(3), stop, np.zeros(3, bool)),
                 0.1, P)  # fmt: skip
    assert fired and s.v[0] == 0.0
    assert contacts(s, P) == 0 and 3.0 - s.x[0] >= 2 * P.footprint_radius


def test_contacts_count_overlapping_footprints() -> None:
    s = fleet(np.array([0.0, 0.8, 5.0]), np.zeros(3), np.zeros(3), P)
    assert contacts(s, P) == 1


def test_tracking_pulls_an_agv_back_onto_its_path() -> None:
    s = fleet(np.zeros(1), np.array([0.2]), np.zeros(1), P)  # 0.2 m left of the x axis
    for _ in range(100):
        ref = Reference(s.x.copy(), np.zeros(1), np.zeros(1), np.zeros(1), np.array([1.0]))
        s = step(s, track(s, ref, P), 0.1, P)
    assert abs(s.y[0]) < 0.01 and abs(s.yaw[0]) < 0.05


def test_impossible_parameters_are_refused() -> None:
    with pytest.raises(ParameterError, match="max_speed"):
        AgvParams(max_speed=0)
