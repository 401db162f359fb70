"""A study's report: ``report.md`` with its tables and PNG plots (matplotlib) beside it.

Rows are grouped into *variants* (scenario, planner and parameter values) and, within a
variant, by fleet size; each figure is the mean over the seeds. The plots: throughput and
mean mission time against fleet size, the share of runs with a deadlock, the fleet's state
of charge over time at the largest fleet, and the heat map of zone congestion of the busiest
variant; the table answers which fleet size meets the target throughput.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from agvtwin.study.spec import PARAMETERS, Study

matplotlib.use("Agg")  # files only, no display


@dataclass(frozen=True)
class Point:
    """One variant at one fleet size, over its seeds."""

    agvs: int
    runs: int
    throughput: float
    throughput_min: float
    throughput_max: float
    mission_seconds: float | None
    deadlock_share: float
    min_soc: float


def variant_of(row: dict[str, Any]) -> str:
    """The variant a row belongs to: scenario, planner and the parameters varied."""
    label = [row["scenario"], row["planner"]]
    label += [f"{name}={row[name]:g}" for name in PARAMETERS if row.get(name) is not None]
    return ", ".join(label)


def summarise(rows: list[dict[str, Any]]) -> dict[str, list[Point]]:
    """Each variant's points by fleet size (finished runs only)."""
    groups: dict[str, dict[int, list[dict[str, Any]]]] = defaultdict(lambda: defaultdict(list))
    for row in rows:
        if row.get("error") is None:
            groups[variant_of(row)][int(row["agvs"])].append(row)
    out: dict[str, list[Point]] = {}
    for variant, by_size in groups.items():
        points = []
        for agvs in sorted(by_size):
            rs = by_size[agvs]
            tp = np.array([r["throughput_per_hour"] for r in rs], dtype=np.float64)
            times = [r["mean_mission_seconds"] for r in rs if r["mean_mission_seconds"] is not None]
            points.append(Point(
                agvs, len(rs), float(tp.mean()), float(tp.min()), float(tp.max()),
                float(np.mean(times)) if times else None,
                float(np.mean([bool(r["deadlocked"]) for r in rs])),
                float(min(r["min_soc"] for r in rs)),
            ))  # fmt: skip
        out[variant] = points
    return out


def fleet_for(points: list[Point], target: float) -> int | None:
    """The smallest fleet whose mean throughput meets ``target`` (None: none measured does)."""
    return next((p.agvs for p in points if p.throughput >= target), None)


def write_report(
    study: Study, rows: list[dict[str, Any]], folder: Path, machine: str, wall_seconds: float
) -> Path:
    """Write ``report.md`` and its plots into ``folder``; returns the report's path."""
    folder.mkdir(parents=True, exist_ok=True)
    points = summarise(rows)
    failed = [r for r in rows if r.get("error") is not None]
    plots: list[Path | None] = []
    if points:
        plots += [
            _lines(points, folder / "throughput.png", "throughput", "missions per hour",
                   study.target_throughput),
            _lines(points, folder / "mission-time.png", "mission_seconds",
                   "mean mission time (s)"),
            _lines(points, folder / "deadlocks.png", "deadlock_share",
                   "share of runs that ended deadlocked"),
        ]  # fmt: skip
        plots.append(_soc(rows, folder / "state-of-charge.png"))
        plots.append(_heatmap(rows, points, folder / "congestion.png"))
    lines = [f"# Study: {study.name}", ""]
    if study.description:
        lines += [study.description.strip(), ""]
    ok = len(rows) - len(failed)
    busy = sum(float(r.get("wall_seconds") or 0.0) for r in rows)
    lines += [
        f"{ok} runs finished, {len(failed)} failed. The runs took {busy:.0f} s together (one "
        f"worker each); this session ran {wall_seconds:.0f} s on {machine}.", "",
    ]  # fmt: skip
    lines += ["| variant | AGVs | runs | missions/h (min to max) | mean mission s | "
              "deadlock share | lowest SoC |", "|---|---|---|---|---|---|---|"]  # fmt: skip
    for variant, ps in points.items():
        for p in ps:
            mission = f"{p.mission_seconds:.0f}" if p.mission_seconds is not None else "-"
            lines.append(
                f"| {variant} | {p.agvs} | {p.runs} | {p.throughput:.1f} ({p.throughput_min:.0f}"
                f" to {p.throughput_max:.0f}) | {mission} | {p.deadlock_share:.0%} | "
                f"{p.min_soc:.0%} |"
            )
    if study.target_throughput is not None and points:
        target = study.target_throughput
        lines += ["", f"**Fleet size for {target:g} missions per hour** (the smallest measured "
                  "whose mean meets it):", "", "| variant | AGVs |", "|---|---|"]  # fmt: skip
        for variant, ps in points.items():
            size = fleet_for(ps, target)
            best = max(p.throughput for p in ps)
            answer = str(size) if size is not None else f"none measured (best {best:.0f}/h)"
            lines.append(f"| {variant} | {answer} |")
    if failed:
        lines += ["", "**Failed runs:**", ""]
        lines += [f"- `{r['key']}`: {r['error']}" for r in failed]
    lines += [""] + [f"![{p.stem}]({p.name})" for p in plots if p is not None]
    path = folder / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def _lines(
    points: dict[str, list[Point]], path: Path, field: str, label: str,
    target: float | None = None,
) -> Path:  # fmt: skip
    fig, ax = plt.subplots(figsize=(7, 4.2), dpi=110)
    for variant, ps in points.items():
        xs = [p.agvs for p in ps if getattr(p, field) is not None]
        ys = [getattr(p, field) for p in ps if getattr(p, field) is not None]
        line = ax.plot(xs, ys, marker="o", label=variant)[0]
        if field == "throughput":
            lo = [p.throughput_min for p in ps]
            hi = [p.throughput_max for p in ps]
            ax.fill_between([p.agvs for p in ps], lo, hi, color=line.get_color(), alpha=0.15)
    if target is not None:
        ax.axhline(target, color="grey", linestyle="--", linewidth=1, label=f"target {target:g}/h")
    if field == "deadlock_share":
        ax.set_ylim(-0.05, 1.05)
    return _save(fig, ax, path, "AGVs", label)


