"""The true floor: pallets put down where no AGV is, people who do not walk into AGVs."""

import numpy as np

from agvtwin.planning.lattice import lattice_of
from agvtwin.sim.world import Pallet, Walker, World
from tests.planning.conftest import floor

LAYOUT = ["......", "......", "......"]


def _world(**kw) -> World:
    graph = floor(LAYOUT)
    w = World(np.zeros((30, 60), dtype=bool), 0.1, 0.0, 0.0, **kw)
    w.attach(lattice_of(graph), 1.0, graph.shape[1])
    return w


def _none() -> tuple[np.ndarray, np.ndarray]:
    return np.array([100.0]), np.array([100.0])


def test_a_pallet_is_put_down_only_where_no_agv_is_near_and_taken_away_on_time() -> None:
    w = _world(pallets=[Pallet((1, 2), appear=10.0, remove=20.0)])
    held = np.full(18, -1)
    near_x, near_y = np.array([3.5]), np.array([-1.5])  # one zone beside it
    w.tick(10.0, 0.1, near_x, near_y, 0.45, held)
    assert w.discs().size == 0  # not with an AGV 1 m away
    w.tick(11.0, 0.1, *_none(), 0.45, held)
    d = w.discs()
    assert d.size == 4 and np.allclose(d.x.mean(), 2.5) and np.allclose(d.y.mean(), -1.5)
    w.tick(20.0, 0.1, *_none(), 0.45, held)
    assert w.discs().size == 0


def test_the_true_floor_draws_obstacles_and_agv_bodies() -> None:
    w = _world(pallets=[Pallet((1, 2), appear=0.0)])
    w.tick(0.0, 0.1, *_none(), 0.45, np.full(18, -1))
    grid = w.occupied(np.array([0.5]), np.array([-0.5]), 0.45)
    assert grid[15, 25] and grid[5, 5] and not grid[25, 55]


def test_a_walker_walks_its_waypoints_and_waits_for_a_zone_an_agv_holds() -> None:
    w = _world(walkers=[Walker(((0, 0), (0, 5)), speed=1.0, loop=False)])
    held = np.full(18, -1)
    for k in range(30):
        w.tick(k * 0.1, 0.1, *_none(), 0.45, held)
    x_free = w.discs().x[0]
    assert x_free > 2.0  # about 3 m in 3 s
    held[4] = 0  # an AGV holds zone (0, 4): the walker stops short of it
    for k in range(30, 60):
        w.tick(k * 0.1, 0.1, *_none(), 0.45, held)
    assert w.discs().x[0] <= 3.5 + 1e-9


def test_waypoints_no_way_joins_are_refused_with_both_named() -> None:
    import pytest

    from agvtwin.errors import ParameterError

    graph = floor(["..#..", "..#.."])
    w = World(np.zeros((20, 50), dtype=bool), 0.1, 0.0, 0.0,
              walkers=[Walker(((0, 0), (0, 4)))])  # fmt: skip
    with pytest.raises(ParameterError, match=r"from waypoint \(0, 0\) to \(0, 4\)"):
        w.attach(lattice_of(graph), 1.0, graph.shape[1])
