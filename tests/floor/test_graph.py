import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy import sparse

from agvtwin.errors import NoPathError, ParameterError
from agvtwin.floor.domain import Pose, ZoneGeometry
from agvtwin.floor.graph import FloorGraph, build_graph, distances_from, shortest_path


def _graph(layout: list[str], wait: float = 1.0) -> FloorGraph:
    free = np.array([[c == "." for c in row] for row in layout])
    geometry = ZoneGeometry(free.shape[0], free.shape[1], 1.0, Pose(0.0, float(free.shape[0])))
    return build_graph(free, geometry, wait)


def test_h_of_three_by_three_floor_with_occupied_centre_follows_eq_1() -> None:
    h = _graph(["...", ".#.", "..."], wait=2.5).H.toarray()
    expected = np.zeros((9, 9))
    for i, j in [(0, 1), (1, 2), (0, 3), (2, 5), (3, 6), (5, 8), (6, 7), (7, 8)]:
        expected[i, j] = expected[j, i] = 1
    for i in (0, 1, 2, 3, 5, 6, 7, 8):
        expected[i, i] = 2.5
    assert np.array_equal(h, expected)


def test_occupied_zone_has_empty_row_and_column() -> None:
    g = _graph(["...", ".#.", "..."])
    assert g.H[[4], :].nnz == 0 and g.H[:, [4]].nnz == 0


def test_zero_wait_leaves_the_diagonal_empty() -> None:
    g = _graph(["..", ".."], wait=0.0)
    assert g.H.diagonal().tolist() == [0, 0, 0, 0] and g.H.nnz == 8 and g.n_edges == 4


def test_counts_and_neighbours() -> None:
    g = _graph(["...", ".#.", "..."])
    assert (g.n_zones, g.n_free, g.n_edges) == (9, 8, 8)
    assert sorted(g.neighbours(g.index(0, 1)).tolist()) == [0, 2]
    assert g.zone(5) == (1, 2)


def test_zone_centres_and_lookup_invert_each_other() -> None:
    g = _graph(["...", "..."])
    assert g.centre(g.index(0, 0)) == (0.5, 1.5)
    assert g.centre(g.index(1, 2)) == (2.5, 0.5)
    assert g.zone_at(2.9, 0.1) == g.index(1, 2)
    assert g.zone_at(3.1, 0.1) is None


def test_blocking_a_zone_zeroes_its_row_and_column_and_unblocking_restores_it() -> None:
    g = _graph(["...", "...", "..."])
    blocked = g.blocked([4])
    assert blocked.H[[4], :].nnz == 0 and blocked.n_edges == 8
    assert g.free[1, 1]  # the original is untouched
    restored = blocked.unblocked([4])
    assert (restored.H != g.H).nnz == 0
    with pytest.raises(ParameterError, match="out of range"):
        g.blocked([9])


def test_shortest_path_goes_around_an_obstacle() -> None:
    g = _graph([".....", ".###.", "....."])
    path = shortest_path(g, g.index(1, 0), g.index(1, 4))
    assert len(path) == 7 and path[0] == g.index(1, 0) and path[-1] == g.index(1, 4)
    assert all(b in g.neighbours(a) for a, b in itertools.pairwise(path))
    assert distances_from(g, g.index(1, 0))[g.index(1, 4)] == 6


def test_no_path_between_components_raises() -> None:
    g = _graph(["..#.."])
    with pytest.raises(NoPathError, match="different connected components"):
        shortest_path(g, 0, 4)
    with pytest.raises(NoPathError, match="not a free zone"):
        shortest_path(g, 0, 2)


def test_edge_weights_change_the_shortest_path() -> None:
    g = _graph(["...", "...", "..."])
    weights = sparse.csr_array(g.adjacency, copy=True)
    weights.data[:] = 1.0
    # make the straight row-0 route expensive: edges (0,1) and (1,2)
    for i, j in [(0, 1), (1, 0), (1, 2), (2, 1)]:
        weights[i, j] = 10.0
    weighted = g.with_weights(weights)
    assert shortest_path(weighted, 0, 2) == [0, 3, 4, 5, 2]
    # blocking keeps the weights of the edges that remain
    assert weighted.blocked([4]).weights[0, 1] == 10.0
    with pytest.raises(ParameterError, match="exactly on H's edges"):
        g.with_weights(sparse.eye_array(9, format="csr"))


