"""``agvtwin bench vda5050``: how many VDA 5050 states the twin takes in, and how late.

A local Mosquitto (Debian's, on a free port), ``agvtwin agv-sim`` with N AGVs in a process of
its own (state once a second, visualization ten times a second, as the issue asks), and in
this process the master's listener, which turns every state into twin events and applies them
to the live model with the pure reducer. For ``seconds`` it counts the states applied per
second and measures the delay from each state's timestamp (set when the AGV sent it) to the
twin's update. The goal: 200 AGVs with p99 under 50 ms on this machine.
"""

from __future__ import annotations

import subprocess
import sys
import threading
import time
from typing import Any

import numpy as np

from agvtwin.adapters.vda5050.listener import StateListener, StateMapper
from agvtwin.adapters.vda5050.mosquitto import local_broker
from agvtwin.adapters.vda5050.mqtt import Broker
from agvtwin.sim.scenario import find_scenario, load_scenario, resolve
from agvtwin.twin.events import Event, TwinError
from agvtwin.twin.model import TwinSnapshot, apply

SCENARIO = "example-factory"
"""The floor: the built-in example (24 x 40 zones, room for a few hundred AGVs)."""


def measure(
    agvs: int, seconds: float = 20.0, warm: float = 5.0, scenario: str = SCENARIO
) -> dict[str, Any]:
    """Run the fleet over a local broker and measure the twin's intake."""
    path = find_scenario(scenario)
    setup, _, floor = resolve(load_scenario(path), path.parent)
    snapshot = [TwinSnapshot()]
    rejected = [0]
    lock = threading.Lock()

    def deliver(events: list[Event]) -> None:
        with lock:
            for e in events:
                try:
                    snapshot[0] = apply(snapshot[0], e)
                except TwinError:
                    rejected[0] += 1

    with local_broker() as (host, port):
        broker = Broker(host, port)
        listener = StateListener(broker, StateMapper(floor.graph.geometry, setup.params.battery_wh),
                                 deliver)  # fmt: skip
        listener.start()
        sim = subprocess.Popen(
            [sys.executable, "-m", "agvtwin", "agv-sim", "--broker", f"mqtt://{host}:{port}",
             "--count", str(agvs), "--scenario", scenario],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
        )  # fmt: skip
        try:
            deadline = time.monotonic() + 120
            while len(snapshot[0].agvs) < agvs:
                if sim.poll() is not None or time.monotonic() > deadline:
                    err = sim.stderr.read().decode() if sim.stderr else ""
                    raise RuntimeError(f"agv-sim did not bring up {agvs} AGVs: {err[-500:]}")
                time.sleep(0.1)
            time.sleep(warm)
            _, before = listener.figures(reset=True)
            t0 = time.monotonic()
            time.sleep(seconds)
            recorded, after = listener.figures()
            delays = np.array(recorded) * 1000.0
            states = after - before
            wall = time.monotonic() - t0
        finally:
            sim.terminate()
            sim.wait(timeout=20)
            listener.stop()
    return {
        "agvs": agvs,
        "seconds": round(wall, 1),
        "states_per_second": round(states / wall, 1),
        "delay_ms_median": round(float(np.median(delays)), 2) if delays.size else None,
        "delay_ms_p99": round(float(np.percentile(delays, 99)), 2) if delays.size else None,
        "delay_ms_max": round(float(delays.max()), 2) if delays.size else None,
        "agvs_in_twin": len(snapshot[0].agvs),
        "events_rejected": rejected[0],
        "refused": listener.counts["refused"],
    }
