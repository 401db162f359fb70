"""A recorded run as a video (the paper's "sample recorded video"): the map, the stations, the
closed zones and every AGV, frame by frame, as a GIF (Pillow) or an MP4 (ffmpeg).

A run is either a twin history (``simulate --db``: poses from the state reports, zones closed
by operators and by the latest map) or a trajectory CSV (``simulate --record``: poses only).
Poses between two records are interpolated.
"""

from __future__ import annotations

import csv
import math
import shutil
import subprocess
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from PIL import Image, ImageDraw, ImageFont

from agvtwin.errors import ParameterError
from agvtwin.floor.model import FloorModel
from agvtwin.floor.render import MARGIN_ZONES, render_floor
from agvtwin.twin.events import Event, MapUpdated, StateReported, Zone, ZoneBlocked, ZoneUnblocked

FORMATS = (".gif", ".mp4")


@dataclass
class Track:
    """One AGV's recorded poses (world frame), in time order."""

    t: list[float] = field(default_factory=list)
    x: list[float] = field(default_factory=list)
    y: list[float] = field(default_factory=list)
    yaw: list[float] = field(default_factory=list)

    def add(self, t: float, x: float, y: float, yaw: float) -> None:
        """One more pose."""
        self.t.append(t)
        self.x.append(x)
        self.y.append(y)
        self.yaw.append(yaw)

    def at(self, t: float) -> tuple[float, float, float] | None:
        """The pose at ``t`` (None before the first record)."""
        if not self.t or t < self.t[0]:
            return None
        x = float(np.interp(t, self.t, self.x))
        y = float(np.interp(t, self.t, self.y))
        c = float(np.interp(t, self.t, np.cos(self.yaw)))
        s = float(np.interp(t, self.t, np.sin(self.yaw)))
        return x, y, math.atan2(s, c)


@dataclass
class Run:
    """A recorded run: each AGV's track, and the closed zones from each time on."""

    tracks: dict[str, Track]
    closures: list[tuple[float, frozenset[Zone]]] = field(default_factory=list)

    @property
    def start(self) -> float:
        """The first recorded time."""
        return min((tr.t[0] for tr in self.tracks.values() if tr.t), default=0.0)

    @property
    def end(self) -> float:
        """The last recorded time."""
        return max((tr.t[-1] for tr in self.tracks.values() if tr.t), default=0.0)

    def closed_at(self, t: float) -> frozenset[Zone]:
        """The zones closed at ``t``."""
        now: frozenset[Zone] = frozenset()
        for when, zones in self.closures:
            if when > t:
                break
            now = zones
        return now


def run_from_history(events: Iterable[Event]) -> Run:
    """A run from a twin history's events."""
    tracks: dict[str, Track] = {}
    closures: list[tuple[float, frozenset[Zone]]] = []
    blocked: frozenset[Zone] = frozenset()
    closed: frozenset[Zone] = frozenset()
    for e in events:
        if isinstance(e, StateReported):
            tracks.setdefault(e.agv, Track()).add(e.t, e.x, e.y, e.yaw)
            continue
        if isinstance(e, ZoneBlocked):
            blocked = blocked | {e.zone}
        elif isinstance(e, ZoneUnblocked):
            blocked = blocked - {e.zone}
        elif isinstance(e, MapUpdated):
            closed = frozenset(e.closed)
        else:
            continue
        closures.append((e.t, blocked | closed))
    return Run(tracks, closures)


def run_from_csv(path: Path) -> Run:
    """A run from a trajectory CSV (``t,agv,x,y,yaw,...`` in the world frame).

    Raises:
        ParameterError: when the file has not those columns.
    """
    tracks: dict[str, Track] = {}
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        need = {"t", "agv", "x", "y", "yaw"}
        if reader.fieldnames is None or not need <= set(reader.fieldnames):
            raise ParameterError(
                f"{path}: a trajectory CSV needs the columns {', '.join(sorted(need))} "
                "(agvtwin simulate --record writes one)"
            )
        for row in reader:
            name = f"agv-{int(float(row['agv'])) + 1}"
            tracks.setdefault(name, Track()).add(
                float(row["t"]), float(row["x"]), float(row["y"]), float(row["yaw"])
            )
    return Run(tracks)


