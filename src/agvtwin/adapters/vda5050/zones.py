"""The floor's zones as VDA 5050 3.0 zones (section 6.4): what the master sends to vehicles
whose factsheet lists them in ``supportedZones``.

The second control layer's zones are squares of the floor grid, and its zone reservations say
which AGV may be in each. As a zone set: every free zone is a RELEASE zone (a vehicle enters it
only when the master grants its request, which the master does when the reservations give the
zone to that vehicle), and every zone the twin has closed (by the map, an operator, a fault) a
BLOCKED one. A set never changes (6.4.2): when the closures change, the master sends a new set
under a new id and enables it.
"""

from __future__ import annotations

from collections.abc import Iterable

from agvtwin.adapters.vda5050.orders import node_id
from agvtwin.adapters.vda5050.v3_0.zone_set import Vertex, ZoneSet
from agvtwin.adapters.vda5050.v3_0.zone_set import Zone as ZoneMessage
from agvtwin.floor.domain import ZoneGeometry
from agvtwin.twin.events import Zone

SUPPORTED = ("RELEASE", "BLOCKED")
"""The zone types the master gives a vehicle (both, or it drives by orders alone)."""


def zone_of_id(zone_id: str) -> Zone | None:
    """The floor zone a zone id names (``zone-ROW-COLUMN``), None for another id."""
    parts = zone_id.split("-")
    if len(parts) != 3 or parts[0] != "zone" or not all(p.isdigit() for p in parts[1:]):
        return None
    return int(parts[1]), int(parts[2])


def square(geometry: ZoneGeometry, zone: Zone) -> list[Vertex]:
    """A zone's square in map coordinates, counter-clockwise (the grid's rows run down)."""
    a, b = zone
    s = geometry.zone_size
    corners = [(b * s, -(a + 1) * s), ((b + 1) * s, -(a + 1) * s), ((b + 1) * s, -a * s),
               (b * s, -a * s)]  # fmt: skip
    out = []
    for x, y in corners:
        mx, my = geometry.corner.apply(x, y)
        out.append(Vertex(x=round(float(mx), 6), y=round(float(my), 6)))
    return out


def zone_set(
    geometry: ZoneGeometry, zones: Iterable[Zone], closed: set[Zone], map_id: str, set_id: str
) -> ZoneSet:
    """The zone set ``set_id`` of map ``map_id``: each of ``zones`` (the free ones) a RELEASE
    zone whose id is its node's (``zone-ROW-COLUMN``: the order's nodes lie in them), each of
    ``closed`` a BLOCKED one. A vehicle that loses a grant inside stops (STOP)."""
    out = []
    for zone in sorted(set(zones) | closed):
        if zone in closed:
            out.append(ZoneMessage(zone_id=f"blocked-{zone[0]}-{zone[1]}", zone_type="BLOCKED",
                                   vertices=square(geometry, zone)))  # fmt: skip
        else:
            out.append(ZoneMessage(zone_id=node_id(zone), zone_type="RELEASE",
                                   vertices=square(geometry, zone),
                                   release_loss_behavior="STOP"))  # fmt: skip
    return ZoneSet(map_id=map_id, zone_set_id=set_id, zones=out)
