import numpy as np

from agvtwin.floor.components import components, keep_largest


def test_two_rooms_are_two_components_labelled_in_row_major_order() -> None:
    free = np.array([[1, 1, 0, 1], [1, 1, 0, 1], [0, 0, 0, 1]], dtype=bool)
    comps = components(free)
    assert comps.count == 2
    assert comps.labels.tolist() == [[1, 1, 0, 2], [1, 1, 0, 2], [0, 0, 0, 2]]
    assert comps.sizes.tolist() == [4, 3]
    assert comps.largest == 1


def test_diagonal_neighbours_are_not_connected() -> None:
    assert components(np.array([[1, 0], [0, 1]], dtype=bool)).count == 2


def test_keep_largest_drops_the_smaller_parts() -> None:
    free = np.array([[1, 0, 1, 1], [0, 0, 1, 1]], dtype=bool)
    assert keep_largest(free).tolist() == [[False, False, True, True], [False, False, True, True]]
    single = np.array([[1, 1]], dtype=bool)
    assert keep_largest(single).tolist() == [[True, True]]
