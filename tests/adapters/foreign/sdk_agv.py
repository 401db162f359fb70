"""VDA 5050 2.1 vehicles that are not ours: the PyPI library vda5050-sdk (pinned by
scripts/foreign-vehicles, put on the path by the test), one ``VehicleClient`` each, on one
broker.

The library decides what a vehicle does with what the master sends: it validates every order
and instantActions message against the official schemas it bundles (``validate_messages``),
accepts or rejects orders (its 9-step acceptance: stitching, orderUpdateId, reachability of
the first node), keeps the state (nodeStates, edgeStates, actionStates, lastNodeId,
newBaseRequest), handles cancelOrder, stateRequest, startPause and stopPause, and publishes
states, connection and factsheet. The library has neither an MQTT client of paho's (its own
needs aiomqtt, which agvtwin does not install) nor motion, so the harness adds those two:
``PahoTransport`` (the library's ``ITransport`` port over paho) and ``Driver``, which moves
the vehicle at a fixed speed to the released nodes the library's state still lists, reports
each node traversed to the library and runs the node's actions (RUNNING, their ``duration``,
FINISHED). The library's own ``OrderExecutor`` is not used: it jumps to each node at once,
and it goes on with an order the master cancelled (a bug of vda5050-sdk 0.2.0, worked round
here: the driver follows the library's nodeStates, which cancelOrder clears).

usage: python sdk_agv.py '{"broker": "mqtt://127.0.0.1:1883", "manufacturer": "sdk",
  "mapId": "e2e", "speed": 1.0, "factsheet": "path.json",
  "vehicles": [{"serial": "agv-1", "x": 5.5, "y": 8.5, "theta": 0}]}'
Runs until SIGTERM or SIGINT, then says OFFLINE.
"""

from __future__ import annotations

import asyncio
import json
import math
import signal
import sys
from typing import Any
from urllib.parse import urlparse

import paho.mqtt.client as mqtt
from paho.mqtt.enums import CallbackAPIVersion
from vda5050 import VehicleClient, VehicleConfig
from vda5050.model.enums import ActionStatus
from vda5050.model.factsheet import Factsheet
from vda5050.model.order import Node, Order
from vda5050.model.state import Load
from vda5050.ports.transport import Message, MessageHandler

TICK = 0.1
"""Seconds between the driver's steps."""


class PahoTransport:
    """vda5050-sdk's ``ITransport`` over paho-mqtt: paho's network thread hands each message
    to the asyncio loop."""

    def __init__(self, url: str, client_id: str) -> None:
        parsed = urlparse(url)
        self.host, self.port = parsed.hostname or "127.0.0.1", parsed.port or 1883
        self.client = mqtt.Client(CallbackAPIVersion.VERSION2, client_id=client_id)
        self.handlers: list[tuple[str, MessageHandler]] = []
        self.loop = asyncio.get_running_loop()
        self.client.on_message = self._message

    async def connect(self, *, will: Message | None = None) -> None:
        if will is not None:
            self.client.will_set(will.topic, will.payload, will.qos, will.retain)
        connected = self.loop.create_future()

        def on_connect(client: Any, userdata: Any, flags: Any, reason: Any, props: Any) -> None:
            self.loop.call_soon_threadsafe(lambda: connected.done() or connected.set_result(reason))

        self.client.on_connect = on_connect
        self.client.connect(self.host, self.port, keepalive=15)
        self.client.loop_start()
        await asyncio.wait_for(connected, 10)

    async def disconnect(self) -> None:
        self.client.disconnect()
        self.client.loop_stop()

    async def publish(
        self, topic: str, payload: bytes, *, qos: int = 0, retain: bool = False
    ) -> None:
        self.client.publish(topic, payload, qos, retain)

    async def subscribe(self, topic: str, handler: MessageHandler, *, qos: int = 0) -> None:
        self.handlers.append((topic, handler))
        self.client.subscribe(topic, qos)

    def _message(self, client: Any, userdata: Any, message: mqtt.MQTTMessage) -> None:
        for pattern, handler in self.handlers:
            if mqtt.topic_matches_sub(pattern, message.topic):
                topic, payload = message.topic, bytes(message.payload)
                self.loop.call_soon_threadsafe(
                    lambda h=handler, t=topic, p=payload: asyncio.ensure_future(h(t, p))
                )


