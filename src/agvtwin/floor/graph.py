"""The graph model of the floor: the adjacency matrix H of the paper's eq. (1).

For an ``n x m`` zone grid, zone ``(a, b)`` has the flat index ``i = a*m + b`` and

    H[i, j] = 1  when zones i and j share a border (4-neighbours),
    H[i, i] = W  the wait parameter (self-transition: waiting in the zone),
    H[i, j] = 0  otherwise,

and every row and column of an occupied zone is zero. H is a ``scipy.sparse`` CSR array of size
``(n*m)^2``. The free mask is the source of truth: blocking a zone builds a new graph from it, so
H always satisfies eq. (1) exactly. Optional edge weights (e.g. travel times) live beside H with
the same off-diagonal pattern, for planners that want more than hop counts.
"""

from __future__ import annotations

import sys
from collections.abc import Iterable
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np
from numpy.typing import NDArray
from scipy import sparse

from agvtwin.errors import NoPathError, ParameterError
from agvtwin.floor.domain import Zone, ZoneGeometry

KERNEL_ZONES = 2_000_000
"""Zones from which H is built by the numba kernels of :mod:`agvtwin.floor.eq1` (the same
arrays): below, numpy is faster than loading numba (0.3 s; unless it is loaded already)."""


@dataclass(frozen=True, eq=False)
class FloorGraph:
    """The zone graph of a floor.

    Attributes:
        free: ``(n, m)`` boolean array, True for free zones; H is derived from it.
        wait: the wait parameter W on H's diagonal.
        geometry: where the zones lie in the world.
        H: the adjacency matrix of eq. (1), CSR, float64.
        weights: optional CSR array of edge weights with exactly H's off-diagonal pattern.
        new_edge_weight: the weight an edge gets when it appears later (an unblocked zone).
    """

    free: NDArray[np.bool_]
    wait: float
    geometry: ZoneGeometry
    H: sparse.csr_array = field(repr=False)
    weights: sparse.csr_array | None = field(default=None, repr=False)
    new_edge_weight: float = 1.0

    @property
    def shape(self) -> tuple[int, int]:
        """Zone grid size ``(n, m)``."""
        return (int(self.free.shape[0]), int(self.free.shape[1]))

    @property
    def n_zones(self) -> int:
        """Number of zones ``n*m``, free or not (the size of H)."""
        return int(self.free.size)

    @property
    def n_free(self) -> int:
        """Number of free zones."""
        return int(np.count_nonzero(self.free))

    @cached_property
    def n_edges(self) -> int:
        """Number of undirected edges between distinct zones."""
        return int(self.H.nnz - (self.n_free if self.wait != 0 else 0)) // 2

    def index(self, a: int, b: int) -> int:
        """Flat index ``a*m + b`` of zone ``(a, b)``."""
        return a * self.shape[1] + b

    def zone(self, i: int) -> Zone:
        """Zone ``(a, b)`` of a flat index."""
        a, b = divmod(int(i), self.shape[1])
        return (a, b)

    def is_free(self, i: int) -> bool:
        """True when zone ``i`` exists and is free."""
        return 0 <= i < self.n_zones and bool(self.free.flat[i])

    def neighbours(self, i: int) -> NDArray[np.int32]:
        """Free zones that share a border with zone ``i`` (its row of H, without the diagonal)."""
        if not 0 <= i < self.n_zones:
            raise ParameterError(f"zone index {i} out of range 0..{self.n_zones - 1}")
        row = self.H.indices[self.H.indptr[i] : self.H.indptr[i + 1]]
        return np.asarray(row[row != i], dtype=np.int32)

    def centre(self, i: int) -> tuple[float, float]:
        """World coordinates (metres) of the centre of zone ``i``."""
        a, b = self.zone(i)
        x, y = self.geometry.centres(np.int64(a), np.int64(b))
        return (float(x), float(y))

    def zone_at(self, x: float, y: float) -> int | None:
        """Flat index of the zone containing a world point, or None when it is off the grid."""
        a, b = self.geometry.locate(np.float64(x), np.float64(y))
        if 0 <= a < self.shape[0] and 0 <= b < self.shape[1]:
            return self.index(int(a), int(b))
        return None

    def edges(self) -> NDArray[np.int64]:
        """Undirected edges as an ``(E, 2)`` array of flat indices with ``i < j``, sorted."""
        coo = sparse.triu(self.H, k=1, format="coo")
        order = np.lexsort((coo.col, coo.row))
        return np.stack([coo.row[order], coo.col[order]], axis=1).astype(np.int64)

    @cached_property
    def adjacency(self) -> sparse.csr_array:
        """The edge-cost matrix for shortest paths: the weights, or H without its diagonal."""
        if self.weights is not None:
            return self.weights
        return self.H if self.wait == 0 else _off_diagonal(self.H)

    def blocked(self, zones: Iterable[int]) -> FloorGraph:
        """A new graph with these zones occupied (their rows and columns of H zeroed)."""
        return self._with_free(self._set(zones, False))

    def unblocked(self, zones: Iterable[int]) -> FloorGraph:
        """A new graph with these zones free again."""
        return self._with_free(self._set(zones, True))

    def with_free(self, free: NDArray[np.bool_]) -> FloorGraph:
        """A new graph of the same grid with another free mask (e.g. from a new map)."""
        if free.shape != self.free.shape:
            raise ParameterError(f"free mask of shape {free.shape} does not fit {self.shape}")
        return self._with_free(np.array(free, dtype=bool))

    def with_weights(
        self, weights: sparse.sparray | None, new_edge_weight: float = 1.0
    ) -> FloorGraph:
        """This graph with edge weights (e.g. travel times) for its shortest paths.

        Args:
            weights: positive weights exactly on H's off-diagonal pattern, or None for hops.
            new_edge_weight: the weight of edges that appear when a zone is unblocked later.
        """
        if not (np.isfinite(new_edge_weight) and new_edge_weight > 0):
            raise ParameterError(f"new_edge_weight must be > 0, got {new_edge_weight}")
        if weights is None:
            return replace(self, weights=None, new_edge_weight=new_edge_weight)
        w = sparse.csr_array(weights, dtype=np.float64)
        w.sort_indices()
        if w.shape != self.H.shape:
            raise ParameterError(f"weights of shape {w.shape} do not fit H of shape {self.H.shape}")
        if ((w != 0) != (_off_diagonal(self.H) != 0)).nnz:
            raise ParameterError("edge weights must be non-zero exactly on H's edges")
        if w.data.min(initial=1.0) < 0 or not np.isfinite(w.data).all():
            raise ParameterError("edge weights must be finite and positive")
        return replace(self, weights=w, new_edge_weight=new_edge_weight)

    def _set(self, zones: Iterable[int], value: bool) -> NDArray[np.bool_]:
        idx = np.fromiter((int(z) for z in zones), dtype=np.int64)
        if idx.size and (idx.min() < 0 or idx.max() >= self.n_zones):
            raise ParameterError(f"zone index out of range 0..{self.n_zones - 1}")
        free = self.free.copy()
        free.flat[idx] = value
        return free

    def _with_free(self, free: NDArray[np.bool_]) -> FloorGraph:
        graph = build_graph(free, self.geometry, self.wait)
        if self.weights is None:
            return replace(graph, new_edge_weight=self.new_edge_weight)
        pattern = _off_diagonal(graph.H) != 0
        kept = sparse.csr_array(self.weights.multiply(pattern))
        appeared = pattern.astype(np.float64) - (kept != 0).astype(np.float64)
        weights = sparse.csr_array(kept + appeared * self.new_edge_weight)
        weights.eliminate_zeros()
        weights.sort_indices()
        return replace(graph, weights=weights, new_edge_weight=self.new_edge_weight)