def test_edges_that_reappear_get_the_new_edge_weight() -> None:
    g = _graph(["...", "...", "..."])
    weights = sparse.csr_array(g.adjacency, copy=True)
    weights.data[:] = 2.0
    weighted = g.with_weights(weights, new_edge_weight=3.0)
    back = weighted.blocked([4]).unblocked([4])
    assert back.weights is not None
    assert ((back.weights != 0) != (back.adjacency != 0)).nnz == 0  # still H's pattern
    assert back.weights[1, 4] == 3.0 and back.weights[0, 1] == 2.0
    assert shortest_path(back, 1, 4) == [1, 4]
    assert distances_from(back, 0)[4] == 5.0  # 2 + 3


def test_neighbours_of_a_zone_off_the_grid_raise() -> None:
    g = _graph(["..."])
    with pytest.raises(ParameterError, match="out of range"):
        g.neighbours(3)
    with pytest.raises(ParameterError, match="out of range"):
        g.neighbours(-1)


@st.composite
def free_masks(draw: st.DrawFn) -> np.ndarray:
    n = draw(st.integers(1, 12))
    m = draw(st.integers(1, 12))
    return draw(arrays(np.bool_, (n, m)))


@settings(max_examples=200, deadline=None)
@given(free_masks(), st.floats(0, 5, allow_nan=False))
def test_h_properties_on_random_floors(free: np.ndarray, wait: float) -> None:
    n, m = free.shape
    geometry = ZoneGeometry(n, m, 1.0, Pose())
    h = build_graph(free, geometry, wait).H
    dense = h.toarray()
    assert h.shape == (n * m, n * m)
    assert np.array_equal(dense, dense.T)
    flat = free.ravel()
    assert np.array_equal(np.diag(dense), np.where(flat, wait, 0.0))
    assert not dense[~flat].any() and not dense[:, ~flat].any()
    off = dense - np.diag(np.diag(dense))
    rows, cols = np.nonzero(off)
    a, b = np.divmod(rows, m)
    c, d = np.divmod(cols, m)
    assert np.all(np.abs(a - c) + np.abs(b - d) == 1)  # only between zones sharing a border
    assert np.all(off[rows, cols] == 1)
    # every pair of free 4-neighbours is connected
    horizontal = free[:, :-1] & free[:, 1:]
    vertical = free[:-1, :] & free[1:, :]
    assert (off != 0).sum() == 2 * (horizontal.sum() + vertical.sum())


def test_negative_or_infinite_wait_is_refused() -> None:
    for bad in (-1.0, float("inf"), float("nan")):
        with pytest.raises(ParameterError, match="wait parameter W"):
            _graph([".."], wait=bad)


def test_a_point_off_the_grid_gives_a_clear_no_path_error() -> None:
    g = _graph(["..."])
    with pytest.raises(NoPathError, match="no zone given"):
        shortest_path(g, 0, g.zone_at(10.0, 10.0))  # type: ignore[arg-type]


@settings(max_examples=50, deadline=None)
@given(
    arrays(np.bool_, st.tuples(st.integers(1, 12), st.integers(1, 12))),
    st.sampled_from([0.0, 1.0, 2.5]),
)
def test_the_numpy_and_the_numba_build_of_h_give_the_same_arrays(free, wait) -> None:
    from agvtwin.floor.eq1 import adjacency_arrays
    from agvtwin.floor.graph import _adjacency_arrays

    for ours, theirs in zip(
        _adjacency_arrays(free, wait), adjacency_arrays(free, wait), strict=True
    ):
        assert ours.dtype == theirs.dtype and np.array_equal(ours, theirs)
