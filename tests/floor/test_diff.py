import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from agvtwin.errors import ParameterError
from agvtwin.floor.diff import diff_graphs
from agvtwin.floor.domain import Pose, ZoneGeometry
from agvtwin.floor.graph import FloorGraph, build_graph


def _graph(free: np.ndarray, corner: Pose = Pose(0.0, 3.0), wait: float = 1.0) -> FloorGraph:
    return build_graph(free, ZoneGeometry(free.shape[0], free.shape[1], 1.0, corner), wait)


def test_diff_lists_the_zones_and_edges_that_changed() -> None:
    g = _graph(np.ones((3, 3), dtype=bool))
    d = diff_graphs(g, g.blocked([4]))
    assert d.blocked.tolist() == [4] and d.unblocked.tolist() == []
    assert d.edges_removed.tolist() == [[1, 4], [3, 4], [4, 5], [4, 7]]
    assert d.edges_added.size == 0
    assert d.changed_zones.tolist() == [1, 3, 4, 5, 7]
    back = diff_graphs(g.blocked([4]), g)
    assert back.unblocked.tolist() == [4] and len(back.edges_added) == 4
    assert diff_graphs(g, g).empty


def test_a_changed_wait_parameter_is_a_change() -> None:
    free = np.ones((2, 2), dtype=bool)
    d = diff_graphs(_graph(free, wait=1.0), _graph(free, wait=0.0))
    assert d.wait_changed and not d.empty and d.blocked.size == 0


def test_diff_of_different_grids_raises() -> None:
    with pytest.raises(ParameterError, match="different zone grids"):
        diff_graphs(_graph(np.ones((1, 2), bool)), _graph(np.ones((1, 3), bool)))
    with pytest.raises(ParameterError, match="different places"):
        diff_graphs(_graph(np.ones((2, 2), bool)), _graph(np.ones((2, 2), bool), Pose(5.0, 3.0)))


@settings(max_examples=100, deadline=None)
@given(
    arrays(np.bool_, st.tuples(st.integers(1, 8), st.integers(1, 8))),
    st.data(),
)
def test_blocking_zones_removes_exactly_their_edges(free: np.ndarray, data: st.DataObject) -> None:
    g = _graph(free)
    chosen = data.draw(st.sets(st.integers(0, free.size - 1)))
    d = diff_graphs(g, g.blocked(chosen))
    assert set(d.blocked.tolist()) == {z for z in chosen if free.flat[z]}
    assert d.unblocked.size == 0 and d.edges_added.size == 0
    expected = {tuple(e) for e in g.edges().tolist() if e[0] in chosen or e[1] in chosen}
    assert {tuple(e) for e in d.edges_removed.tolist()} == expected