def _off_diagonal(h: sparse.csr_array) -> sparse.csr_array:
    """H without its diagonal: the zone-to-zone edges only."""
    off = sparse.csr_array(h, copy=True)
    off.setdiag(0)
    off.eliminate_zeros()
    return off


def check_wait(wait: float) -> None:
    """Raise :class:`ParameterError` unless W is a finite number >= 0 (the cost of waiting)."""
    if not (np.isfinite(wait) and wait >= 0):
        raise ParameterError(
            f"wait parameter W (--wait) is the cost of waiting in a zone and must be a finite "
            f"number >= 0, got {wait}"
        )


def build_graph(free: NDArray[np.bool_], geometry: ZoneGeometry, wait: float = 1.0) -> FloorGraph:
    """Build the floor graph of eq. (1) from the free-zone mask.

    Raises:
        ParameterError: if the wait parameter is not a finite number.
    """
    check_wait(wait)
    free = np.ascontiguousarray(free, dtype=np.bool_)
    n, m = free.shape
    if 5 * n * m >= 2**31 - 1:  # H has up to 5 entries a row, indexed with int32
        raise ParameterError(f"{n}x{m} zones are too many for one graph; use a larger zone size")
    if n * m >= KERNEL_ZONES or "numba" in sys.modules:
        from agvtwin.floor.eq1 import adjacency_arrays  # numba: loaded only when it pays

        data, indices, indptr = adjacency_arrays(free, float(wait))
    else:
        data, indices, indptr = _adjacency_arrays(free, float(wait))
    h = sparse.csr_array((data, indices, indptr), shape=(n * m, n * m))
    h.has_sorted_indices = True
    return FloorGraph(free, float(wait), geometry, h)


