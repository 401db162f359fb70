"""Zone paths as VDA 5050 orders: the base and the horizon, updates stitched at the last base
node, topics and header counters, all as the specification says."""

from __future__ import annotations

import pytest

from agvtwin.adapters.vda5050.orders import QOS, RETAINED, Headers, OrderTrack, node_id, topic
from agvtwin.errors import ParameterError
from tests.adapters.test_vda5050_messages import _valid

PATH = [(1, 1), (1, 2), (1, 3), (2, 3), (3, 3), (3, 4)]
CENTRES = [(b + 0.5, -(a + 0.5)) for a, b in PATH]


def _headers() -> Headers:
    return Headers("2.1.0", "agvtwin", "agv-1")


def test_a_zone_path_is_an_order_with_the_released_zones_as_its_base() -> None:
    track = OrderTrack("o-1", PATH[0])
    order = track.message(_headers().next("order"), PATH, CENTRES, released=2, map_id="floor")
    _valid("2.1.0", "order", order.wire())
    assert [n.node_id for n in order.nodes] == [node_id(z) for z in PATH]
    assert [n.sequence_id for n in order.nodes] == [0, 2, 4, 6, 8, 10]
    assert [e.sequence_id for e in order.edges] == [1, 3, 5, 7, 9]
    assert [n.released for n in order.nodes] == [True, True, True, False, False, False]
    assert [e.released for e in order.edges] == [True, True, False, False, False]
    assert order.nodes[3].node_position.x == 3.5 and order.nodes[3].node_position.y == -2.5  # type: ignore[union-attr]
    assert order.edges[0].start_node_id == "zone-1-1" and order.edges[0].end_node_id == "zone-1-2"


def test_an_update_keeps_the_order_id_counts_up_and_stitches_at_the_last_base_node() -> None:
    track = OrderTrack("o-1", PATH[0])
    headers = _headers()
    track.message(headers.next("order"), PATH, CENTRES, released=2, map_id="floor")
    rest, centres = PATH[2:], CENTRES[2:]
    update = track.message(headers.next("order"), rest, centres, released=3, map_id="floor")
    _valid("2.1.0", "order", update.wire())
    assert update.order_id == "o-1" and update.order_update_id == 1 and update.header_id == 1
    assert update.nodes[0].node_id == "zone-1-3" and update.nodes[0].sequence_id == 4
    assert [n.sequence_id for n in update.nodes] == [4, 6, 8, 10]
    assert all(n.released for n in update.nodes) and update.edges[0].sequence_id == 5
    with pytest.raises(ParameterError, match="last base node zone-3-4"):
        track.message(headers.next("order"), PATH[1:], CENTRES[1:], released=1, map_id="floor")


def test_the_horizon_is_cut_to_the_agvs_limit_but_never_the_base() -> None:
    track = OrderTrack("o-1", PATH[0])
    order = track.message(_headers().next("order"), PATH, CENTRES, 1, "floor", max_nodes=4)
    assert len(order.nodes) == 4 and len(order.edges) == 3
    with pytest.raises(ParameterError, match="exceeds"):
        OrderTrack("o-2", PATH[0]).message(_headers().next("order"), PATH, CENTRES, 5, "floor", 3)


def test_topics_levels_qos_and_header_counters_follow_the_specification() -> None:
    assert topic("uagv", "v2", "agvtwin", "agv-1", "state") == "uagv/v2/agvtwin/agv-1/state"
    for bad in ("a/b", "", "x$", "#"):
        with pytest.raises(ParameterError):
            topic("uagv", "v2", "agvtwin", bad, "state")
    with pytest.raises(ParameterError, match="unknown VDA 5050 topic"):
        topic("uagv", "v2", "agvtwin", "agv-1", "telemetry")
    assert QOS.get("connection") == 1 and QOS.get("state", 0) == 0
    assert "connection" in RETAINED and "factsheet" in RETAINED
    h = _headers()
    assert [h.next("state")["header_id"] for _ in range(3)] == [0, 1, 2]
    assert h.next("order")["header_id"] == 0  # each topic counts on its own
