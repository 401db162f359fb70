"""The master's ear: VDA 5050 states and connections become twin events."""

from __future__ import annotations

import pytest

from agvtwin.adapters.vda5050.listener import StateMapper, zone_of
from agvtwin.adapters.vda5050.orders import Headers
from agvtwin.adapters.vda5050.v2_1.connection import Connection
from agvtwin.adapters.vda5050.v2_1.state import Error
from agvtwin.adapters.vda5050.vehicle import Vehicle
from agvtwin.floor.domain import Pose, ZoneGeometry
from agvtwin.twin.events import ConnectionChanged, FaultCleared, FaultRaised, StateReported
from agvtwin.twin.model import TwinSnapshot, apply

GEOMETRY = ZoneGeometry(10, 10, 1.0, Pose())  # zone (a, b) spans x in [b, b+1], y in [-a-1, -a]


def _state(v: Vehicle, h: Headers):
    return v.state(h.next("state"))


def test_a_state_becomes_a_state_report_with_charge_zone_and_distance() -> None:
    mapper = StateMapper(GEOMETRY, battery_wh=1000.0)
    v, h = Vehicle("agv-7", 2.5, -3.5, 0.5, "floor", charge=0.4), Headers("2.1.0", "m", "agv-7")
    (first,) = mapper.state(1.0, "agv-7", _state(v, h))
    assert isinstance(first, StateReported)
    assert (first.agv, first.zone, first.charge_wh, first.odometer_m) == (
        "agv-7",
        (3, 2),
        400.0,
        0.0,
    )
    assert first.yaw == pytest.approx(0.5)
    v.x += 3.0
    (second,) = mapper.state(2.0, "agv-7", _state(v, h))
    assert second.odometer_m == pytest.approx(3.0) and second.zone == (3, 5)
    snap = apply(apply(TwinSnapshot(), first), second)
    assert snap.agvs["agv-7"].odometer_m == pytest.approx(3.0)
    assert zone_of(GEOMETRY, -1.0, 0.5) is None  # off the grid


def test_a_fatal_error_raises_a_fault_and_its_end_clears_it() -> None:
    mapper = StateMapper(GEOMETRY, battery_wh=1000.0)
    v, h = Vehicle("agv-1", 1.5, -1.5, 0.0, "floor"), Headers("2.1.0", "m", "agv-1")
    mapper.state(1.0, "agv-1", _state(v, h))
    v.errors.append(Error(error_type="driveError", error_level="FATAL", error_description="motor"))
    events = mapper.state(2.0, "agv-1", _state(v, h))
    assert isinstance(events[1], FaultRaised) and "driveError" in events[1].reason
    assert len(mapper.state(3.0, "agv-1", _state(v, h))) == 1  # raised once
    v.errors.clear()
    assert isinstance(mapper.state(4.0, "agv-1", _state(v, h))[1], FaultCleared)
    c = Connection(
        **Headers("2.1.0", "m", "agv-1").next("connection"), connection_state="CONNECTIONBROKEN"
    )
    assert mapper.connection(5.0, "agv-1", c) == [ConnectionChanged(5.0, "agv-1", False)]
    stranger = c.model_copy(update={"serial_number": "agv-99"})
    assert mapper.connection(5.0, "agv-9", stranger) == []  # the twin learns of AGVs from states