def _adjacency_arrays(
    free: NDArray[np.bool_], wait: float
) -> tuple[NDArray[np.float64], NDArray[np.int32], NDArray[np.int32]]:
    """H's CSR arrays (data, indices, indptr) with numpy (see :mod:`agvtwin.floor.eq1`)."""
    n, m = free.shape
    # Each zone's row holds up (i-m), left (i-1), self (i), right (i+1), down (i+m), in that
    # (ascending) order, so the CSR arrays come out sorted: ``data`` is 1 but W on the diagonal.
    there = np.zeros((n, m, 5), dtype=np.bool_)
    there[1:, :, 0] = free[1:] & free[:-1]
    there[:, 1:, 1] = free[:, 1:] & free[:, :-1]
    there[:, :, 2] = free & (wait != 0)
    there[:, :-1, 3] = free[:, :-1] & free[:, 1:]
    there[:-1, :, 4] = free[:-1] & free[1:]
    per_row = there.reshape(n * m, 5)
    indptr = np.zeros(n * m + 1, dtype=np.int32)
    np.cumsum(per_row.sum(axis=1, dtype=np.int32), out=indptr[1:])
    rows, which = np.nonzero(per_row)
    step = np.array([-m, -1, 0, 1, m], dtype=np.int32)
    indices = (rows.astype(np.int32) + step[which]).astype(np.int32)
    data = np.where(which == 2, wait, 1.0)
    return data, indices, indptr


def distances_from(graph: FloorGraph, source: int) -> NDArray[np.float64]:
    """Shortest-path cost from one zone to every zone (``inf`` where unreachable)."""
    _check_free(graph, source)
    from scipy.sparse import csgraph  # here: it loads scipy.linalg, which the floor needs not

    return np.asarray(csgraph.dijkstra(graph.adjacency, directed=True, indices=source))


def shortest_path(graph: FloorGraph, start: int, goal: int) -> list[int]:
    """The cheapest zone path from ``start`` to ``goal``, both included (Dijkstra).

    Raises:
        NoPathError: if either zone is not free or no path joins them.
    """
    _check_free(graph, start)
    _check_free(graph, goal)
    from scipy.sparse import csgraph

    dist, pred = csgraph.dijkstra(
        graph.adjacency, directed=True, indices=start, return_predecessors=True
    )
    if not np.isfinite(dist[goal]):
        raise NoPathError(
            f"no path from zone {graph.zone(start)} to zone {graph.zone(goal)}: they lie in "
            "different connected components of the floor"
        )
    path = [goal]
    while path[-1] != start:
        path.append(int(pred[path[-1]]))
    return path[::-1]


def _check_free(graph: FloorGraph, i: int | None) -> None:
    if i is None:
        raise NoPathError("no zone given (a point off the zone grid gives None from zone_at)")
    if not graph.is_free(i):
        where = graph.zone(i) if 0 <= i < graph.n_zones else i
        raise NoPathError(f"zone {where} is not a free zone of the floor")
