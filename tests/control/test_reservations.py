"""Zone reservations: AGVs enter a zone in the order the plan sent them there."""

import pytest

from agvtwin.control.reservations import Reservations


def test_agvs_hold_a_zone_in_the_order_they_were_planned_into_it() -> None:
    r = Reservations(3)
    for i in (2, 0, 1):
        r.plan(i, 1)
    assert r.holds(2, 1) and not r.holds(0, 1)
    assert r.release(2, 1) == 0 and r.holds(0, 1)
    assert r.release(0, 1) == 1 and r.release(1, 1) == -1 and r.head[1] == -1


def test_only_the_holder_can_release_a_zone() -> None:
    r = Reservations(2)
    r.plan(0, 0)
    r.plan(1, 0)
    with pytest.raises(AssertionError, match="did not hold it"):
        r.release(1, 0)


def test_withdrawing_takes_the_last_or_first_place_and_tells_who_heads_now() -> None:
    r = Reservations(1)
    for i in (0, 1, 0, 2):  # AGV 0 planned there twice: now, and again later
        r.plan(i, 0)
    assert r.withdraw(0, 0) == -1 and list(r.queue[0]) == [0, 1, 2]  # its later place
    assert r.after(0, 0) == [1, 2]
    assert r.withdraw(0, 0, first=True) == 1 and r.holds(1, 0)
    assert not r.queued(0, 0) and r.after(0, 0) == []
