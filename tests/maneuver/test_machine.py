"""The border state machine picks the paper's maneuvers (Fig. 6) from current and next zone."""

import pytest

from agvtwin.errors import ParameterError
from agvtwin.maneuver.machine import STAY, Kind, Place, maneuver_table, transition

E, S, W, N = range(4)


def test_a_left_turn_from_the_south_border_to_the_west_enters_the_next_zone_from_the_east() -> None:
    moves, where = transition(Place.S, N, W)  # entered by the south border, so heading north
    assert [m.kind for m in moves] == [Kind.LEFT]
    assert moves[0].end_heading == W and where == Place.E


@pytest.mark.parametrize(
    ("place", "heading", "nxt", "kinds", "where"),
    [
        (Place.W, E, E, [Kind.STRAIGHT], Place.W),
        (Place.W, E, S, [Kind.RIGHT], Place.N),
        (Place.W, E, STAY, [Kind.STOP], Place.CENTRE),
        (Place.W, E, W, [Kind.STOP, Kind.SPIN, Kind.START], Place.E),  # back out: via the centre
        (Place.CENTRE, N, N, [Kind.START], Place.S),
        (Place.CENTRE, N, E, [Kind.SPIN, Kind.START], Place.W),
        (Place.CENTRE, N, STAY, [Kind.WAIT], Place.CENTRE),
    ],
)
def test_each_state_and_next_zone_give_one_maneuver_sequence(place, heading, nxt, kinds, where):
    moves, after = transition(place, heading, nxt)
    assert [m.kind for m in moves] == kinds and after == where


def test_an_agv_that_cannot_spin_is_refused_a_turn_on_the_spot() -> None:
    with pytest.raises(ParameterError, match="cannot"):
        transition(Place.CENTRE, N, E, can_spin=False)


def test_the_table_lists_every_allowed_transition_once() -> None:
    table = maneuver_table()
    # 4 borders x 5 inputs, 4 headings at the centre x 5 inputs
    assert len(table) == 4 * 5 + 4 * 5
    assert ("S", "W", ["LEFT"], "E") in table
    assert sum(row[2] == ["STRAIGHT"] for row in table) == 4
    assert sum(row[2] in (["LEFT"], ["RIGHT"]) for row in table) == 8
    no_spin = maneuver_table(can_spin=False)
    assert all("SPIN" not in row[2] for row in no_spin) and len(no_spin) < len(table)
