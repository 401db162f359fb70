"""The hybrid twin: where the control layers run decides what crosses the link, and a slow
link costs time, never safety."""

import numpy as np
import pytest

from agvtwin.errors import ParameterError
from agvtwin.physical import AgvParams, contacts
from agvtwin.sim.engine import Setup, SimOptions, Simulation
from agvtwin.sim.link import Link, LinkOptions, size_of
from agvtwin.sim.missions import matrix_missions
from tests.planning.conftest import floor
from tests.sim.test_engine import SMALL, SMALL_RATES, SMALL_STARTS, SMALL_STATIONS, _under


def test_only_the_second_layer_or_both_may_run_in_the_twin() -> None:
    assert LinkOptions(("second", "first")).layers == ("first", "second")
    assert LinkOptions(("second", "first")).first_in_twin
    assert not LinkOptions().first_in_twin
    for layers in ((), ("first",)):
        with pytest.raises(ParameterError, match="second layer always runs in the twin"):
            LinkOptions(layers)
    with pytest.raises(ParameterError, match="latency"):
        LinkOptions(latency=-0.1)
    with pytest.raises(ParameterError, match="whole number of time steps"):
        SimOptions(link=LinkOptions(feedback=0.25))


def test_a_release_reaches_the_twin_after_the_latency_and_is_not_the_agvs_meanwhile() -> None:
    link = Link(LinkOptions(latency=0.5))
    assert not link.released(10.0, agv=1, zone=7)
    assert (1, 7) in link.in_flight and link.arrived(10.4) == []
    assert link.arrived(10.5) == [(1, 7)] and not link.in_flight
    assert Link(LinkOptions()).released(10.0, 1, 7)  # a perfect link: the twin knows at once


def test_with_the_first_layer_in_the_twin_a_release_waits_for_the_next_pose_report() -> None:
    link = Link(LinkOptions(("first", "second"), latency=0.1, feedback=0.5), start=0.0)
    assert not link.released(10.2, 0, 3)
    assert link.arrived(10.55) == [] and link.arrived(10.6) == [(0, 3)]  # report at 10.5 + 0.1
    assert link.feedback_due(0.0) and not link.feedback_due(0.3) and link.feedback_due(0.5)


def test_a_grant_is_seen_by_the_agv_after_the_latency() -> None:
    link = Link(LinkOptions(latency=0.3))
    link.granted(2.0, agv=4)
    assert link.seen(2.2) == [] and link.seen(2.3) == [4]


def test_messages_are_counted_with_their_size_per_direction() -> None:
    link = Link(LinkOptions())
    link.send("order", {"agv": 0, "nodes": [[1, 2]]})
    link.send("left", {"agv": 0, "zone": [1, 1]})
    link.send("left", {"agv": 0, "zone": [1, 2]})
    traffic = link.traffic(seconds=10.0, agvs=2)
    assert traffic["messages"] == {"order": 1, "left": 2}
    assert traffic["messages_down"] == 1 and traffic["messages_up"] == 2
    assert traffic["bytes_down"] == size_of({"agv": 0, "nodes": [[1, 2]]})
    assert traffic["messages_per_agv_second"] == pytest.approx(3 / 20)


def _simulation(link: LinkOptions, duration: float = 400.0) -> Simulation:
    missions = matrix_missions(SMALL_RATES, duration, 1)
    setup = Setup(floor(SMALL), SMALL_STATIONS, SMALL_STARTS, [0] * 4, AgvParams(), missions)
    return Simulation(setup, SimOptions(duration=duration, dwell=2.0, link=link))


def test_on_a_perfect_link_where_the_layers_run_changes_the_traffic_not_the_motion() -> None:
    on_board = _simulation(LinkOptions(("second",)))
    in_twin = _simulation(LinkOptions(("first", "second"), feedback=0.1))
    on_board.run()
    in_twin.run()
    assert np.array_equal(on_board.state.x, in_twin.state.x)
    assert on_board.metrics.missions_completed == in_twin.metrics.missions_completed >= 8
    board, twin = on_board.link.messages, in_twin.link.messages
    assert board["order"] > 0 and board["grant"] > 0 and board["left"] > 0
    assert board["trajectory"] == board["pose"] == 0
    assert twin["trajectory"] > 0 and twin["pose"] == 4 * 4000  # 4 AGVs at 10 Hz for 400 s
    assert twin["order"] == twin["grant"] == twin["left"] == 0


@pytest.mark.parametrize("layers", [("second",), ("first", "second")])
def test_a_slow_link_costs_time_never_safety(layers) -> None:
    """Tick by tick: every zone an AGV reaches into is its own in the twin, and was given
    to it at least the latency ago; no two AGVs touch."""
    latency = 0.8
    slow = _simulation(LinkOptions(layers, latency=latency, feedback=0.5))
    free = slow.setup.graph.free
    r = slow.params.footprint_radius
    dt = slow.options.dt
    releases_on_their_way = 0
    heads = slow.control.reservations.head.copy()
    given = np.full(heads.size, -np.inf)  # when this test saw each zone given to its AGV
    while slow.ticks < round(slow.options.duration / dt):
        slow.tick()
        changed = slow.control.reservations.head != heads
        given[changed] = slow.t - dt  # at the earliest: during this tick
        heads = slow.control.reservations.head.copy()
        releases_on_their_way = max(releases_on_their_way, len(slow.link.in_flight))
        for i in range(slow.n):
            for a, b in _under(slow.state.x[i], slow.state.y[i], r, free.shape):
                v = slow.lattice.vertex_of_zone[a * free.shape[1] + b]
                held = slow.control.reservations.head[v] == i
                assert held, f"AGV {i} in {(a, b)} unheld at {slow.t:.1f} s"
                seen = given[v] + latency <= slow.t + 1e-9
                assert seen, f"AGV {i} entered {(a, b)} before its grant arrived"
        assert contacts(slow.state, slow.params) == 0
    fast = _simulation(LinkOptions(layers))
    fast.run()
    assert releases_on_their_way > 0
    assert slow.metrics.collisions == 0 and slow.metrics.deadlocks == 0
    assert 0 < slow.metrics.missions_completed <= fast.metrics.missions_completed
    assert np.mean(slow.metrics.mission_seconds) > np.mean(fast.metrics.mission_seconds)
