"""``agvtwin bench vda5050``: how many VDA 5050 states the twin takes in, and how late.

What ``agvtwin serve --vda5050`` runs, without the web server: a local Mosquitto (Debian's,
on a free port), the live twin with its master control (:func:`agvtwin.gui.live.live_run`
with a broker: dispatch, planning, orders, the services), and ``agvtwin agv-sim`` with N
AGVs in a process of its own (state once a second, visualization ten times a second, as the
issue asks) that take the master's orders and drive them. For ``seconds`` it counts the
states taken in per second and measures the delay from each state's timestamp (set when the
AGV sent it) to the twin taking it in (:attr:`Vda5050Fleet.lags`). The goal: 200 AGVs with
p99 under 50 ms on this machine.
"""

from __future__ import annotations

import subprocess
import sys
import time
from typing import Any

import numpy as np

from agvtwin.adapters.vda5050.fleet import Vda5050Fleet
from agvtwin.adapters.vda5050.mosquitto import local_broker
from agvtwin.adapters.vda5050.mqtt import Broker
from agvtwin.gui.live import live_run
from agvtwin.sim.scenario import find_scenario

SCENARIO = "example-factory"
"""The floor: the built-in example (24 x 40 zones, room for a few hundred AGVs)."""


def measure(
    agvs: int, seconds: float = 20.0, warm: float = 5.0, scenario: str = SCENARIO
) -> dict[str, Any]:
    """Run the fleet over a local broker behind the live twin and measure its intake."""
    path = find_scenario(scenario)
    with local_broker() as (host, port):
        run = live_run(path, agvs=agvs, broker=Broker(host, port))
        fleet = run.app.adapter
        assert isinstance(fleet, Vda5050Fleet)
        run.start()
        sim = subprocess.Popen(
            [sys.executable, "-m", "agvtwin", "agv-sim", "--broker", f"mqtt://{host}:{port}",
             "--count", str(agvs), "--scenario", scenario],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
        )  # fmt: skip
        try:
            deadline = time.monotonic() + 120
            while len(run.twin.snapshot.agvs) < agvs:
                if sim.poll() is not None or time.monotonic() > deadline:
                    err = sim.stderr.read().decode() if sim.stderr else ""
                    raise RuntimeError(f"agv-sim did not bring up {agvs} AGVs: {err[-500:]}")
                time.sleep(0.1)
            time.sleep(warm)
            with run.lock:
                fleet.lags.clear()
                before = fleet.figures.messages.get("state", 0)
                orders_before = fleet.figures.orders_sent
            t0 = time.monotonic()
            time.sleep(seconds)
            with run.lock:
                delays = np.array(fleet.lags) * 1000.0
                states = fleet.figures.messages.get("state", 0) - before
                orders = fleet.figures.orders_sent - orders_before
                figures = fleet.summary()
                delivered = sum(m.status == "delivered" for m in fleet.missions())
            wall = time.monotonic() - t0
            error = run.error
        finally:
            sim.terminate()
            sim.wait(timeout=20)
            run.stop()
    if error is not None:
        raise RuntimeError(f"the live twin stopped: {error}")
    return {
        "agvs": agvs,
        "seconds": round(wall, 1),
        "states_per_second": round(states / wall, 1),
        "delay_ms_median": round(float(np.median(delays)), 2) if delays.size else None,
        "delay_ms_p99": round(float(np.percentile(delays, 99)), 2) if delays.size else None,
        "delay_ms_max": round(float(delays.max()), 2) if delays.size else None,
        "orders_per_second": round(orders / wall, 1),
        "delivered": delivered,
        "agvs_in_twin": len(run.twin.snapshot.agvs),
        "refused": figures["refused"],
        "contradicting": figures["contradicting"],
    }
