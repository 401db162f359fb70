"""What the page shows, computed from the twin: pure functions from the floor model, snapshots
and poses to plain JSON-ready values. The page only draws; every figure it shows is made here.

The page draws in *zone units* of the floor model's zone grid: column ``b`` and row ``a`` of a
point, as floats (zone ``(a, b)`` spans columns ``b .. b + 1`` and rows ``a .. a + 1``), so
that floors turned against the map (``align``) draw square on the screen. Headings are angles
on the screen: clockwise from the direction of increasing column.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import asdict
from typing import Any

import numpy as np

from agvtwin.floor.domain import ZoneGeometry
from agvtwin.floor.model import FloorModel
from agvtwin.floor.render import MARGIN_ZONES
from agvtwin.twin.events import (
    AlarmCleared,
    AlarmRaised,
    ChargingStarted,
    ChargingStopped,
    ConnectionChanged,
    Event,
    FaultCleared,
    FaultRaised,
    MapUpdated,
    MissionAssigned,
    MissionFinished,
    MissionWithdrawn,
    PathPlanned,
    PauseChanged,
    StateReported,
    VehicleIdentified,
    Zone,
    ZoneBlocked,
    ZoneUnblocked,
)
from agvtwin.twin.model import AgvTwin, Status, TwinSnapshot
from agvtwin.twin.vehicles import MissionInfo, Pose

STATES = ("idle", "moving", "waiting", "charging", "paused", "fault")
"""The colours of the page's AGVs: what each is doing, as the page's legend names it."""
MOVING = 0.02
"""m/s above which an AGV counts as moving."""


def floor_view(
    floor: FloorModel, stations: Mapping[str, Zone], chargers: Iterable[str], image: tuple[int, int]
) -> dict[str, Any]:
    """The floor as the page draws it: the zone grid, which zones are free, the stations and
    the map picture (``image``: its size in pixels, with :data:`MARGIN_ZONES` zones of map
    round the grid)."""
    graph = floor.graph
    rows, cols = graph.shape
    charging = set(chargers)
    return {
        "rows": rows,
        "cols": cols,
        "zone_size": graph.geometry.zone_size,
        "margin": MARGIN_ZONES,
        "free": ["".join("." if f else "#" for f in row) for row in graph.free.tolist()],
        "stations": [
            {"name": name, "zone": list(zone), "kind": "charger" if name in charging else "station"}
            for name, zone in stations.items()
        ],
        "map": {"url": "/api/floor/map.png", "width": image[0], "height": image[1]},
    }


def grid_pose(geometry: ZoneGeometry, x: float, y: float, yaw: float) -> tuple[float, float, float]:
    """A world pose in zone units: (column, row, heading on the screen)."""
    lx, ly = geometry.corner.invert(x, y)
    s = geometry.zone_size
    local = yaw - geometry.corner.yaw
    angle = math.atan2(-math.sin(local), math.cos(local))  # rows grow downwards
    return float(lx) / s, -float(ly) / s, angle


def agv_state(agv: AgvTwin, speed: float) -> str:
    """One of :data:`STATES`: fault, paused and charging first, then moving or waiting (with
    work but standing), else idle."""
    status = agv.status
    if status is Status.FAULT:
        return "fault"
    if status is Status.PAUSED:
        return "paused"
    if status is Status.CHARGING:
        return "charging"
    if speed > MOVING:
        return "moving"
    return "waiting" if agv.mission is not None or agv.released > 0 else "idle"


def agv_rows(
    snapshot: TwinSnapshot, poses: Iterable[Pose], geometry: ZoneGeometry, battery_wh: float
) -> list[list[float]]:
    """Per AGV, in the order of ``poses``: column, row, heading, index into :data:`STATES`,
    state of charge in percent (rounded: the page needs no more, 500 AGVs go at 10 Hz)."""
    out = []
    for p in poses:
        agv = snapshot.agvs.get(p.agv, AgvTwin(p.agv))
        col, row, angle = grid_pose(geometry, p.x, p.y, p.yaw)
        soc = 100.0 * agv.charge_wh / battery_wh if battery_wh > 0 else 0.0
        state = STATES.index(agv_state(agv, p.speed))
        out.append([round(col, 3), round(row, 3), round(angle, 3), state, round(soc, 1)])
    return out


def agv_detail(agv: AgvTwin, battery_wh: float) -> dict[str, Any]:
    """One AGV for the API and the page's details panel (its ``manufacturer`` and
    ``serial_number`` too, and ``vehicle``: the two for people, :func:`vehicle_label`)."""
    out = asdict(agv)
    out["vehicle"] = vehicle_label(agv.manufacturer, agv.serial_number)
    out["zone"] = list(agv.zone) if agv.zone is not None else None
    out["path"] = [list(z) for z in agv.path]
    out["status"] = agv.status.value
    out["state"] = agv_state(agv, agv.speed)
    out["state_of_charge"] = round(agv.charge_wh / battery_wh, 4) if battery_wh > 0 else None
    return out


def vehicle_label(manufacturer: str | None, serial_number: str | None) -> str:
    """Who a vehicle is, for people: ``MANUFACTURER / SERIAL`` (VDA 5050's identity)."""
    if serial_number is None:
        return "not identified yet"
    if manufacturer is None:
        return f"serial number {serial_number} (manufacturer not heard yet)"
    return f"{manufacturer} / {serial_number}"


def vehicle_labels(snapshot: TwinSnapshot) -> dict[str, str]:
    """Every AGV's :func:`vehicle_label`, by name (the page's tooltips)."""
    return {name: vehicle_label(a.manufacturer, a.serial_number)
            for name, a in snapshot.agvs.items()}  # fmt: skip


def mission_detail(m: MissionInfo) -> dict[str, Any]:
    """One mission for the API."""
    return asdict(m)


def event_line(seq: int, event: Event) -> dict[str, Any] | None:
    """An event for the page's log (None for the frequent ones it leaves out: state reports,
    planned paths, and map updates that replanned no AGV)."""
    if isinstance(event, StateReported | PathPlanned):
        return None
    if isinstance(event, MapUpdated) and not event.replanned:
        return None  # a person walking by: the page shows the closed zones as they change
    agv = getattr(event, "agv", None)
    return {"seq": seq, "t": round(event.t, 1), "type": type(event).__name__, "agv": agv,
            "text": _text(event)}  # fmt: skip


def _text(e: Event) -> str:
    if isinstance(e, MissionAssigned):
        return f"{e.agv} takes mission {e.mission}"
    if isinstance(e, MissionFinished):
        return f"{e.agv} delivered mission {e.mission}"
    if isinstance(e, MissionWithdrawn):
        return f"mission {e.mission} taken back from {e.agv}"
    if isinstance(e, MapUpdated):
        closed = ", ".join(str(list(z)) for z in e.closed) or "none"
        return f"map {e.version}: zones closed {closed}; {len(e.replanned)} AGVs replanned"
    if isinstance(e, ZoneBlocked):
        return f"zone {list(e.zone)} blocked by an operator"
    if isinstance(e, ZoneUnblocked):
        return f"zone {list(e.zone)} opened by an operator"
    if isinstance(e, ChargingStarted):
        return f"{e.agv} charging at {e.charger}"
    if isinstance(e, ChargingStopped):
        return f"{e.agv} done charging"
    if isinstance(e, FaultRaised):
        return f"{e.agv} fault: {e.reason}"
    if isinstance(e, FaultCleared):
        return f"{e.agv} fault cleared"
    if isinstance(e, AlarmRaised):
        return f"{e.agv} alarm: {e.reason}"
    if isinstance(e, AlarmCleared):
        return f"{e.agv} alarm cleared"
    if isinstance(e, ConnectionChanged):
        return f"{e.agv} {'connected' if e.connected else 'lost'}"
    if isinstance(e, PauseChanged):
        return f"{e.agv} {'paused' if e.paused else 'goes on'}"
    if isinstance(e, VehicleIdentified):
        return f"{e.agv} is {vehicle_label(e.manufacturer, e.serial_number)}"
    return type(e).__name__


def heat(present: Mapping[Zone, float]) -> dict[str, Any]:
    """The heat map: AGV-seconds per zone, and the most in any one zone."""
    zones = [[a, b, round(s, 1)] for (a, b), s in sorted(present.items())]
    return {"zones": zones, "max": max((z[2] for z in zones), default=0.0)}


def zone_list(zones: Iterable[Zone]) -> list[list[int]]:
    """Zones as sorted ``[row, column]`` lists."""
    return [list(z) for z in sorted(zones)]


def kpis(snapshot: TwinSnapshot, summary: Mapping[str, Any], released: int) -> dict[str, Any]:
    """The KPI panel: missions done and released, throughput, mean mission time, alarms."""
    k = summary.get("kpis", {})
    monitor = summary.get("monitor", {})
    throughput, mean = k.get("throughput_per_hour"), k.get("mean_mission_seconds")
    return {
        "t": round(snapshot.t, 1),
        "missions_done": sum(a.delivered for a in snapshot.agvs.values()),
        "missions_released": released,
        "throughput_per_hour": round(throughput, 1) if throughput is not None else None,
        "mean_mission_seconds": round(mean, 1) if mean is not None else None,
        "alarms": monitor.get("alarms", 0),
        "faults": sum(1 for a in snapshot.agvs.values() if a.fault is not None),
        "charging": sum(1 for a in snapshot.agvs.values() if a.charger is not None),
        "utilisation": _mean(k.get("utilisation", {}).values()),
    }


def _mean(values: Iterable[float]) -> float | None:
    v = list(values)
    return round(float(np.mean(v)), 3) if v else None
