"""The latest map: scans fused in, zones closed and opened again, AGVs not mistaken for
obstacles."""

import numpy as np

from agvtwin.floor.grid import OccupancyGrid
from agvtwin.floor.model import FloorOptions, build_floor
from agvtwin.physical.sensor import RangeSensor, scan
from agvtwin.twin.mapping import LatestMap, first_seen, regenerate

SENSOR = RangeSensor(range_m=8.0, fov_deg=360, rays=360)


def _floor():
    levels = np.full((30, 80), 255, dtype=np.uint8)  # 8 m x 3 m at 0.1 m, 1 m zones
    levels[0, :] = levels[-1, :] = 0
    return build_floor(OccupancyGrid(levels, resolution=0.1), FloorOptions(zone_size=1.0))


def _look(latest: LatestMap, truth: np.ndarray, t: float, x: float, y: float) -> None:
    rows, cols = latest.pixel(np.array([x]), np.array([y]))
    ranges = scan(truth, rows, cols, np.array([0.0]), 0.1, SENSOR, start=0.5)
    latest.fuse(t, np.array([x]), np.array([y]), np.array([0.0]), ranges, SENSOR, 0.5, 0.45)


def test_a_box_seen_closes_its_zone_and_is_forgotten_once_seen_gone() -> None:
    floor = _floor()
    latest = LatestMap(floor, forget_after=30.0)
    truth = ~floor.grid.free_mask()
    box = truth.copy()
    r0, c0 = floor.zones.row0, floor.zones.col0
    box[r0 + 4 : r0 + 7, c0 + 54 : c0 + 57] = True  # in zone (0, 5)
    _look(latest, box, 1.0, 1.5, -0.5)
    graph = regenerate(latest, 1.0)
    closed = np.argwhere(floor.graph.free & ~graph.free).tolist()
    assert closed == [[0, 5]]
    assert first_seen(latest, (0, 5), 1.0) == 1.0
    _look(latest, truth, 2.0, 1.5, -0.5)  # the box is gone and the beams pass
    assert regenerate(latest, 2.0).free.sum() == floor.graph.free.sum()


def test_what_is_not_seen_again_is_forgotten_after_a_while() -> None:
    floor = _floor()
    latest = LatestMap(floor, forget_after=5.0)
    box = ~floor.grid.free_mask()
    r0, c0 = floor.zones.row0, floor.zones.col0
    box[r0 + 4 : r0 + 7, c0 + 54 : c0 + 57] = True
    _look(latest, box, 1.0, 1.5, -0.5)
    assert not regenerate(latest, 5.0).free[0, 5]
    assert regenerate(latest, 6.5).free[0, 5]


def test_another_agv_in_view_closes_nothing() -> None:
    floor = _floor()
    latest = LatestMap(floor)
    truth = ~floor.grid.free_mask()
    rows, cols = latest.pixel(np.array([1.5, 5.5]), np.array([-1.5, -1.5]))
    body = truth.copy()
    rr, cc = np.mgrid[0 : truth.shape[0], 0 : truth.shape[1]]
    body |= (rr + 0.5 - rows[1]) ** 2 + (cc + 0.5 - cols[1]) ** 2 <= 4.5**2
    ranges = scan(body, rows[:1], cols[:1], np.array([0.0]), 0.1, SENSOR, start=0.5)
    assert np.isfinite(ranges).sum() > 10  # it does see the other AGV ...
    x, y = np.array([1.5, 5.5]), np.array([-1.5, -1.5])
    both = np.vstack([ranges, np.full_like(ranges, np.inf)])
    latest.fuse(1.0, x, y, np.zeros(2), both, SENSOR, 0.5, 0.45)
    assert regenerate(latest, 1.0).free.sum() == floor.graph.free.sum()  # ... but closes nothing
