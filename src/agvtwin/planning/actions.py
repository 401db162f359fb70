"""The MAPF_T action model: an AGV has a heading and moves forward, turns or waits.

Headings are E, S, W, N (0..3, clockwise), as in the League of Robot Runners; actions are
``F`` (one zone forward), ``R`` (turn 90 degrees clockwise), ``C`` (counter-clockwise) and
``W`` (wait). A turn is a maneuver of its own that costs a step (the paper's Fig. 5).
"""

from __future__ import annotations

from agvtwin.floor.graph import FloorGraph

HEADINGS = "ESWN"
ACTIONS = "FRCW"
_STEP = ((0, 1), (1, 0), (0, -1), (-1, 0))  # (d_row, d_col) per heading


def forward(graph: FloorGraph, zone: int, heading: int) -> int | None:
    """The zone one step ahead, or None when it is off the grid or not free."""
    n, m = graph.shape
    a, b = divmod(zone, m)
    da, db = _STEP[heading]
    a, b = a + da, b + db
    if not (0 <= a < n and 0 <= b < m) or not graph.free[a, b]:
        return None
    return a * m + b


def apply_action(graph: FloorGraph, zone: int, heading: int, action: str) -> tuple[int, int] | None:
    """(zone, heading) after an action, or None when F would leave the free floor."""
    if action == "F":
        ahead = forward(graph, zone, heading)
        return None if ahead is None else (ahead, heading)
    if action == "R":
        return zone, (heading + 1) % 4
    if action == "C":
        return zone, (heading + 3) % 4
    if action == "W":
        return zone, heading
    raise ValueError(f"unknown action {action!r}; actions are F, R, C, W")
