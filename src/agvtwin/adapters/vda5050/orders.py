"""Zone paths as VDA 5050 orders: topics, header counters, and the orders themselves.

The second control layer plans each AGV a path of zones and releases the zones it may enter
now (the zone reservations). As an order (VDA 5050 section 6.6), each zone is a node at the
zone's centre in map coordinates and each step between two zones an edge; the released zones
are the *base* (``released: true``), the planned rest the *horizon*. As the plan goes on, the
master sends *order updates*: the same ``orderId``, ``orderUpdateId`` one higher, beginning at
the last node of the base sent before, with the same ``sequenceId`` (the stitching node), so
that the AGV can join the new part to what it drives. ``sequenceId`` counts nodes and edges
along the order: nodes are even, edges odd.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from agvtwin.adapters.vda5050.common import timestamp
from agvtwin.adapters.vda5050.v2_1 import order as v2_1
from agvtwin.errors import ParameterError
from agvtwin.twin.events import Zone

INTERFACE = "uagv"
"""The default first topic level (the specification's suggestion)."""
TOPICS = ("order", "instantActions", "state", "visualization", "connection", "factsheet",
          "zoneSet", "responses")  # fmt: skip
"""The topics (the last two are VDA 5050 3.0's)."""
QOS = {"connection": 1}
"""MQTT QoS per topic (section 6.2): 1 for ``connection``, 0 for the others."""
RETAINED = ("connection", "factsheet")
"""Topics sent with the retained flag (sections 6.14 and 6.15)."""


def topic(interface: str, major: str, manufacturer: str, serial: str, name: str) -> str:
    """``interfaceName/majorVersion/manufacturer/serialNumber/topic``.

    Raises:
        ParameterError: when a level holds ``/``, ``$``, ``#`` or ``+`` (or is empty).
    """
    for level in (interface, major, manufacturer, serial):
        if not level or any(c in level for c in "/$#+"):
            raise ParameterError(
                f"{level!r} cannot be a VDA 5050 topic level: no '/', '$', '#' or '+', not empty"
            )
    if name not in TOPICS:
        raise ParameterError(f"unknown VDA 5050 topic {name!r}; the topics are {', '.join(TOPICS)}")
    return f"{interface}/{major}/{manufacturer}/{serial}/{name}"


@dataclass
class Headers:
    """The header of each message a client sends: ``headerId`` counts up per topic."""

    version: str
    manufacturer: str
    serial: str
    counts: dict[str, int] = field(default_factory=dict)
    clock: Callable[[], str] = timestamp

    def next(self, name: str) -> dict[str, object]:
        """The header fields of the next message on topic ``name``."""
        n = self.counts.get(name, -1) + 1
        self.counts[name] = n
        return {"header_id": n, "timestamp": self.clock(), "version": self.version,
                "manufacturer": self.manufacturer, "serial_number": self.serial}  # fmt: skip


def topic_major(version: str) -> str:
    """The topics' major version level of a protocol version (``v2``, ``v3``)."""
    return f"v{version.partition('.')[0]}"


def node_id(zone: Zone) -> str:
    """A zone's node id: ``zone-ROW-COLUMN``."""
    return f"zone-{zone[0]}-{zone[1]}"


@dataclass
class OrderTrack:
    """One AGV's order as the master sends it: its id, the last update's id, and the last
    node of the base sent so far (where the next update stitches on).

    Args:
        order_id: the order's id.
        start: the zone the AGV stands in when the order begins (its first node).
    """

    order_id: str
    start: Zone
    update_id: int = -1
    last_base: Zone | None = None
    last_base_seq: int = 0

    def message(
        self,
        headers: dict[str, object],
        path: Sequence[Zone],
        centres: Sequence[tuple[float, float]],
        released: int,
        map_id: str,
        max_nodes: int | None = None,
        actions: Sequence[Sequence[v2_1.Action]] | None = None,
        deviation: float | None = None,
    ) -> v2_1.Order:
        """The next order message for ``path`` (from the last base node on; zone centres in
        map coordinates), its first ``released`` zones after the first released: the base;
        the rest, up to ``max_nodes`` nodes in all (the AGV's factsheet limit), the horizon.
        ``actions`` go on each node of ``path``; ``deviation`` (metres) is how far from the
        first node of a new order the AGV may stand (it may have stopped off a zone centre).

        Raises:
            ParameterError: when the path does not begin at the last base node sent (a new
                route needs a new order), is empty, or the base alone exceeds ``max_nodes``.
        """
        if not path or len(path) != len(centres):
            raise ParameterError("an order needs a path of zones and one centre for each")
        stitch = self.last_base if self.last_base is not None else self.start
        if tuple(path[0]) != tuple(stitch):
            raise ParameterError(
                f"an order update must begin at the last base node {node_id(stitch)}, not at "
                f"{node_id(path[0])}: cancel the order and send a new one"
            )
        base = min(max(released, 0), len(path) - 1)
        count = len(path) if max_nodes is None else min(len(path), max_nodes)
        if base + 1 > count:
            raise ParameterError(f"the base ({base + 1} nodes) exceeds the AGV's {count}")
        new = self.last_base is None
        nodes, edges = [], []
        for k in range(count):
            seq = self.last_base_seq + 2 * k
            x, y = centres[k]
            allowed = deviation if k == 0 and new else None
            nodes.append(v2_1.Node(
                node_id=node_id(path[k]), sequence_id=seq, released=k <= base,
                node_position=v2_1.NodePosition(x=x, y=y, map_id=map_id,
                                                allowed_deviation_xy=allowed),
                actions=list(actions[k]) if actions is not None else [],
            ))  # fmt: skip
            if k > 0:
                edges.append(v2_1.Edge(
                    edge_id=f"{node_id(path[k - 1])}--{node_id(path[k])}", sequence_id=seq - 1,
                    released=k <= base, start_node_id=node_id(path[k - 1]),
                    end_node_id=node_id(path[k]),
                ))  # fmt: skip
        self.update_id += 1
        message = v2_1.Order(**headers, order_id=self.order_id, order_update_id=self.update_id,
                             nodes=nodes, edges=edges)  # fmt: skip
        self.last_base = (int(path[base][0]), int(path[base][1]))
        self.last_base_seq += 2 * base
        return message
