import math
from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage

from agvtwin.floor.align import dominant_angle, rotate_grid
from agvtwin.floor.domain import Pose
from agvtwin.floor.grid import OccupancyGrid
from agvtwin.floor.model import FloorOptions, build_floor, load_floor
from tests.conftest import FREE, OCCUPIED, UNKNOWN


def _rooms(angle_deg: float) -> OccupancyGrid:
    """A 10 m x 6 m hall with a wall and aisles, drawn square then turned by angle_deg."""
    image = np.full((400, 500), UNKNOWN, dtype=np.uint8)
    image[90:310, 40:460] = OCCUPIED
    image[100:300, 50:450] = FREE
    image[150:160, 100:400] = OCCUPIED
    image[240:250, 100:400] = OCCUPIED
    turned = ndimage.rotate(image, angle_deg, reshape=False, order=0, cval=UNKNOWN)
    return OccupancyGrid(
        turned.astype(np.uint8),
        free_min=206,
        occupied_max=89,
        resolution=0.05,
        origin=Pose(2.0, -1.0, 0.0),
    )


@pytest.mark.parametrize("angle", [3.0, -2.5, 7.25, 20.0, 0.0])
def test_dominant_angle_finds_the_turn_of_the_walls(angle: float) -> None:
    # ndimage.rotate turns the picture counter-clockwise as seen on screen, i.e. in the map frame
    assert math.degrees(dominant_angle(_rooms(angle))) == pytest.approx(angle, abs=0.1)


def test_map_without_walls_has_angle_zero() -> None:
    grid = OccupancyGrid(np.full((20, 20), FREE, dtype=np.uint8), resolution=0.1)
    assert dominant_angle(grid) == 0.0


def test_rotation_keeps_world_coordinates() -> None:
    grid = _rooms(0.0)
    theta = math.radians(17.0)
    turned = rotate_grid(grid, theta)
    # The centre of pixel (120, 80) of the old map lies in the same place in the new one.
    x, y = grid.pixel_to_world(np.float64(120.5), np.float64(80.5))
    r, c = turned.world_to_pixel(x, y)
    assert turned.levels[int(r), int(c)] == grid.levels[120, 80]
    assert turned.origin.yaw == pytest.approx(theta)
    # The whole old image fits: the new one is larger and the outside is not free.
    assert turned.height > grid.height and turned.width > grid.width
    assert turned.levels[0, 0] < turned.free_min


def test_aligning_a_turned_hall_recovers_most_of_its_whole_zones() -> None:
    square = build_floor(_rooms(0.0), FloorOptions(zone_size=0.5))
    turned = _rooms(4.0)
    plain = build_floor(turned, FloorOptions(zone_size=0.5))
    aligned = build_floor(turned, FloorOptions(zone_size=0.5, align=True))
    assert aligned.angle_deg == pytest.approx(4.0, abs=0.1)
    # Resampling twice (the test's turn, then ours) leaves walls one pixel jagged, which costs
    # some zones along them; aligned still keeps far more whole zones than the plain grid.
    assert plain.graph.n_free < 0.87 * square.graph.n_free
    assert aligned.graph.n_free > 0.9 * square.graph.n_free


def test_aws_warehouse_map_aligns_and_gains_free_zones(shared: Path) -> None:
    path = shared / "maps/aws_small_warehouse/002/map.yaml"
    plain = load_floor(path)
    aligned = load_floor(path, FloorOptions(align=True))
    assert -3.0 < aligned.angle_deg < -2.0
    assert aligned.graph.n_free > plain.graph.n_free * 1.1
    assert aligned.components.count == 1
