"""The built-in example factory floor, drawn as an AGV would export it (ROS map_server PGM).

A 40 m x 24 m hall at 0.05 m per pixel: a production area with six workstations and four
pillars, a service block with a wide door and a one-zone-wide corridor through it, a warehouse of
storage racks with 2 m aisles, two loading docks, and three dead-end alcoves with a charging
station at the end of each. Walls and machines sit on the 1 m lattice so that 1 m zones give clean
aisles; the outside of the building is unknown, as in a real scan.

The package ships the drawing as ``agvtwin/data/example_factory`` (``map.yaml``, ``map.pgm`` and
``stations.yaml``); ``python -m agvtwin.floor.example DIR`` draws it again, and a test checks that
the shipped files are what this module draws.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import yaml
from numpy.typing import NDArray

from agvtwin.floor.pnm import write_pgm

RESOLUTION = 0.05
WIDTH_M, HEIGHT_M = 40, 24
MARGIN_M = 1  # unknown space and the outer wall around the hall
FREE, UNKNOWN, OCCUPIED = 254, 205, 0

# Obstacles in hall metres: (x0, y0, x1, y1), x to the right and y down from the hall's top-left.
# Each is drawn 0.1 m inside its lattice rectangle, as real machines do not touch zone borders.
SERVICE_BLOCK = [(25, 0, 28, 10), (25, 14, 28, 19), (25, 20, 28, 24)]  # door y 10-14, corridor y 19
WORKSTATIONS = [
    (3, 3, 6, 5),
    (10, 3, 13, 5),
    (17, 3, 20, 5),
    (3, 10, 6, 12),
    (10, 10, 13, 12),
    (17, 10, 20, 12),
]
PILLARS = [(7, 7, 8, 8), (15, 7, 16, 8), (7, 15, 8, 16), (15, 15, 16, 16)]
CABINETS = [(0, 21, 2, 24), (3, 21, 5, 24), (6, 21, 8, 24), (9, 21, 12, 24)]  # alcoves at x 2, 5, 8
RACKS = [(30, y, 38, y + 1) for y in (2, 5, 8, 15, 18, 21)]


@dataclass(frozen=True)
class Station:
    """A named place on the example floor, in world metres (zone centres at 1 m zones)."""

    name: str
    kind: str
    x: float
    y: float


def _centre(col: int, row: int) -> tuple[float, float]:
    """World coordinates of the centre of hall cell (col, row); world y points up."""
    return (col + 0.5, HEIGHT_M - row - 0.5)


def stations() -> list[Station]:
    """Workstations (in front of each machine), chargers, docks and storage places."""
    out = []
    for i, (x0, _y0, _x1, y1) in enumerate(WORKSTATIONS, start=1):
        out.append(Station(f"ws-{i}", "workstation", *_centre(x0 + 1, y1)))
    for i, col in enumerate((2, 5, 8), start=1):
        out.append(Station(f"charger-{i}", "charger", *_centre(col, HEIGHT_M - 1)))
    for i, row in enumerate((11, 12), start=1):
        out.append(Station(f"dock-{i}", "dock", *_centre(WIDTH_M - 1, row)))
    for i, (_x0, y0, _x1, _y1) in enumerate(RACKS, start=1):
        for j, col in enumerate((32, 35), start=1):
            out.append(Station(f"rack-{i}{'ab'[j - 1]}", "storage", *_centre(col, y0 + 1)))
    return out


def draw() -> NDArray[np.uint8]:
    """The map image: grey levels as map_saver writes them (254 free, 0 occupied, 205 unknown)."""
    px = round(1 / RESOLUTION)
    margin = MARGIN_M * px
    h, w = (HEIGHT_M + 2 * MARGIN_M) * px, (WIDTH_M + 2 * MARGIN_M) * px
    image = np.full((h, w), UNKNOWN, dtype=np.uint8)
    wall = 6  # 0.3 m outer wall just outside the hall
    image[margin - wall : h - margin + wall, margin - wall : w - margin + wall] = OCCUPIED
    image[margin : h - margin, margin : w - margin] = FREE
    inset = 2  # 0.1 m
    for x0, y0, x1, y1 in SERVICE_BLOCK + WORKSTATIONS + PILLARS + CABINETS + RACKS:
        r0, r1 = margin + y0 * px + inset, margin + y1 * px - inset
        c0, c1 = margin + x0 * px + inset, margin + x1 * px - inset
        image[r0:r1, c0:c1] = OCCUPIED
    # A real scan is noisy outside the walls: a few specks of "occupied" in the unknown margin.
    rng = np.random.default_rng(5050)
    specks = rng.random((h, w)) < 0.002
    outside = np.ones((h, w), dtype=bool)
    outside[
        margin - wall - 2 : h - margin + wall + 2, margin - wall - 2 : w - margin + wall + 2
    ] = False
    image[specks & outside] = OCCUPIED
    return image


def map_yaml() -> dict[str, object]:
    """The map_server YAML of the example: the hall's lower-left corner is the world origin."""
    return {
        "image": "map.pgm",
        "resolution": RESOLUTION,
        "origin": [-1.0 * MARGIN_M, -1.0 * MARGIN_M, 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
        "mode": "trinary",
    }


def write_example(directory: Path) -> Path:
    """Write ``map.yaml``, ``map.pgm`` and ``stations.yaml`` into a directory; return the YAML."""
    directory.mkdir(parents=True, exist_ok=True)
    write_pgm(directory / "map.pgm", draw(), comment="agvtwin example factory, 0.050 m/pix")
    (directory / "map.yaml").write_text(yaml.safe_dump(map_yaml(), sort_keys=False))
    listing = [{"name": s.name, "kind": s.kind, "x": s.x, "y": s.y} for s in stations()]
    (directory / "stations.yaml").write_text(yaml.safe_dump({"stations": listing}, sort_keys=False))
    return directory / "map.yaml"


def example_map_path() -> Path:
    """Path of the shipped example map YAML."""
    return Path(str(resources.files("agvtwin") / "data" / "example_factory" / "map.yaml"))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: python -m agvtwin.floor.example DIRECTORY")
    print(write_example(Path(sys.argv[1])))
