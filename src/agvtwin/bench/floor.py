"""``agvtwin bench floor``: how fast a map becomes zones and a graph, against a raw read.

Building the floor model is memory-bound: every pixel is read once. The yardstick is therefore
the time ``numpy.fromfile`` takes to read the same file's bytes in the same run; the goal is a
total (read, zone, components, graph) within 3x of it on a large map.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from functools import partial
from pathlib import Path
from typing import TypeVar

import numpy as np
import yaml
from numpy.typing import NDArray

from agvtwin.floor.components import components
from agvtwin.floor.graph import build_graph
from agvtwin.floor.pnm import write_pgm
from agvtwin.floor.readers import read_map
from agvtwin.floor.zoning import zone_grid

T = TypeVar("T")
GOAL_RATIO = 3.0


@dataclass(frozen=True)
class FloorBenchResult:
    """Best-of-N times in milliseconds for one map."""

    name: str
    pixels: str
    zone_size: float
    zones: int
    zones_free: int
    edges: int
    raw_read_ms: float
    read_ms: float
    zone_ms: float
    components_ms: float
    graph_ms: float
    total_ms: float
    total_median_ms: float
    ratio: float


def synthetic_warehouse(size: int, seed: int = 0) -> NDArray[np.uint8]:
    """A large map image like a scanned warehouse: unknown margin, walls, racks, pillars."""
    rng = np.random.default_rng(seed)
    image = np.full((size, size), 205, dtype=np.uint8)
    m = size // 40
    image[m : size - m, m : size - m] = 0
    image[m + 8 : size - m - 8, m + 8 : size - m - 8] = 254
    rack, aisle = 24, 56  # 1.2 m racks, 2.8 m aisles at 0.05 m/px
    for top in range(m + 200, size - m - 200, rack + aisle):
        for left in range(m + 200, size - m - 400, 900):
            image[top : top + rack, left : left + 800] = 0
    pillars = rng.integers(m + 20, size - m - 20, size=(size // 40, 2))
    for r, c in pillars:
        image[r : r + 10, c : c + 10] = 0
    return image


def _timed(fn: Callable[[], T]) -> tuple[T, float]:
    t0 = time.perf_counter()
    value = fn()
    return value, (time.perf_counter() - t0) * 1000.0


def bench_map(
    name: str, map_path: Path, image_path: Path, zone_size: float, repeat: int
) -> FloorBenchResult:
    """Time reading, zoning, labelling and graph building of one map, ``repeat`` times."""
    raw_times, steps, totals = [], [], []
    # One untimed run warms the page cache and loads the compiled numba kernel.
    zone = zone_grid(read_map(map_path), zone_size)
    build_graph(zone.free, zone.geometry)
    del zone
    for _ in range(repeat):
        # Each side starts with nothing of the other alive, so both allocate alike.
        raw_bytes, raw = _timed(partial(np.fromfile, image_path, dtype=np.uint8))
        del raw_bytes
        grid, t_read = _timed(partial(read_map, map_path))
        zones, t_zone = _timed(partial(zone_grid, grid, zone_size))
        _, t_comp = _timed(partial(components, zones.free))
        graph, t_graph = _timed(partial(build_graph, zones.free, zones.geometry))
        raw_times.append(raw)
        steps.append((t_read, t_zone, t_comp, t_graph))
        totals.append(t_read + t_zone + t_comp + t_graph)
        summary = (
            grid.width,
            grid.height,
            zones.zone_size,
            graph.n_zones,
            graph.n_free,
            graph.n_edges,
        )
        del grid, zones, graph
    best = [min(s[i] for s in steps) for i in range(4)]
    return FloorBenchResult(
        name=name,
        pixels=f"{summary[0]}x{summary[1]}",
        zone_size=summary[2],
        zones=summary[3],
        zones_free=summary[4],
        edges=summary[5],
        raw_read_ms=min(raw_times),
        read_ms=best[0],
        zone_ms=best[1],
        components_ms=best[2],
        graph_ms=best[3],
        total_ms=min(totals),
        total_median_ms=statistics.median(totals),
        ratio=min(totals) / min(raw_times),
    )


def write_synthetic_map(folder: Path, size: int) -> tuple[Path, Path]:
    """A :func:`synthetic_warehouse` of ``size`` pixels a side as a ROS map in ``folder``
    (0.05 m a pixel); returns the YAML's and the image's paths."""
    image = folder / "synthetic.pgm"
    write_pgm(image, synthetic_warehouse(size))
    spec = folder / "synthetic.yaml"
    spec.write_text(
        "image: synthetic.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n"
        "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    return spec, image


def run_floor_bench(
    aws_map: Path | None, size: int, repeat: int, workdir: Path | None = None
) -> list[FloorBenchResult]:
    """The benchmark: the AWS warehouse map (when found) and a generated large map."""
    results = []
    if aws_map is not None:
        image = aws_map.parent / yaml.safe_load(aws_map.read_text())["image"]
        results.append(bench_map("aws_small_warehouse/002", aws_map, image, 1.0, repeat))
    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        yaml_path, big = write_synthetic_map(Path(tmp), size)
        results.append(bench_map(f"synthetic {size}x{size}", yaml_path, big, 0.5, repeat))
    return results


def as_rows(results: list[FloorBenchResult]) -> list[dict[str, object]]:
    """The results as plain dictionaries, for JSON and CSV."""
    return [asdict(r) for r in results]
