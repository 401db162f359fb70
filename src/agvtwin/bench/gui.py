"""``agvtwin bench gui``: how smoothly the page shows a big fleet, in a real browser.

A scenario is written for the benchmark's generated warehouse (:mod:`agvtwin.bench.sim`'s
floor, 1 m zones, as a map of 0.25 m pixels), ``agvtwin serve`` runs it live at 1x on
127.0.0.1, and Debian's Chromium (headless, software rendering, driven by Playwright) opens the
page. For ``seconds`` it measures how often the page draws (``requestAnimationFrame``), how
long each drawing of the canvas takes, how many stream frames arrive and how big they are,
and the speed the twin keeps up. The goal: 60 frames a second with 500 AGVs.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from agvtwin.bench.sim import generated_floor
from agvtwin.errors import ParameterError
from agvtwin.floor.pnm import write_pgm
from agvtwin.gui.live import live_run

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
    "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic",
]  # fmt: skip
"""How Chromium runs here: no GPU, no sandbox (root), and none of its own network traffic."""
PIXELS_PER_ZONE = 4
STATIONS_PER_AGV = 0.2
MISSIONS_PER_AGV_HOUR = 12.0

_PROBE = """
() => new Promise((done) => {
  const times = [];
  const t0 = performance.now();
  const s = window.agvtwin.state;
  const before = { drawn: s.drawn, streamed: s.frames };
  window.agvtwin.drawCost.splice(0);
  const tick = (now) => {
    times.push(now);
    if (now - t0 < SECONDS * 1000) { requestAnimationFrame(tick); return; }
    done({ times, drawn: s.drawn - before.drawn, streamed: s.frames - before.streamed,
           cost: window.agvtwin.drawCost.splice(0) });
  };
  requestAnimationFrame(tick);
})
"""


def write_scenario(folder: Path, agvs: int, size: int = 200, seed: int = 0) -> Path:
    """A scenario file (with its map) of ``agvs`` AGVs on the generated ``size x size``
    warehouse; returns its path."""
    graph = generated_floor(size)
    free = graph.free
    pixels = np.where(np.kron(free, np.ones((PIXELS_PER_ZONE, PIXELS_PER_ZONE))) > 0, 254, 0)
    write_pgm(folder / "warehouse.pgm", pixels.astype(np.uint8), "agvtwin bench gui")
    resolution = 1.0 / PIXELS_PER_ZONE
    (folder / "warehouse.yaml").write_text(yaml.safe_dump({
        "image": "warehouse.pgm", "resolution": resolution, "origin": [0.0, 0.0, 0.0],
        "negate": 0, "occupied_thresh": 0.65, "free_thresh": 0.196,
    }))  # fmt: skip
    beside = np.zeros_like(free)
    beside[:-1] |= ~free[1:]
    beside[1:] |= ~free[:-1]
    spots = np.argwhere(free & beside)
    count = max(10, int(agvs * STATIONS_PER_AGV))
    pick = np.sort(np.random.default_rng(seed).choice(len(spots), size=count, replace=False))
    names = [f"s{k}" for k in range(count)]
    stations = [
        {"name": n, "zone": [int(a), int(b)]} for n, (a, b) in zip(names, spots[pick], strict=True)
    ]
    rate = MISSIONS_PER_AGV_HOUR * agvs / (count * 5)
    per_hour = {n: {names[(k + j) % count]: round(rate, 3) for j in range(1, 6)}
                for k, n in enumerate(names)}  # fmt: skip
    scenario = {
        "name": f"bench-gui-{agvs}",
        "description": f"{agvs} AGVs on a generated {size} x {size}-zone warehouse",
        "floor": {"map": "warehouse.yaml", "zone_size": 1.0, "align": False},
        "stations": stations,
        "fleet": {"count": agvs},
        "missions": {"per_hour": per_hour, "dwell": 10},
        "seed": seed,
        "twin": {"sensor": None},
    }
    path = folder / "scenario.yaml"
    path.write_text(yaml.safe_dump(scenario, sort_keys=False))
    return path


def measure(agvs: int, seconds: float = 10.0, warm: float = 5.0) -> dict[str, Any]:
    """Serve ``agvs`` AGVs live and measure the page for ``seconds`` (after ``warm``)."""
    if not Path(CHROMIUM).exists():
        raise ParameterError(f"{CHROMIUM} is missing: install Debian's chromium package")
    import uvicorn

    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        raise ParameterError(
            "agvtwin bench gui drives the page with Playwright, which comes with the dev "
            "extra: pip install 'agvtwin[dev]' (bash scripts/setup in a checkout)"
        ) from None

    from agvtwin.gui.server import create_app

    folder = Path(tempfile.mkdtemp(prefix="agvtwin-bench-gui-"))
    try:
        source = live_run(write_scenario(folder, agvs), 1.0, duration=3600.0)
        token = "bench"
        server = uvicorn.Server(uvicorn.Config(create_app(source, token), host="127.0.0.1",
                                               port=0, log_level="warning"))  # fmt: skip
        thread = threading.Thread(target=server.run, daemon=True)
        thread.start()
        deadline = time.monotonic() + 60
        while not server.started:
            if time.monotonic() > deadline or not thread.is_alive():
                raise ParameterError("the web server did not start within 60 s")
            time.sleep(0.05)
        port = server.servers[0].sockets[0].getsockname()[1]
        source.start()
        sizes: list[int] = []
        try:
            with sync_playwright() as p:
                env: dict[str, str | float | bool] = {**os.environ, "HOME": str(folder)}
                browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, env=env)
                page = browser.new_page(viewport={"width": 1600, "height": 1000})
                page.on("websocket", lambda ws: ws.on(
                    "framereceived", lambda payload: sizes.append(len(payload))))  # fmt: skip
                page.goto(f"http://127.0.0.1:{port}/?token={token}")
                page.wait_for_function("window.agvtwin && window.agvtwin.state.cur !== null",
                                       timeout=60000)  # fmt: skip
                page.wait_for_timeout(warm * 1000)
                t_sim = source.clock()["t"]
                sizes.clear()
                out = page.evaluate(_PROBE.replace("SECONDS", str(seconds)))
                t_sim = source.clock()["t"] - t_sim
                browser.close()
        finally:
            source.stop()
            server.should_exit = True
            thread.join(timeout=10)
        gaps = np.diff(out["times"])
        cost = np.array(out["cost"] or [0.0])
        return {
            "agvs": agvs,
            "seconds": seconds,
            "fps": round(len(gaps) / (gaps.sum() / 1000), 1) if len(gaps) else 0.0,
            "frame_ms_p95": round(float(np.percentile(gaps, 95)), 1) if len(gaps) else None,
            "draw_ms_mean": round(float(cost.mean()), 2),
            "draw_ms_p95": round(float(np.percentile(cost, 95)), 2),
            "stream_hz": round(out["streamed"] / seconds, 1),
            "stream_kb_per_frame": round(float(np.mean(sizes)) / 1000, 1) if sizes else None,
            "twin_speed": round(t_sim / seconds, 2),
        }
    finally:
        shutil.rmtree(folder, ignore_errors=True)
