"""Maneuver geometry (border midpoints, quarter circles) and speed profiles within limits."""

import math

import numpy as np
import pytest

from agvtwin.maneuver.machine import Place, transition
from agvtwin.maneuver.trajectory import need_at, primitive, reference, release_at, speed_profile

E, S, W, N = range(4)
CENTRE, SIZE = (0.5, -0.5), 1.0  # zone (0, 0) of 1 m zones in the grid frame


def test_a_left_turn_from_s_to_w_ends_on_the_w_border_midpoint_turned_by_90_degrees() -> None:
    (m,), _ = transition(Place.S, N, W)
    p = primitive(m, CENTRE, SIZE)
    assert (p.x, p.y) == pytest.approx((0.5, -1.0))  # the S border's midpoint
    x, y, yaw = p.at(p.length)
    assert (float(x), float(y)) == pytest.approx((0.0, -0.5), abs=1e-12)  # the W border's
    assert math.degrees(float(yaw) - p.yaw) == pytest.approx(90.0)  # counter-clockwise
    assert p.length == pytest.approx(math.pi / 4)  # a quarter circle of radius 0.5 m


def test_a_straight_crosses_the_zone_and_start_and_stop_use_its_centre() -> None:
    (m,), _ = transition(Place.W, E, E)
    p = primitive(m, CENTRE, SIZE)
    assert (float(p.at(p.length)[0]), float(p.at(p.length)[1])) == pytest.approx((1.0, -0.5))
    (stop,), _ = transition(Place.W, E, -1)
    q = primitive(stop, CENTRE, SIZE)
    assert tuple(float(c) for c in q.at(q.length)[:2]) == pytest.approx(CENTRE)


def test_a_footprint_leaves_and_reaches_zones_where_the_geometry_says() -> None:
    (m,), _ = transition(Place.W, E, E)
    p = primitive(m, CENTRE, SIZE)
    assert release_at(p, 0.45) == pytest.approx(0.45)
    assert need_at(p, 0.45) == pytest.approx(0.55)
    (t,), _ = transition(Place.W, E, S)
    turn = primitive(t, CENTRE, SIZE)
    assert 0 < need_at(turn, 0.45) < release_at(turn, 0.45) < turn.length


def test_speed_profile_keeps_to_speed_acceleration_and_lateral_limits() -> None:
    chain = []
    place, heading, centre = Place.CENTRE, E, (0.5, -0.5)
    for nxt in [E, E, S, S, E, -1]:  # start, straight, right turn, straight, left, stop
        moves, place = transition(place, heading, nxt)
        for m in moves:
            chain.append(primitive(m, centre, SIZE))
            heading = m.end_heading
        if nxt >= 0:
            step = [(1, 0), (0, -1), (-1, 0), (0, 1)][nxt]
            centre = (centre[0] + step[0], centre[1] + step[1])
    vmax, acc, lat = 1.5, 0.5, 0.5
    prof = speed_profile(chain, 0.0, 0.0, vmax, acc, lat, turn_rate=1.0)
    assert prof.v.max() <= vmax + 1e-9
    assert prof.limit.min() == pytest.approx(0.35)  # 0.7 of 1 rad/s in a 0.5 m turn
    assert prof.v[0] == 0 and prof.v[-1] == 0
    assert np.all(prof.v <= prof.limit + 1e-9)  # including 0.5 m/s in the 0.5 m turns
    dv2 = np.abs(np.diff(prof.v**2))
    assert np.all(dv2 <= 2 * acc * np.diff(prof.s) + 1e-9)  # |dv/dt| <= acc
    ref = reference(chain, 0.0, 0.0, vmax, acc, lat, turn_rate=1.0, dt=0.05)
    assert ref["v"].max() <= vmax + 1e-9 and np.all(np.diff(ref["t"]) > 0)
    end = chain[-1].at(chain[-1].length)
    assert (ref["x"][-1], ref["y"][-1]) == pytest.approx((float(end[0]), float(end[1])))


def test_a_spin_turns_on_the_spot_at_the_turn_rate() -> None:
    moves, _ = transition(Place.CENTRE, N, E)
    chain = [primitive(m, CENTRE, SIZE) for m in moves]
    ref = reference(chain, 0.0, 0.0, 1.5, 0.5, 0.5, turn_rate=1.0, dt=0.1)
    spinning = (ref["v"] == 0) & (ref["t"] < ref["t"][-1])  # the last sample ends the start
    assert np.allclose(ref["x"][spinning], 0.5) and np.allclose(ref["y"][spinning], -0.5)
    quarter = math.pi / 2  # 90 degrees at 1 rad/s, then the start speeds up from rest
    assert ref["yaw"][0] == pytest.approx(math.pi / 2) and ref["yaw"][-1] == pytest.approx(0.0)
    assert quarter < ref["t"][np.flatnonzero(~spinning)[0]] <= quarter + 0.1 + 1e-9


def test_progress_along_a_maneuver_inverts_the_point_along_it() -> None:
    from agvtwin.maneuver.trajectory import along, progress

    for place, heading in [(Place.W, E), (Place.N, S), (Place.E, W), (Place.S, N)]:
        for nxt in range(4):
            if nxt == int(place):
                continue  # back out: a stop, a spin and a start
            (m,), _ = transition(place, heading, nxt)
            p = primitive(m, CENTRE, SIZE)
            sigma = np.linspace(0, p.length, 7)
            x, y, _ = along(p.x, p.y, p.yaw, p.curvature, sigma)
            assert np.allclose(progress(p.x, p.y, p.yaw, p.curvature, x, y), sigma)