def _soc(rows: list[dict[str, Any]], path: Path) -> Path | None:
    """The fleet's mean state of charge over time, for each variant's largest fleet."""
    finished = [r for r in rows if r.get("error") is None and r.get("soc")]
    if not finished:
        return None
    largest: dict[str, int] = {}
    for r in finished:
        largest[variant_of(r)] = max(largest.get(variant_of(r), 0), int(r["agvs"]))
    fig, ax = plt.subplots(figsize=(7, 4.2), dpi=110)
    for variant, agvs in largest.items():
        t, mean = mean_soc([r for r in finished
                            if variant_of(r) == variant and int(r["agvs"]) == agvs])  # fmt: skip
        ax.plot(t / 60.0, mean * 100.0, label=f"{variant}, {agvs} AGVs")
    return _save(fig, ax, path, "minutes", "mean state of charge (%)")


def _save(fig: Figure, ax: Axes, path: Path, x: str, y: str) -> Path:
    """A line plot's axes, grid and legend; written to ``path`` and closed."""
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def mean_soc(rows: list[dict[str, Any]]) -> tuple[np.ndarray[Any, Any], np.ndarray[Any, Any]]:
    """The mean state of charge over time across ``rows`` (times where all have a sample)."""
    series = [np.array(r["soc"], dtype=np.float64) for r in rows if r.get("soc")]
    if not series:
        return np.zeros(0), np.zeros(0)
    n = min(len(s) for s in series)
    stacked = np.stack([s[:n] for s in series])
    return stacked[0, :, 0], stacked[:, :, 1].mean(axis=0)


def _heatmap(rows: list[dict[str, Any]], points: dict[str, list[Point]], path: Path) -> Path | None:
    """Where the AGVs stood, as a share of the time, for the variant and fleet size with the
    highest throughput (the mean over its seeds)."""
    best = max(((v, p) for v, ps in points.items() for p in ps), key=lambda vp: vp[1].throughput)
    variant, point = best
    grids = [np.array(r["occupancy"], dtype=np.float64) for r in rows
             if r.get("error") is None and variant_of(r) == variant and int(r["agvs"]) == point.agvs
             and r.get("occupancy")]  # fmt: skip
    if not grids:
        return None
    share = np.mean(grids, axis=0)
    fig, ax = plt.subplots(figsize=(7, 4.2 * share.shape[0] / max(share.shape[1], 1) + 1), dpi=110)
    image = ax.imshow(share, cmap="YlOrRd", interpolation="nearest")
    fig.colorbar(image, ax=ax, label="AGVs in the zone, mean over time")
    ax.set_title(f"congestion: {variant}, {point.agvs} AGVs", fontsize=9)
    ax.set_xlabel("zone column")
    ax.set_ylabel("zone row")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
