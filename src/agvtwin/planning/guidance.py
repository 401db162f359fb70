"""Guidance: costs per move that steer traffic into lanes, so that streams do not meet head-on.

Shortest paths send opposing streams of AGVs through the same aisles, where they meet head-on
and jam; dense lifelong planners therefore plan on a *guidance graph* whose move costs prefer
one direction per row and per column (the League of Robot Runners winners use one-way lanes
on warehouses and hand-drawn arrows on the random maps). Soft lanes keep every move possible:
going against the lane only costs more, so a floor stays as connected as it is.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from agvtwin.planning.lattice import Lattice

STEP = 2
"""Cost of one step (a turn, or a move along the lane): costs are in half steps."""


def lane_costs(lattice: Lattice, width: int, against: int = 5) -> NDArray[np.int32]:
    """``(V, 4)`` cost of moving forward from each vertex in each heading (E, S, W, N).

    Even rows run east and odd rows west; even columns run south and odd columns north. A
    move along its lane costs :data:`STEP`, against it ``against``.
    """
    row, col = np.divmod(lattice.zone_of_vertex, width)
    cost = np.full((lattice.n_vertices, 4), against, dtype=np.int32)
    cost[row % 2 == 0, 0] = STEP
    cost[row % 2 == 1, 2] = STEP
    cost[col % 2 == 0, 1] = STEP
    cost[col % 2 == 1, 3] = STEP
    return cost
