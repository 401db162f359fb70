"""Turns for dead ends and stations: who may head for a target now, who waits first in line."""

import numpy as np

from agvtwin.planning.admission import GO, HOLD, NEXT, admit, has_room, load, stay_put
from agvtwin.planning.lattice import lattice_of
from agvtwin.planning.topology import dead_ends
from tests.planning.conftest import floor

# a hall two rows deep with a one-lane aisle five zones long going down from column 3
AISLE = ["........", "........", "###.####", "###.####", "###.####", "###.####", "###.####"]


def _setup(layout):
    lat = lattice_of(floor(layout))
    cols = len(layout[0])

    def v(a: int, b: int) -> int:
        return int(lat.vertex_of_zone[a * cols + b])

    return lat, dead_ends(lat.nbr), v


def _admit(ends, front, want, since=None, admitted=None):
    n = len(front)
    front = np.array(front, dtype=np.int32)
    want = np.array(want, dtype=np.int32)
    admitted = np.zeros(n, np.bool_) if admitted is None else np.array(admitted)
    since = np.arange(n, dtype=np.float64) if since is None else np.array(since, np.float64)
    return admit(ends, front, want, admitted, since)


def test_the_aisle_is_a_lane_with_depth_counted_from_its_mouth() -> None:
    _, ends, v = _setup(AISLE)
    p = int(ends.part[v(6, 3)])
    assert p >= 0 and ends.lane[p]
    assert ends.mouth[p] == v(1, 3)
    assert [int(ends.depth[v(a, 3)]) for a in range(2, 7)] == [1, 2, 3, 4, 5]


def test_one_agv_goes_into_a_lane_the_next_waits_by_its_mouth_the_rest_hold() -> None:
    _, ends, v = _setup(AISLE)
    deep = v(6, 3)
    turn, waits_for = _admit(ends, [v(0, 0), v(0, 7), v(1, 0)], [deep, deep, deep])
    assert turn.tolist() == [GO, NEXT, HOLD]
    assert waits_for[1] == ends.part[deep] and waits_for[2] == -1


def test_a_lane_takes_an_agv_for_a_shallower_station_behind_one_deeper_in() -> None:
    _, ends, v = _setup(AISLE)
    # AGV 0 is four zones in on its way to the far end; AGV 1 wants the second zone of the
    # lane (it never meets AGV 0 head-on: 0 comes out after 1 has left); AGV 2 wants past 0
    front = [v(5, 3), v(0, 0), v(0, 7)]
    turn, _ = _admit(ends, front, [v(6, 3), v(3, 3), -1])
    assert turn.tolist() == [GO, GO, GO]
    turn, _ = _admit(ends, front, [v(6, 3), v(6, 3), -1])
    assert turn[1] != GO


def test_an_agv_coming_out_of_a_lane_keeps_others_out_until_it_has_passed() -> None:
    _, ends, v = _setup(AISLE)
    front = [v(3, 3), v(0, 0)]  # AGV 0 in the lane, heading out to the hall
    turn, _ = _admit(ends, front, [v(0, 7), v(4, 3)])
    assert turn.tolist() == [GO, NEXT]
    turn, _ = _admit(ends, [v(1, 4), v(0, 0)], [v(0, 7), v(4, 3)])  # out: the lane is free
    assert turn.tolist() == [GO, GO]


def test_at_most_two_agvs_head_for_one_station_in_the_open_first_come_first() -> None:
    _, ends, v = _setup(AISLE)
    station = v(0, 4)
    front = [v(1, 0), v(1, 1), v(1, 7), v(0, 0)]
    turn, _ = _admit(ends, front, [station] * 4, since=[3.0, 0.0, 1.0, 2.0])
    assert turn.tolist() == [HOLD, GO, GO, HOLD]


def test_an_admitted_agv_keeps_its_turn_and_one_on_its_target_always_has_it() -> None:
    _, ends, v = _setup(AISLE)
    station = v(0, 4)
    front = [v(1, 0), v(1, 1), station]
    turn, _ = _admit(ends, front, [station] * 3, since=[0.0, 1.0, 2.0], admitted=[1, 0, 0])
    assert turn.tolist() == [GO, HOLD, GO]


def test_a_dispatcher_sees_no_room_at_a_lane_full_of_agvs() -> None:
    _, ends, v = _setup(AISLE)
    deep = v(6, 3)
    front = np.array([v(4, 3), v(0, 0)], dtype=np.int32)
    count, asking = load(ends, front, np.array([deep, -1], dtype=np.int32))
    assert has_room(ends, count, asking, deep)  # one in: a lane takes the next in line
    count, asking = load(ends, front, np.array([deep, deep], dtype=np.int32))
    assert not has_room(ends, count, asking, deep)
    assert has_room(ends, count, asking, v(0, 4))


def test_two_agvs_whose_ways_in_a_lane_cross_head_on_never_both_go() -> None:
    _, ends, v = _setup(AISLE)
    # AGV 0, one zone in, heads to the third; AGV 1, four in, heads back to the second
    front = [v(2, 3), v(5, 3)]
    turn, _ = _admit(ends, front, [v(4, 3), v(3, 3)], admitted=[1, 0])
    assert turn[0] == GO and turn[1] != GO
    # the same with AGV 0 still outside on its way in
    turn, _ = _admit(ends, [v(0, 0), v(5, 3)], [v(4, 3), v(3, 3)], admitted=[1, 0])
    assert turn[1] != GO


def test_an_agv_in_a_dead_end_gets_its_turn_before_one_outside_waiting_for_it_to_leave() -> None:
    _, ends, v = _setup(AISLE)
    deep = v(6, 3)
    # AGV 0 asked first for the far end; AGV 1 stands in the lane and wants the far end too:
    # 1 goes on in (0 cannot until 1 is out, and 1 must not wait for 0's turn)
    front = [v(0, 0), v(3, 3)]
    turn, _ = _admit(ends, front, [deep, deep], since=[0.0, 5.0])
    assert turn.tolist() == [NEXT, GO]


def test_an_agv_refused_in_a_lane_stays_put_only_for_one_coming_in_towards_it() -> None:
    _, ends, v = _setup(AISLE)
    front = np.array([v(5, 3), v(2, 3)], dtype=np.int32)
    want = np.array([v(6, 3), v(4, 3)], dtype=np.int32)
    assert stay_put(ends, front, want, np.array([False, True]), 0)
    assert not stay_put(ends, front, want, np.array([False, False]), 0)  # 1 only waits
    assert not stay_put(ends, front, want, np.array([False, True]), 1)
