"""Drawing the zone grid over the map: people would rather look than read a table.

Free zones are tinted with their component's colour (one colour when the floor is connected),
zones that are not free are tinted red, a margin of one zone shows the map around the grid, and
grid lines mark the zone borders when zones are big
enough to show them. A title line gives the figures of the model.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from PIL import Image, ImageDraw, ImageFont

from agvtwin.floor.domain import PixelState
from agvtwin.floor.grid import classify
from agvtwin.floor.model import FloorModel

MAX_SIDE = 1600
MARGIN_ZONES = 1
"""Zones of map drawn around the grid, so that the walls around the floor show."""
_PALETTE = np.array(
    [
        [46, 160, 67],
        [31, 119, 180],
        [255, 127, 14],
        [148, 103, 189],
        [23, 190, 207],
        [188, 189, 34],
        [227, 119, 194],
        [140, 86, 75],
    ],
    dtype=np.float32,
)
_BLOCKED = np.array([214, 39, 40], dtype=np.float32)
_STATE_GREY = np.array([250, 25, 160], dtype=np.uint8)  # free, occupied, unknown
_TITLE_HEIGHT = 22


def render_floor(model: FloorModel, max_side: int = MAX_SIDE, plain: bool = False) -> Image.Image:
    """An RGB picture of the map with the zone grid drawn over it, at most ``max_side`` pixels
    wide or high (plus the title line); big grids get less than one pixel per zone. ``plain``
    leaves out the tints, the grid lines and the title (the GUI draws its own over it): zone
    ``(a, b)`` then begins at pixel ``((b + MARGIN_ZONES) * s, (a + MARGIN_ZONES) * s)``, with
    ``s`` the picture's width over ``cols + 2 * MARGIN_ZONES``."""
    n, m = model.graph.shape
    pad = MARGIN_ZONES
    scale = min(48.0, max_side / (max(n, m) + 2 * pad))  # output pixels per zone
    if scale >= 1:
        scale = float(int(scale))  # whole pixels per zone keep the grid lines crisp
    k = model.zones.zone_px
    # For every output pixel: the zone it shows (in the padded grid) and the nearest map pixel.
    zone_r = (np.arange(int(np.ceil((n + 2 * pad) * scale))) + 0.5) / scale
    zone_c = (np.arange(int(np.ceil((m + 2 * pad) * scale))) + 0.5) / scale
    rows = model.zones.row0 + np.floor((zone_r - pad) * k).astype(np.int64)
    cols = model.zones.col0 + np.floor((zone_c - pad) * k).astype(np.int64)
    inside = (
        (rows[:, None] >= 0)
        & (rows[:, None] < model.grid.height)
        & (cols[None, :] >= 0)
        & (cols[None, :] < model.grid.width)
    )
    levels = model.grid.levels[
        np.clip(rows, 0, model.grid.height - 1)[:, None],
        np.clip(cols, 0, model.grid.width - 1)[None, :],
    ]
    states = classify(levels, model.grid.free_min, model.grid.occupied_max)
    states[~inside] = PixelState.UNKNOWN
    base = np.repeat(_STATE_GREY[states][..., None], 3, axis=2).astype(np.float32)
    tint, alpha = _zone_tint(model)
    if plain:
        alpha = np.zeros_like(alpha)
    zr = np.minimum(zone_r.astype(np.int64), n + 2 * pad - 1)[:, None]
    zc = np.minimum(zone_c.astype(np.int64), m + 2 * pad - 1)[None, :]
    picture = base * (1 - alpha[zr, zc][..., None]) + tint[zr, zc] * alpha[zr, zc][..., None]
    step = int(scale)
    if scale >= 6 and not plain:  # grid lines on the zone borders, not in the margin
        body_r = slice(pad * step, (pad + n) * step)
        body_c = slice(pad * step, (pad + m) * step)
        for line in range(pad * step, (pad + n) * step + 1, step):
            picture[min(line, picture.shape[0] - 1), body_c] = 90
        for line in range(pad * step, (pad + m) * step + 1, step):
            picture[body_r, min(line, picture.shape[1] - 1)] = 90
    body = Image.fromarray(picture.clip(0, 255).astype(np.uint8), mode="RGB")
    return body if plain else _with_title(body, _title(model))


def _zone_tint(model: FloorModel) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """Per-zone overlay colour and opacity."""
    labels = np.pad(model.components.labels, MARGIN_ZONES, constant_values=-1)
    colours = _PALETTE[(labels - 1) % len(_PALETTE)]
    colours[labels == 0] = _BLOCKED
    alpha = np.select([labels > 0, labels == 0], [0.30, 0.22], 0.0).astype(np.float32)
    return colours, alpha


def _title(model: FloorModel) -> str:
    s = model.summary()
    name = Path(s["map"]).name if s["map"] != "<memory>" else "floor"
    comps = f"{s['components']} component" + ("s" if s["components"] != 1 else "")
    angle = f", turned {s['angle_deg']:g} deg" if s["angle_deg"] else ""
    return (
        f"{name}: {s['rows']}x{s['cols']} zones of {s['zone_size']:g} m, "
        f"{s['zones_free']} free, {s['edges']} edges, {comps}{angle}"
    )


def _with_title(body: Image.Image, text: str) -> Image.Image:
    width = max(body.width, 8 * len(text) // 1 + 12)
    out = Image.new("RGB", (width, body.height + _TITLE_HEIGHT), (255, 255, 255))
    out.paste(body, (0, _TITLE_HEIGHT))
    draw = ImageDraw.Draw(out)
    draw.text((6, 4), text, fill=(20, 20, 20), font=ImageFont.load_default(size=13))
    return out


def write_png(model: FloorModel, path: Path) -> None:
    """Draw the floor model and save it as a PNG file."""
    render_floor(model).save(path, format="PNG")
