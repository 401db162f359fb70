"""MovingAI grid maps (``.map``), the format of the MAPF benchmark and of most MAPF tools.

A map is ``type octile``, ``height H``, ``width W``, ``map`` and H rows of W characters; ``.`` and
``G`` are free (LoRR maps also use ``E`` and ``S``), ``@``, ``O``, ``T`` and ``W`` are blocked.
One cell is one zone, so the zone ``(a, b)`` of a MovingAI floor is the map's row ``a`` (y) and
column ``b`` (x).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from agvtwin.errors import MapError
from agvtwin.floor.domain import Pose
from agvtwin.floor.grid import OccupancyGrid, grid_from_free

FREE_CHARS = b".GSE"
BLOCKED_CHARS = b"@OTW"


def read_movingai_map(path: Path, cell_size: float = 1.0, origin: Pose = Pose()) -> OccupancyGrid:
    """Read a MovingAI ``.map`` file; each cell becomes a pixel of ``cell_size`` metres.

    Raises:
        MapError: if the file is missing or its header or rows are malformed.
    """
    path = Path(path)
    if not path.is_file():
        raise MapError(f"{path}: no such file")
    try:
        lines = path.read_text(encoding="ascii").splitlines()
    except UnicodeDecodeError:
        raise MapError(f"{path}: not a MovingAI map (it is not ASCII text)") from None
    header: dict[str, str] = {}
    body_start = None
    for i, line in enumerate(lines[:5]):
        words = line.split()
        if words == ["map"]:
            body_start = i + 1
            break
        if len(words) == 2:
            header[words[0]] = words[1]
    if body_start is None or "height" not in header or "width" not in header:
        raise MapError(
            f"{path}: not a MovingAI map (expected 'type', 'height H', 'width W' and 'map' lines)"
        )
    try:
        height, width = int(header["height"]), int(header["width"])
    except ValueError:
        raise MapError(f"{path}: height and width must be whole numbers") from None
    rows = [line.rstrip("\r\n") for line in lines[body_start : body_start + height]]
    if len(rows) < height:
        raise MapError(f"{path}: truncated: height is {height} but only {len(rows)} rows follow")
    if height <= 0 or width <= 0:
        raise MapError(f"{path}: height and width must be positive")
    short = [i for i, row in enumerate(rows) if len(row) < width]
    if short:
        raise MapError(f"{path}: row {short[0]} has {len(rows[short[0]])} cells, width is {width}")
    chars = np.frombuffer("".join(row[:width] for row in rows).encode("ascii"), dtype=np.uint8)
    known = np.isin(chars, np.frombuffer(FREE_CHARS + BLOCKED_CHARS, dtype=np.uint8))
    if not known.all():
        bad = int(np.flatnonzero(~known)[0])
        raise MapError(
            f"{path}: unknown cell {chr(chars[bad])!r} at row {bad // width}, column "
            f"{bad % width} (free: . G S E; blocked: @ O T W)"
        )
    free = np.isin(chars, np.frombuffer(FREE_CHARS, dtype=np.uint8)).reshape(height, width)
    return grid_from_free(
        free, resolution=cell_size, origin=origin, source=str(path), cells_are_zones=True
    )


def format_movingai_map(free: NDArray[np.bool_]) -> str:
    """The text of a ``.map`` file for a boolean grid (True = free)."""
    rows = np.where(free, ord("."), ord("@")).astype(np.uint8)
    body = "\n".join(bytes(row).decode("ascii") for row in rows)
    return f"type octile\nheight {free.shape[0]}\nwidth {free.shape[1]}\nmap\n{body}\n"
