"""The range sensor: beams end on the first occupied cell, within range and the map."""

import math

import numpy as np
import pytest

from agvtwin.errors import ParameterError
from agvtwin.physical.sensor import RangeSensor, pixel_of, scan


def _room() -> np.ndarray:
    grid = np.zeros((40, 40), dtype=bool)  # 0.1 m cells: a 4 m square room with walls
    grid[0, :] = grid[-1, :] = grid[:, 0] = grid[:, -1] = True
    return grid


def test_a_beam_ends_on_the_first_wall_it_meets() -> None:
    sensor = RangeSensor(range_m=10.0, fov_deg=360, rays=4)  # beams W, S, E, N
    ranges = scan(_room(), np.array([20.0]), np.array([10.0]), np.array([0.0]), 0.1, sensor)
    # at column 10 of 40 (1.0 m from the left edge): east wall 2.9 m away, west 0.9 m
    west, south, east, north = ranges[0]
    assert east == pytest.approx(2.95, abs=0.06) and west == pytest.approx(0.95, abs=0.06)
    assert north == pytest.approx(south, abs=0.06)


def test_nothing_within_range_gives_no_return() -> None:
    sensor = RangeSensor(range_m=1.0, fov_deg=10, rays=3)
    ranges = scan(_room(), np.array([20.0]), np.array([20.0]), np.array([0.0]), 0.1, sensor)
    assert np.all(np.isinf(ranges))


def test_beams_start_outside_the_agvs_own_body() -> None:
    grid = _room()
    grid[18:23, 18:23] = True  # the AGV's own body, drawn into the true floor
    sensor = RangeSensor(range_m=10.0, fov_deg=360, rays=8)
    blind = scan(grid, np.array([20.5]), np.array([20.5]), np.array([0.0]), 0.1, sensor)
    seeing = scan(grid, np.array([20.5]), np.array([20.5]), np.array([0.0]), 0.1, sensor, 0.4)
    assert blind.max() < 0.4 and seeing.min() > 1.0


def test_heading_turns_the_field_of_view() -> None:
    grid = _room()
    grid[10, 20] = True  # a post north of the scanner (rows grow downwards)
    sensor = RangeSensor(range_m=5.0, fov_deg=20, rays=5)
    north = scan(grid, np.array([20.5]), np.array([20.5]), np.array([math.pi / 2]), 0.1, sensor)
    east = scan(grid, np.array([20.5]), np.array([20.5]), np.array([0.0]), 0.1, sensor)
    assert north[0, 2] == pytest.approx(1.0, abs=0.06) and east[0, 2] > 1.5


def test_grid_frame_points_map_to_pixels_of_the_zone_grid() -> None:
    rows, cols = pixel_of(np.array([1.0]), np.array([-2.0]), 5.0, 3.0, 0.5)
    assert (rows[0], cols[0]) == (9.0, 5.0)


@pytest.mark.parametrize("kwargs", [{"range_m": 0}, {"fov_deg": 400}, {"rays": 0}, {"period": 0}])
def test_bad_sensor_parameters_are_refused(kwargs) -> None:
    with pytest.raises(ParameterError):
        RangeSensor(**kwargs)
