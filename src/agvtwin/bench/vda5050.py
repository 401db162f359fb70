"""``agvtwin bench vda5050``: how many VDA 5050 states the twin takes in, and how late.

What ``agvtwin serve --vda5050`` runs, without the web server: a local Mosquitto (Debian's,
on a free port), the live twin with its master control (:func:`agvtwin.gui.live.live_run`
with a broker: dispatch, planning, orders, the services), and ``agvtwin agv-sim`` with N
AGVs in a process of its own (state once a second, visualization ten times a second, as the
issue asks) that take the master's orders and drive them. For ``seconds`` it counts the
states taken in per second and measures the delay from each state's timestamp (set when the
AGV sent it) to the twin taking it in (:attr:`Vda5050Fleet.lags`), the states lost on the
way (gaps in each vehicle's ``headerId``) and the master's memory every
:data:`SAMPLE_EVERY` seconds. Goals: 200 AGVs with p99 under 50 ms; 1,000 AGVs (on a generated
warehouse, over several ``agv-sim`` processes) under 100 ms for 30 minutes, nothing lost,
memory flat.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from agvtwin.adapters.vda5050.fleet import Vda5050Fleet
from agvtwin.adapters.vda5050.mosquitto import local_broker
from agvtwin.adapters.vda5050.mqtt import Broker
from agvtwin.bench.sim import block_stations, generated_floor
from agvtwin.floor.pnm import write_pgm
from agvtwin.gui.live import live_run
from agvtwin.sim.scenario import find_scenario

SCENARIO = "example-factory"
"""The floor: the built-in example (24 x 40 zones, room for a few hundred AGVs)."""


SOAK_ZONES_PER_AGV = 5
"""Free zones per AGV on the generated soak floor (the example factory's 765 zones hold a few
hundred AGVs at most)."""
AGVS_PER_STATION = 10
MISSIONS_PER_AGV_HOUR = 12.0
AGVS_PER_PROCESS = 250
"""AGVs per ``agv-sim`` process by default (one Python process per 250 AGVs keeps each
vehicle's 1 Hz state and 10 Hz visualization on time)."""
SAMPLE_EVERY = 10.0
"""Seconds between two readings of the master's memory and intake during a run."""


def soak_scenario(agvs: int, folder: Path, seed: int = 0) -> Path:
    """A scenario for ``agvs`` AGVs on a generated warehouse large enough for them (about
    :data:`SOAK_ZONES_PER_AGV` free zones each: storage blocks of 2 x 8 zones between aisles
    two zones wide, 1 m zones), with a station beside the blocks per
    :data:`AGVS_PER_STATION` AGVs and missions between all stations (each AGV
    :data:`MISSIONS_PER_AGV_HOUR` an hour): the map (ROS YAML and PGM) and the scenario file
    are written into ``folder``; returns the scenario's path."""
    side = 20
    while _free_zones(side) < SOAK_ZONES_PER_AGV * agvs:
        side += 10
    graph = generated_floor(side)
    px = 4  # pixels per zone
    image = np.where(np.kron(graph.free, np.ones((px, px), dtype=bool)), 254, 0).astype(np.uint8)
    write_pgm(folder / "soak.pgm", image)
    (folder / "soak.yaml").write_text(
        f"image: soak.pgm\nresolution: {1.0 / px}\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n"
    )
    stations = block_stations(graph, max(10, agvs // AGVS_PER_STATION), seed)
    names = sorted(stations)
    rate = MISSIONS_PER_AGV_HOUR * agvs / (len(names) * (len(names) - 1))
    spec = {
        "name": f"soak-{agvs}",
        "description": f"A generated {side} x {side} m warehouse for {agvs} AGVs (agvtwin bench "
        "vda5050).",
        "floor": {"map": "soak.yaml", "zone_size": 1.0},
        "stations": [{"name": n, "kind": "workstation", "zone": list(stations[n])} for n in names],
        "fleet": {"count": agvs, "heading": "E"},
        "missions": {"dwell": 10, "per_hour": {a: {b: rate for b in names if b != a}
                                               for a in names}},
        "seed": seed,
        "duration": 86400,
    }  # fmt: skip
    path = folder / "soak.scenario.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


def _free_zones(side: int) -> int:
    return int(generated_floor(side).free.sum())


def _rss_mib() -> float:
    """This process's resident memory now, MiB (Linux)."""
    try:
        pages = int(Path("/proc/self/statm").read_text().split()[1])
    except (OSError, IndexError, ValueError):
        return float("nan")
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def _agv_sims(
    scenario: Path, agvs: int, processes: int, host: str, port: int
) -> list[subprocess.Popen[bytes]]:
    """``agvtwin agv-sim`` processes that together run the scenario's ``agvs`` AGVs."""
    serials = [f"agv-{k + 1}" for k in range(agvs)]
    out = []
    for group in np.array_split(np.array(serials), processes):
        out.append(subprocess.Popen(
            [sys.executable, "-m", "agvtwin", "agv-sim", "--broker", f"mqtt://{host}:{port}",
             "--count", str(agvs), "--scenario", str(scenario), "--serials", ",".join(group)],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
        ))  # fmt: skip
    return out


def measure(
    agvs: int,
    seconds: float = 20.0,
    warm: float = 5.0,
    scenario: str | None = None,
    processes: int | None = None,
    progress: Callable[[float, dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Run the fleet over a local broker behind the live twin and measure its intake.

    Args:
        agvs: the fleet's size.
        seconds: how long to measure (after the fleet is up and ``warm`` seconds more).
        warm: seconds to let the fleet settle first.
        scenario: the floor (a scenario name or file); default: the example factory for up
            to 200 AGVs, a generated warehouse large enough for more (:func:`soak_scenario`).
        processes: ``agv-sim`` processes the AGVs are spread over (default: one per
            :data:`AGVS_PER_PROCESS`).
        progress: called every :data:`SAMPLE_EVERY` seconds with the seconds measured and the
            figures so far.
    """
    count = processes if processes is not None else max(1, -(-agvs // AGVS_PER_PROCESS))
    with tempfile.TemporaryDirectory(prefix="agvtwin-bench-") as folder:
        if scenario is not None:
            path = find_scenario(scenario)
        elif agvs <= 200:
            path = find_scenario(SCENARIO)
        else:
            path = soak_scenario(agvs, Path(folder))
        return _measure(path, agvs, seconds, warm, count, progress)


def _measure(
    path: Path,
    agvs: int,
    seconds: float,
    warm: float,
    processes: int,
    progress: Callable[[float, dict[str, Any]], None] | None,
) -> dict[str, Any]:
    with local_broker() as (host, port):
        run = live_run(path, agvs=agvs, broker=Broker(host, port))
        fleet = run.app.adapter
        assert isinstance(fleet, Vda5050Fleet)
        run.start()
        sims = _agv_sims(path, agvs, processes, host, port)
        samples: list[dict[str, Any]] = []
        try:
            deadline = time.monotonic() + 120 + agvs * 0.2
            while len(run.twin.snapshot.agvs) < agvs:
                down = [p for p in sims if p.poll() is not None]
                if down or time.monotonic() > deadline:
                    err = b"".join(p.stderr.read() for p in down if p.stderr).decode()
                    raise RuntimeError(f"agv-sim did not bring up {agvs} AGVs: {err[-500:]}")
                time.sleep(0.1)
            time.sleep(warm)
            with run.lock:
                fleet.lags.clear()
                before = fleet.figures.messages.get("state", 0)
                orders_before = fleet.figures.orders_sent
                skipped_before = fleet.figures.skipped
            t0 = time.monotonic()
            delays: list[NDArray[np.float64]] = []
            while (elapsed := time.monotonic() - t0) < seconds:
                time.sleep(min(SAMPLE_EVERY, seconds - elapsed))
                with run.lock:
                    delays.append(np.array(fleet.lags) * 1000.0)
                    fleet.lags.clear()
                    now = round(time.monotonic() - t0, 1)
                    sample = {"seconds": now, "rss_mib": round(_rss_mib(), 1),
                              "states": fleet.figures.messages.get("state", 0) - before,
                              "delay_ms_p99": _p99(delays[-1])}  # fmt: skip
                samples.append(sample)
                if progress is not None:
                    progress(now, sample)
            with run.lock:
                states = fleet.figures.messages.get("state", 0) - before
                orders = fleet.figures.orders_sent - orders_before
                skipped = fleet.figures.skipped - skipped_before
                figures = fleet.summary()
                delivered = sum(m.status == "delivered" for m in fleet.missions())
                dropped = fleet.master.control.dropped
            wall = time.monotonic() - t0
            error = run.error
            down = [p for p in sims if p.poll() is not None]
        finally:
            _stop(sims)
            run.stop()
    if error is not None:
        raise RuntimeError(f"the live twin stopped: {error}")
    if down:
        raise RuntimeError(f"{len(down)} of {processes} agv-sim processes stopped during the run")
    every = np.concatenate(delays) if delays else np.empty(0)
    rss = [s["rss_mib"] for s in samples]
    return {
        "agvs": agvs,
        "processes": processes,
        "floor": path.stem,
        "seconds": round(wall, 1),
        "states_per_second": round(states / wall, 1),
        "states": states,
        "states_lost": skipped,
        "delay_ms_median": round(float(np.median(every)), 2) if every.size else None,
        "delay_ms_p99": _p99(every),
        "delay_ms_max": round(float(every.max()), 2) if every.size else None,
        "orders_per_second": round(orders / wall, 1),
        "delivered": delivered,
        "agvs_in_twin": len(run.twin.snapshot.agvs),
        "refused": figures["refused"],
        "contradicting": figures["contradicting"],
        "plans_dropped": dropped,
        "rss_mib_first": rss[0] if rss else None,
        "rss_mib_last": rss[-1] if rss else None,
        "rss_mib_max": max(rss) if rss else None,
        "samples": samples,
    }


def _stop(processes: list[subprocess.Popen[bytes]], grace: float = 20.0) -> None:
    """Stop the ``agv-sim`` processes: SIGTERM, and SIGKILL for those still there after
    ``grace`` seconds (a thousand vehicles saying OFFLINE can take a while)."""
    for p in processes:
        p.terminate()
    until = time.monotonic() + grace
    for p in processes:
        try:
            p.wait(timeout=max(0.1, until - time.monotonic()))
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def _p99(delays: NDArray[np.float64]) -> float | None:
    return round(float(np.percentile(delays, 99)), 2) if delays.size else None