def frames(
    floor: FloorModel,
    run: Run,
    stations: Mapping[str, Zone],
    fps: float,
    speed: float,
    start: float | None = None,
    end: float | None = None,
    width: int = 960,
) -> Iterator[Image.Image]:
    """The video's pictures: one every ``speed / fps`` simulated seconds from ``start`` to
    ``end`` (default: the whole run), at most ``width`` pixels wide."""
    base = render_floor(floor, max_side=width, plain=True)
    cols = floor.graph.shape[1]
    k = base.width / (cols + 2 * MARGIN_ZONES)  # pixels per zone
    geometry = floor.graph.geometry
    t0 = run.start if start is None else start
    t1 = run.end if end is None else end
    step = speed / fps
    font = ImageFont.load_default(size=max(10, int(k * 0.6)))
    names = sorted(run.tracks)
    colours = [_hue(i) for i in range(len(names))]
    n = max(1, math.floor((t1 - t0) / step) + 1)
    for f in range(n):
        t = t0 + f * step
        img = base.copy()
        draw = ImageDraw.Draw(img, "RGBA")
        for a, b in run.closed_at(t):
            draw.rectangle(_box(a, b, k), fill=(214, 39, 40, 140))
        for a, b in stations.values():
            draw.rectangle(_box(a, b, k), outline=(31, 119, 180, 255), width=max(1, int(k / 10)))
        r = 0.42 * k
        for name, colour in zip(names, colours, strict=True):
            pose = run.tracks[name].at(t)
            if pose is None:
                continue
            lx, ly = geometry.corner.invert(pose[0], pose[1])
            px = (float(lx) / geometry.zone_size + MARGIN_ZONES) * k
            py = (-float(ly) / geometry.zone_size + MARGIN_ZONES) * k
            heading = pose[2] - geometry.corner.yaw
            draw.ellipse((px - r, py - r, px + r, py + r), fill=colour)
            draw.line((px, py, px + r * math.cos(heading), py - r * math.sin(heading)),
                      fill=(255, 255, 255, 255), width=max(1, int(r / 4)))  # fmt: skip
        draw.rectangle((0, 0, int(8 * k), int(1.1 * k)), fill=(255, 255, 255, 200))
        draw.text((4, 2), f"t = {t:7.1f} s", fill=(20, 20, 20, 255), font=font)
        yield img


def _box(a: int, b: int, k: float) -> tuple[float, float, float, float]:
    return ((b + MARGIN_ZONES) * k, (a + MARGIN_ZONES) * k,
            (b + 1 + MARGIN_ZONES) * k - 1, (a + 1 + MARGIN_ZONES) * k - 1)  # fmt: skip


def _hue(i: int) -> tuple[int, int, int, int]:
    h = (i * 0.618034) % 1.0
    rgb: NDArray[np.float64] = np.clip(np.abs((h * 6 + np.array([0, 4, 2])) % 6 - 3) - 1, 0, 1)
    r, g, b = (0.25 + 0.6 * rgb) * 255
    return int(r), int(g), int(b), 255


def write_video(
    pictures: Iterable[Image.Image],
    path: Path,
    fps: float,
    progress: Callable[[int], None] | None = None,
) -> int:
    """Write the pictures as a GIF or an MP4 (by ``path``'s suffix); returns the frame count.

    Raises:
        ParameterError: for another suffix, or an MP4 without ffmpeg.
    """
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        raise ParameterError(f"{path}: write a {' or '.join(FORMATS)} file")
    if suffix == ".gif":
        kept: list[Image.Image] = []
        for k, img in enumerate(pictures):
            kept.append(img.convert("P", palette=Image.Palette.ADAPTIVE, colors=128))
            if progress is not None:
                progress(k + 1)
        if not kept:
            raise ParameterError("the run has no frames in that time")
        kept[0].save(path, save_all=True, append_images=kept[1:], duration=round(1000 / fps),
                     loop=0, optimize=False)  # fmt: skip
        return len(kept)
    ffmpeg = shutil.which("ffmpeg")
    if ffmpeg is None:
        raise ParameterError("an MP4 needs ffmpeg (Debian: apt-get install ffmpeg), or write .gif")
    count = 0
    proc: subprocess.Popen[bytes] | None = None
    try:
        for img in pictures:
            if proc is None:
                w, h = img.width // 2 * 2, img.height // 2 * 2  # H.264 wants even sizes
                proc = subprocess.Popen(
                    [ffmpeg, "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24",
                     "-s", f"{w}x{h}", "-r", f"{fps:g}", "-i", "-", "-c:v", "libx264",
                     "-pix_fmt", "yuv420p", str(path)],
                    stdin=subprocess.PIPE,
                )  # fmt: skip
            assert proc.stdin is not None
            proc.stdin.write(img.convert("RGB").crop((0, 0, w, h)).tobytes())
            count += 1
            if progress is not None:
                progress(count)
    finally:
        if proc is not None and proc.stdin is not None:
            proc.stdin.close()
            if proc.wait() != 0:
                raise ParameterError(f"ffmpeg could not write {path}")
    if count == 0:
        raise ParameterError("the run has no frames in that time")
    return count
