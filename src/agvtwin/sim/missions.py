"""Missions for the simulation: from an origin/destination matrix or from a list.

The paper's second control layer works from an origin/destination matrix; here the matrix
gives missions per hour for each pair of named stations, and :func:`matrix_missions` draws
their release times as independent Poisson processes from one seed, so that a run is
repeatable. A mission is: go to the origin, stay there for the dwell time (loading), go to the
destination, stay there (unloading).
"""

from __future__ import annotations

import numpy as np

from agvtwin.control.words import Mission

__all__ = ["Mission", "listed_missions", "matrix_missions"]


def matrix_missions(
    per_hour: dict[str, dict[str, float]], duration: float, seed: int
) -> list[Mission]:
    """Missions released over ``duration`` seconds, ``per_hour[a][b]`` an hour from a to b
    on average (exponential gaps), in release order."""
    rng = np.random.default_rng(seed)
    drawn: list[tuple[float, str, str]] = []
    for origin in sorted(per_hour):
        for destination in sorted(per_hour[origin]):
            rate = per_hour[origin][destination] / 3600.0
            if rate <= 0:
                continue
            t = rng.exponential(1 / rate)
            while t < duration:
                drawn.append((float(t), origin, destination))
                t += rng.exponential(1 / rate)
    drawn.sort()
    return [Mission(k, t, a, b) for k, (t, a, b) in enumerate(drawn)]


def listed_missions(rows: list[tuple[float, str, str]]) -> list[Mission]:
    """Missions given one by one as ``(release, origin, destination)``, in release order."""
    ordered = sorted(rows, key=lambda r: r[0])
    return [Mission(k, float(t), a, b) for k, (t, a, b) in enumerate(ordered)]
