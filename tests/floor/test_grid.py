import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from agvtwin.floor.domain import PixelState, Pose
from agvtwin.floor.grid import OccupancyGrid, classify

coords = st.floats(-1e4, 1e4, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(coords, coords, st.floats(-math.pi, math.pi), st.floats(0.01, 1.0), coords, coords)
def test_pixel_and_world_coordinates_invert_each_other(
    ox: float, oy: float, yaw: float, res: float, r: float, c: float
) -> None:
    grid = OccupancyGrid(np.zeros((7, 9), dtype=np.uint8), resolution=res, origin=Pose(ox, oy, yaw))
    x, y = grid.pixel_to_world(r, c)
    r2, c2 = grid.world_to_pixel(x, y)
    assert math.isclose(float(r2), r, abs_tol=1e-6) and math.isclose(float(c2), c, abs_tol=1e-6)


def test_pixel_centres_lie_half_a_pixel_inside() -> None:
    grid = OccupancyGrid(np.zeros((4, 6), dtype=np.uint8), resolution=0.5, origin=Pose(1.0, 2.0))
    x, y = grid.pixel_to_world(3.5, 0.5)  # centre of the lower-left pixel
    assert (float(x), float(y)) == (1.25, 2.25)
    r, c = grid.world_to_pixel(1.25, 2.25)
    assert (float(r), float(c)) == (3.5, 0.5)


def test_cut_levels_themselves_are_free_and_occupied() -> None:
    levels = np.array([[206, 205, 90, 89]], dtype=np.uint8)
    states = classify(levels, free_min=206, occupied_max=89).tolist()
    assert states == [
        [PixelState.FREE, PixelState.UNKNOWN, PixelState.UNKNOWN, PixelState.OCCUPIED]
    ]


def test_unknown_level_reads_as_unknown() -> None:
    grid = OccupancyGrid(np.zeros((1, 1), dtype=np.uint8), free_min=206, occupied_max=89)
    assert grid.free_min > grid.unknown_level > grid.occupied_max
    tight = OccupancyGrid(np.zeros((1, 1), dtype=np.uint8), free_min=100, occupied_max=99)
    assert tight.unknown_level <= tight.occupied_max  # no unknown level: reads as occupied
