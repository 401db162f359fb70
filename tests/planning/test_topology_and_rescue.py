"""Dead ends found from the graph alone, and rescues: complete plans for the whole fleet."""

from itertools import pairwise

import numpy as np

from agvtwin.planning.lacam import rotates
from agvtwin.planning.lattice import lattice_of
from agvtwin.planning.rescue import plan_rescue, rescue_goals
from agvtwin.planning.topology import dead_ends, open_vertices
from tests.planning.conftest import floor


def _check(lat, configs, starts) -> None:
    """Each step: every AGV stays or moves to a neighbour, none share a vertex, none swap."""
    assert np.array_equal(configs[0], starts)
    for a, b in pairwise(configs):
        assert all(u == v or u in lat.nbr[v] for v, u in zip(a, b, strict=True))
        assert len(set(b.tolist())) == b.size
        moved = {(int(v), int(u)) for v, u in zip(a, b, strict=True) if v != u}
        assert not any((u, v) in moved for v, u in moved)


def _vertex(lat, layout, a, b):
    return int(lat.vertex_of_zone[a * len(layout[0]) + b])


def test_an_alcove_off_a_hall_is_a_dead_end_for_one_agv() -> None:
    layout = ["......", "......", "###.##", "###.##"]
    lat = lattice_of(floor(layout))
    ends = dead_ends(lat.nbr)
    alcove = [_vertex(lat, layout, 2, 3), _vertex(lat, layout, 3, 3)]
    assert ends.count >= 1 and ends.part[alcove[0]] == ends.part[alcove[1]] >= 0
    assert ends.capacity[ends.part[alcove[0]]] == 1
    assert not open_vertices(lat.nbr, ends)[alcove].any()


def test_a_room_behind_a_door_holds_more_and_an_alcove_in_it_is_nested() -> None:
    layout = ["........", "...#....", "...#.##.", "...#.##."]
    lat = lattice_of(floor(layout))
    ends = dead_ends(lat.nbr)
    room = ends.part[_vertex(lat, layout, 0, 5)]
    alcove = _vertex(lat, layout, 3, 4)  # the pocket under the room's west side
    assert room >= 0 and ends.capacity[room] > 1
    assert ends.chain(alcove)[-1] == room and len(ends.chain(alcove)) == 2
    assert ends.capacity[ends.chain(alcove)[0]] == 1


def test_a_floor_of_cycles_has_no_dead_end() -> None:
    lat = lattice_of(floor(["......", ".#..#.", "......"]))
    assert dead_ends(lat.nbr).count == 0


def test_rescue_goals_are_distinct_and_the_most_urgent_gets_a_shared_target() -> None:
    lat = lattice_of(floor([".....", ".....", "....."]))
    vertices = np.array([0, 4, 10], dtype=np.int32)
    targets = np.array([7, 7, 10], dtype=np.int32)  # two share a target; one is idle
    goals = rescue_goals(lat.nbr, vertices, targets, np.array([2.0, 1.0, 0.0]),
                         open_vertices(lat.nbr))  # fmt: skip
    assert goals[1] == 7 and goals[0] != 7 and len(set(goals.tolist())) == 3


def test_a_rescue_empties_a_dead_end_that_agvs_queue_into() -> None:
    # one AGV at the end of an alcove must get out past three queued at its mouth
    layout = ["#####.#", ".......", "......."]
    lat = lattice_of(floor(layout))
    v = [_vertex(lat, layout, *z) for z in [(0, 5), (1, 5), (1, 4), (1, 6)]]
    vertices = np.array(v, dtype=np.int32)
    targets = np.array([_vertex(lat, layout, 2, 0), v[0], v[0], v[0]], dtype=np.int32)
    urgency = np.array([0.0, 1.0, 2.0, 3.0])
    rescue = plan_rescue(lat, vertices, targets, urgency, first=True, acyclic=True)
    assert rescue is not None and rescue.configs[-1][0] == targets[0]
    _check(lat, rescue.configs, vertices)
    occ = np.full(lat.n_vertices, -1, dtype=np.int32)
    assert not any(
        rotates(a, b, occ) for a, b in zip(rescue.configs, rescue.configs[1:], strict=False)
    )


def test_a_rescue_on_a_ring_pushes_idle_agvs_round_when_no_goal_order_is_reachable() -> None:
    # AGVs cannot pass on a ring: AGV 0's target lies beyond idle AGVs either way round
    layout = ["........", ".######.", ".######.", "........"]
    lat = lattice_of(floor(layout))
    vertices = np.array([8, 1, 9, 2, 3, 11], dtype=np.int32)
    targets = np.array([7, 1, 9, 2, 3, 0], dtype=np.int32)
    urgency = np.array([-8.0, 0, 0, 0, 0, -7.0])
    rescue = plan_rescue(lat, vertices, targets, urgency, first=True, acyclic=True)
    assert rescue is not None and rescue.configs[-1][0] == 7
    _check(lat, rescue.configs, vertices)
