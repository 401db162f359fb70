"""Pictures of a twin's history: each AGV's state of charge over time.

Drawn with Pillow (no plotting library needed): one line per AGV from its state reports,
the charging service's reserve as a dashed line, time in minutes along the bottom.
"""

from __future__ import annotations

from collections.abc import Iterable

from PIL import Image, ImageDraw

from agvtwin.twin.events import Event, StateReported

COLOURS = [
    (31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
    (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207),
]  # fmt: skip
WIDTH, HEIGHT, LEFT, RIGHT, TOP, BOTTOM = 900, 420, 60, 150, 30, 45


def charge_curves(events: Iterable[Event]) -> dict[str, list[tuple[float, float]]]:
    """Each AGV's ``(t, charge_wh)`` from its state reports, in time order."""
    curves: dict[str, list[tuple[float, float]]] = {}
    for e in events:
        if isinstance(e, StateReported):
            curves.setdefault(e.agv, []).append((e.t, e.charge_wh))
    return curves


def draw_charge(
    curves: dict[str, list[tuple[float, float]]],
    battery_wh: float,
    reserve: float | None = None,
    title: str = "state of charge",
) -> Image.Image:
    """The charge of every AGV in per cent of ``battery_wh`` over time."""
    img = Image.new("RGB", (WIDTH, HEIGHT), "white")
    d = ImageDraw.Draw(img)
    t_end = max((c[-1][0] for c in curves.values() if c), default=1.0) or 1.0
    w, h = WIDTH - LEFT - RIGHT, HEIGHT - TOP - BOTTOM

    def xy(t: float, share: float) -> tuple[float, float]:
        return LEFT + w * t / t_end, TOP + h * (1 - share)

    d.rectangle((LEFT, TOP, LEFT + w, TOP + h), outline=(0, 0, 0))
    for pct in range(0, 101, 20):
        _, y = xy(0, pct / 100)
        d.line((LEFT - 4, y, LEFT + w, y), fill=(225, 225, 225))
        d.text((LEFT - 34, y - 6), f"{pct}%", fill=(0, 0, 0))
    minutes = t_end / 60
    step = max(1, round(minutes / 6))
    for m in range(0, int(minutes) + 1, step):
        x, _ = xy(m * 60, 0)
        d.line((x, TOP + h, x, TOP + h + 4), fill=(0, 0, 0))
        d.text((x - 8, TOP + h + 8), f"{m}", fill=(0, 0, 0))
    d.text((LEFT + w // 2 - 20, HEIGHT - 18), "minutes", fill=(0, 0, 0))
    d.text((LEFT, 8), title, fill=(0, 0, 0))
    if reserve is not None:
        _, y = xy(0, reserve)
        for x in range(LEFT, LEFT + w, 12):
            d.line((x, y, min(x + 6, LEFT + w), y), fill=(200, 0, 0), width=1)
        d.text((LEFT + w + 8, y - 6), f"reserve {reserve:.0%}", fill=(200, 0, 0))
    for k, (name, points) in enumerate(sorted(curves.items())):
        colour = COLOURS[k % len(COLOURS)]
        line = [xy(t, wh / battery_wh) for t, wh in points]
        if len(line) > 1:
            d.line(line, fill=colour, width=2)
        y = TOP + 14 * k + (40 if reserve is not None else 0)
        if y < TOP + h:
            d.line((LEFT + w + 8, y + 6, LEFT + w + 24, y + 6), fill=colour, width=3)
            d.text((LEFT + w + 30, y), name, fill=(0, 0, 0))
    return img
