"""What changed between two graph models of the same floor.

The twin regenerates the graph from every new map; the planners need to know which zones and
edges changed so that they replan only the AGVs the change affects.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial

import numpy as np
from numpy.typing import NDArray

from agvtwin.errors import ParameterError
from agvtwin.floor.domain import ZoneGeometry
from agvtwin.floor.graph import FloorGraph


@dataclass(frozen=True, eq=False)
class GraphDiff:
    """Zones and edges that differ between an old and a new graph (flat zone indices).

    Attributes:
        blocked: zones free before and not free now.
        unblocked: zones not free before and free now.
        edges_removed: ``(E, 2)`` undirected edges ``i < j`` that are gone.
        edges_added: ``(E, 2)`` undirected edges that are new.
    """

    blocked: NDArray[np.int64]
    unblocked: NDArray[np.int64]
    edges_removed: NDArray[np.int64]
    edges_added: NDArray[np.int64]
    wait_changed: bool = False

    @property
    def empty(self) -> bool:
        """True when nothing changed (edge weights are not compared)."""
        return not (
            self.blocked.size
            or self.unblocked.size
            or self.edges_removed.size
            or self.edges_added.size
            or self.wait_changed
        )

    @property
    def changed_zones(self) -> NDArray[np.int64]:
        """Every zone that was blocked, unblocked, or lost or gained an edge, sorted."""
        return np.unique(
            np.concatenate(
                [self.blocked, self.unblocked, self.edges_removed.ravel(), self.edges_added.ravel()]
            )
        )


def diff_graphs(old: FloorGraph, new: FloorGraph) -> GraphDiff:
    """Compare two graphs of the same zones (use :func:`~agvtwin.floor.rebuild_floor` to zone a
    newer map exactly like an older one).

    Raises:
        ParameterError: if the zone grids differ in size or in where they lie in the world (then
            a zone index would mean another place).
    """
    if old.shape != new.shape:
        raise ParameterError(
            f"cannot diff graphs of different zone grids: {old.shape} and {new.shape}"
        )
    if not _same_place(old.geometry, new.geometry):
        raise ParameterError(
            "cannot diff graphs whose zones lie in different places: zone (0, 0) is at "
            f"{old.geometry.corner} and at {new.geometry.corner}"
        )
    was, now = old.free.ravel(), new.free.ravel()
    n = old.n_zones
    old_keys = _edge_keys(old, n)
    new_keys = _edge_keys(new, n)
    removed = np.setdiff1d(old_keys, new_keys, assume_unique=True)
    added = np.setdiff1d(new_keys, old_keys, assume_unique=True)
    return GraphDiff(
        blocked=np.flatnonzero(was & ~now),
        unblocked=np.flatnonzero(~was & now),
        edges_removed=np.stack(np.divmod(removed, n), axis=1),
        edges_added=np.stack(np.divmod(added, n), axis=1),
        wait_changed=old.wait != new.wait,
    )


def _same_place(a: ZoneGeometry, b: ZoneGeometry) -> bool:
    """True when two zone grids cover the same places (to a micrometre and a microradian)."""
    close = partial(math.isclose, abs_tol=1e-6)
    return (
        close(a.zone_size, b.zone_size)
        and close(a.corner.x, b.corner.x)
        and close(a.corner.y, b.corner.y)
        and close(a.corner.yaw, b.corner.yaw)
    )


def _edge_keys(graph: FloorGraph, n: int) -> NDArray[np.int64]:
    """Each undirected edge ``(i, j)``, ``i < j``, as the single number ``i*n + j``."""
    edges = graph.edges()
    return edges[:, 0] * n + edges[:, 1]