class Driver:
    """The vehicle's motion: to each released node the library's state lists, in order."""

    def __init__(self, vc: VehicleClient, speed: float) -> None:
        self.vc, self.speed = vc, speed
        self.nodes: dict[tuple[str, int], Node] = {}
        """Every node of the orders the library accepted (their actions)."""
        self.ends: dict[tuple[str, int], str] = {}
        """Every edge's end node."""
        self.order_id: str | None = None
        self.ahead: list[Any] = []
        self.ahead_edges: list[Any] = []
        """The nodeStates and edgeStates of the library's state after the last order."""

    def take(self, order: Order) -> None:
        """An order or update the library accepted (it has applied it to its state)."""
        for node in order.nodes:
            self.nodes[(node.node_id, node.sequence_id)] = node
        pub = self.vc.publisher
        if order.order_id == self.order_id:
            # A bug of vda5050-sdk 0.2.0 worked round here (theirs, not the master's): on an
            # update its StatePublisher.apply_order rebuilds nodeStates and edgeStates from
            # the update alone, so the base nodes and edges still ahead of the vehicle that
            # the update does not repeat (VDA 5050 2.1 section 6.6.2: only the stitching
            # node is sent again) vanish from its state, and a vehicle following them would
            # skip them (cutting corners). The harness puts them back, in their order.
            done, first = pub.last_node_sequence_id, order.nodes[0].sequence_id
            have = {(n.node_id, n.sequence_id) for n in pub.node_states}
            nodes = [n for n in self.ahead if done < n.sequence_id < first
                     and (n.node_id, n.sequence_id) not in have]  # fmt: skip
            edges = [e for e in self.ahead_edges if done < e.sequence_id < first]
            pub.node_states = nodes + pub.node_states
            pub.edge_states = edges + [e for e in pub.edge_states if e not in edges]
            for e in edges:
                pub._edge_endpoints[(e.edge_id, e.sequence_id)] = self.ends[
                    e.edge_id, e.sequence_id
                ]
        for edge in order.edges:
            self.ends[edge.edge_id, edge.sequence_id] = edge.end_node_id
        self.order_id = order.order_id
        self.ahead, self.ahead_edges = list(pub.node_states), list(pub.edge_states)

    async def run(self) -> None:
        pub = self.vc.publisher
        while True:
            await asyncio.sleep(TICK)
            ahead = [n for n in pub.node_states if n.released and n.node_position is not None]
            pos = pub.agv_position
            if pub.paused or not ahead or pos is None:
                if pub.driving:
                    pub.set_driving(False)
                continue
            target = min(ahead, key=lambda n: n.sequence_id)
            goal = target.node_position
            assert goal is not None
            dx, dy = goal.x - pos.x, goal.y - pos.y
            gap, step = math.hypot(dx, dy), self.speed * TICK
            if gap > step:
                theta = math.atan2(dy, dx)
                x, y = pos.x + dx / gap * step, pos.y + dy / gap * step
                pub.set_driving(True)
                pub.update_position(x=x, y=y, theta=theta, map_id=goal.map_id)
                continue
            pub.update_position(x=goal.x, y=goal.y, theta=goal.theta if goal.theta is not None
                                else pos.theta, map_id=goal.map_id)  # fmt: skip
            pub.set_driving(False)
            pub.mark_node_traversed(target.node_id, target.sequence_id)
            node = self.nodes.get((target.node_id, target.sequence_id))
            for action in node.actions if node is not None else []:
                await self.act(action)

    async def act(self, action: Any) -> None:
        pub = self.vc.publisher
        values = {p.key: p.value for p in action.action_parameters or []}
        pub.report_action(action.action_id, ActionStatus.RUNNING, action_type=action.action_type)
        await asyncio.sleep(float(values.get("duration", 1.0)))
        if pub.action_status(action.action_id) is not ActionStatus.RUNNING:
            return  # cancelled meanwhile (cancelOrder)
        if action.action_type == "pick":
            pub.set_loads([Load(load_type=str(values.get("loadType", "EPAL")))])
        elif action.action_type == "drop":
            pub.set_loads([])
        pub.report_action(action.action_id, ActionStatus.FINISHED, action_type=action.action_type)


async def vehicle(options: dict[str, Any], v: dict[str, Any], stop: asyncio.Event) -> None:
    config = VehicleConfig(
        manufacturer=options["manufacturer"], serial_number=v["serial"],
        broker_url=options["broker"], protocol_version="2.1.0", state_interval=1.0,
        validate_messages=True,
    )  # fmt: skip
    with open(options["factsheet"]) as f:
        sheet = Factsheet.model_validate(json.load(f))
    transport = PahoTransport(options["broker"], f"sdk-{v['serial']}")
    vc = VehicleClient(config, transport=transport, factsheet_provider=lambda: sheet)
    driver = Driver(vc, float(options.get("speed", 1.0)))
    vc.on_order(driver.take)
    await vc.connect()
    vc.publisher.update_position(x=v["x"], y=v["y"], theta=v.get("theta", 0.0),
                                 map_id=options["mapId"])  # fmt: skip
    await vc._publish_factsheet()  # the library sends it only when asked (factsheetRequest)
    task = asyncio.create_task(driver.run())
    await stop.wait()
    task.cancel()
    await vc.disconnect()


async def main() -> None:
    options = json.loads(sys.argv[1])
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGTERM, signal.SIGINT):
        loop.add_signal_handler(sig, stop.set)
    vehicles = [vehicle(options, v, stop) for v in options["vehicles"]]
    print(f"starting {len(vehicles)} vda5050-sdk vehicles", flush=True)
    await asyncio.gather(*vehicles)


if __name__ == "__main__":
    asyncio.run(main())
