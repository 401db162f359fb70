"""The master control's side of one AGV's order: it sends the order and its updates, resends
each until the AGV's state acknowledges it, and tells how far the AGV has come and whether it
rejected the order.

An order message is sent with QoS 0 (section 6.2): it may be lost, or reach an AGV that is
not listening yet. So the master resends it (a new ``headerId``, the same order and update)
every ``resend_after`` seconds until a state reports that ``orderId`` with that
``orderUpdateId`` or a later one; an AGV ignores an update it already has (section 6.6.4.3).
A state whose errors name this order's id (``orderError``, ``orderUpdateError``,
``validationError``) rejects it: the master then plans the AGV anew.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

from agvtwin.adapters.vda5050.orders import Headers, OrderTrack, node_id
from agvtwin.adapters.vda5050.v2_1.order import Action, Order
from agvtwin.adapters.vda5050.v2_1.state import State
from agvtwin.twin.events import Zone

REJECTIONS = (
    "orderError", "orderUpdateError", "validationError",  # 2.x
    "VALIDATION_FAILURE", "UNSUPPORTED_PARAMETER", "INVALID_ORDER_ACTION",  # 3.0 (6.1.4)
    "OUTDATED_ORDER_UPDATE", "SAME_ORDER_UPDATE_ID", "OTHER_ORDER_ACTIVE",
    "START_NODE_OUT_OF_RANGE", "NO_ROUTE_TO_TARGET", "UNKNOWN_MAP_ID",
)  # fmt: skip
"""Error types with which a vehicle refuses an order (3.0's ``MOBILE_ROBOT_NOT_AVAILABLE`` is
no refusal: the vehicle takes orders again once back in an automatic mode)."""
LATE = 2.0
"""Seconds after sending by which a vehicle has taken up or refused an order: a refusal's error
that names no order (3.0 need not) and was there before counts as this order's refusal after
that long without the order taken up (a vehicle reports it until it accepts a new order)."""


class Publisher(Protocol):
    """Where messages go (an MQTT :class:`~agvtwin.adapters.vda5050.mqtt.Client`)."""

    def publish(self, topic: str, payload: bytes, name: str) -> None:
        """Send ``payload`` on ``topic`` as VDA 5050 says for topic kind ``name``."""
        ...


@dataclass
class OrderSender:
    """One AGV's order, as the master sends it.

    Args:
        client: the master's MQTT connection.
        topic: the AGV's ``order`` topic.
        headers: the master's header counter for that AGV.
        track: the order being built (its id and stitching node).
        map_id: the map the nodes lie on.
        centre: a zone's centre in map coordinates.
        max_nodes: the most nodes an order may hold (the AGV's factsheet).
        resend_after: seconds without acknowledgement after which the message goes again.
        encode: how an order goes on the wire (default: as 2.x; a 3.0 vehicle's in 3.0).
    """

    client: Publisher
    topic: str
    headers: Headers
    track: OrderTrack
    map_id: str
    centre: Callable[[Zone], tuple[float, float]]
    max_nodes: int | None = None
    resend_after: float = 1.0
    encode: Callable[[Order], bytes] = Order.encode
    sent: Order | None = None
    sent_at: float = 0.0
    acknowledged: bool = True
    resends: int = 0
    last_node: str = ""
    rejected: str | None = None
    """Why the AGV rejected the order (its error's type and description), if it did."""
    accepted: bool = False
    """Whether the AGV's state has taken up the last message sent (it runs that update)."""
    traversed: list[str] = field(default_factory=list)
    errors: set[tuple[str, str]] = field(default_factory=set)
    """The errors (type, description) of the last state heard."""
    errors_before: set[tuple[str, str]] = field(default_factory=set)
    """Those of the last state heard before the last message was sent."""

    def send(
        self,
        path: Sequence[Zone],
        released: int,
        now: float,
        actions: Sequence[Sequence[Action]] | None = None,
        deviation: float | None = None,
    ) -> Order:
        """Send ``path`` (from the last base node on) with its first ``released`` zones after
        that node released, ``actions`` on its nodes (``deviation``: see
        :meth:`OrderTrack.message`); returns the message."""
        message = self.track.message(self.headers.next("order"), path,
                                     [self.centre(z) for z in path], released, self.map_id,
                                     self.max_nodes, actions, deviation)  # fmt: skip
        self.sent, self.sent_at, self.acknowledged = message, now, False
        self.rejected, self.accepted = None, False
        self.errors_before = set(self.errors)
        self.client.publish(self.topic, self.encode(message), "order")
        return message

    def heard(self, state: State, now: float | None = None) -> None:
        """What the AGV's state says of the order (heard at ``now``): acknowledged, progress,
        rejection. A refusal counts when its error names this order and update, or names no
        order (3.0) and is new since the order went, or is still there :data:`LATE` seconds
        after it went without the order taken up."""
        self.errors = {(e.error_type, e.error_description or "") for e in state.errors}
        if self.sent is None:
            return
        taken = (state.order_id == self.sent.order_id
                 and state.order_update_id >= self.sent.order_update_id)  # fmt: skip
        if taken:
            self.acknowledged = self.accepted = True
        if state.last_node_id and state.last_node_id != self.last_node:
            self.last_node = state.last_node_id
            self.traversed.append(state.last_node_id)
        for e in state.errors:
            refs = {r.reference_key: r.reference_value for r in e.error_references or []}
            update = refs.get("orderUpdateId", str(self.sent.order_update_id))
            if e.error_type not in REJECTIONS or update != str(self.sent.order_update_id):
                continue
            if refs.get("topic", "order") != "order":  # e.g. instant actions it could not read
                continue
            if "orderId" in refs:
                if refs["orderId"] != self.sent.order_id:
                    continue
            else:  # 3.0 need not name the order: new since it went, or still there late
                new = (e.error_type, e.error_description or "") not in self.errors_before
                late = now is not None and now - self.sent_at >= LATE
                if taken or not (new or late):
                    continue
            self.rejected = f"{e.error_type}: {e.error_description or ''}".strip()
            self.acknowledged = True  # answered: no point in sending it again

    def tick(self, now: float) -> bool:
        """Resend the last message if it is still not acknowledged; True if it went again."""
        if self.sent is None or self.acknowledged or now - self.sent_at < self.resend_after:
            return False
        again = self.sent.model_copy(update=self.headers.next("order"))
        self.client.publish(self.topic, self.encode(again), "order")
        self.sent_at = now
        self.resends += 1
        return True

    def reached(self, zone: Zone) -> bool:
        """Whether the AGV has traversed the node of ``zone`` (in this order)."""
        return node_id(zone) in self.traversed
