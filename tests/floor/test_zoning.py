import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from agvtwin.errors import EmptyFloorError, ParameterError
from agvtwin.floor.domain import Pose
from agvtwin.floor.grid import OccupancyGrid
from agvtwin.floor.readers import read_map
from agvtwin.floor.rosmap import read_ros_map
from agvtwin.floor.zoning import best_phase, block_reduce, zone_grid, zone_pixels
from tests.conftest import FREE, OCCUPIED, UNKNOWN, write_ros_map, zones_image


def _grid(image: np.ndarray, resolution: float = 0.1) -> OccupancyGrid:
    return OccupancyGrid(image, free_min=206, occupied_max=89, resolution=resolution)


def test_three_by_three_floor_with_occupied_centre() -> None:
    zones = zone_grid(_grid(zones_image(["...", ".#.", "..."])), zone_size=1.0)
    assert zones.free.tolist() == [[True, True, True], [True, False, True], [True, True, True]]
    assert zones.zone_px == 10


def test_obstacle_straddling_a_border_blocks_both_zones() -> None:
    image = zones_image(["...", "...", "..."])
    image[12:16, 8:13] = OCCUPIED  # a 0.5 m box across the border of zones (1, 0) and (1, 1)
    zones = zone_grid(_grid(image), zone_size=1.0)
    assert zones.free.tolist() == [[True, True, True], [False, False, True], [True, True, True]]


def test_l_shaped_floor_is_covered_by_its_bounding_rectangle() -> None:
    image = zones_image(["?????", "?#...", "?#.##", "?#.##", "?????"])
    zones = zone_grid(_grid(image), zone_size=1.0)
    # The free zones span rows 1-3 and columns 2-4; outside the L counts as occupied.
    assert zones.free.tolist() == [[True, True, True], [True, False, False], [True, False, False]]
    assert (zones.row0, zones.col0) == (10, 20)


def test_unknown_pixels_count_as_occupied() -> None:
    image = zones_image(["..", ".."])
    image[3, 3] = UNKNOWN
    zones = zone_grid(_grid(image), zone_size=1.0)
    assert zones.free.tolist() == [[False, True], [True, True]]


def test_free_fraction_lets_partly_blocked_zones_be_free() -> None:
    image = zones_image(["..", ".."])
    image[0:3, 0:10] = OCCUPIED  # 30 % of zone (0, 0)
    assert not zone_grid(_grid(image), 1.0, free_fraction=1.0).free[0, 0]
    assert zone_grid(_grid(image), 1.0, free_fraction=0.7).free[0, 0]
    assert not zone_grid(_grid(image), 1.0, free_fraction=0.71).free[0, 0]


def test_partial_zone_at_the_image_edge_is_not_wholly_free() -> None:
    image = np.full((25, 25), FREE, dtype=np.uint8)  # 2.5 x 2.5 zones
    zones = zone_grid(_grid(image), 1.0, crop=False)
    assert zones.free.tolist() == [[True, True, False], [True, True, False], [False, False, False]]
    half = zone_grid(_grid(image), 1.0, free_fraction=0.5, crop=False).free
    assert half.tolist() == [[True, True, True], [True, True, True], [True, True, False]]


def test_phase_shifts_the_lattice() -> None:
    image = np.full((30, 30), OCCUPIED, dtype=np.uint8)
    image[5:25, 5:25] = FREE  # a 2 m room whose walls are half a zone off the lattice
    assert zone_grid(_grid(image), 1.0).free.sum() == 1
    assert best_phase(_grid(image), 10) == (5, 5)
    zones = zone_grid(_grid(image), 1.0, phase=(5, 5))
    assert zones.free.tolist() == [[True, True], [True, True]]
    assert (zones.row0, zones.col0) == (5, 5)


def test_zone_size_is_rounded_to_whole_pixels() -> None:
    assert zone_pixels(1.0, 0.05) == 20
    assert zone_pixels(0.5, 0.03) == 17
    with pytest.raises(ParameterError, match="smaller than one pixel"):
        zone_pixels(0.01, 0.05)
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ParameterError, match="positive"):
            zone_pixels(bad, 0.05)


def test_floor_without_a_free_zone_raises() -> None:
    image = zones_image(["#.", ".#"])
    image[::7, ::7] = OCCUPIED
    with pytest.raises(EmptyFloorError, match="no free zone"):
        zone_grid(_grid(image), 1.0)


def test_bad_free_fraction_and_phase_raise() -> None:
    grid = _grid(zones_image([".."]))
    with pytest.raises(ParameterError, match="free fraction"):
        zone_grid(grid, 1.0, free_fraction=0.0)
    with pytest.raises(ParameterError, match="phase"):
        zone_grid(grid, 1.0, phase=(10, 0))


def test_block_reduce_matches_a_plain_reshape() -> None:
    rng = np.random.default_rng(1)
    image = rng.integers(0, 256, size=(7 * 130, 5 * 7), dtype=np.uint8)
    expected = image.reshape(130, 7, 5, 7).min(axis=(1, 3))
    assert np.array_equal(block_reduce(image, 7, np.minimum), expected)
    counts = block_reduce((image > 100).astype(np.uint8), 7, np.add, dtype=np.uint32)
    assert np.array_equal(counts, (image > 100).reshape(130, 7, 5, 7).sum(axis=(1, 3)))


def test_zone_centres_are_in_world_coordinates(tmp_path: Path) -> None:
    path = write_ros_map(tmp_path, zones_image(["#####", "#...#", "#####"]), resolution=0.1)
    (tmp_path / "map.yaml").write_text(
        (tmp_path / "map.yaml").read_text().replace("[0.0, 0.0, 0.0]", "[10.0, 20.0, 0.0]")
    )
    zones = zone_grid(read_ros_map(path), 1.0)
    assert zones.free.shape == (1, 3)
    x, y = zones.geometry.centres(np.array([0, 0]), np.array([0, 2]))
    assert np.allclose(x, [11.5, 13.5]) and np.allclose(y, [21.5, 21.5])
    a, b = zones.geometry.locate(np.array([11.2, 13.9]), np.array([21.1, 21.9]))
    assert a.tolist() == [0, 0] and b.tolist() == [0, 2]


def test_yaw_of_the_origin_turns_the_zone_frame() -> None:
    grid = OccupancyGrid(
        zones_image(["..", ".."]),
        free_min=206,
        occupied_max=89,
        resolution=0.1,
        origin=Pose(0.0, 0.0, np.pi / 2),
    )
    zones = zone_grid(grid, 1.0)
    x, y = zones.geometry.centres(np.array([1]), np.array([0]))  # lower-left zone
    assert np.allclose([x[0], y[0]], [-0.5, 0.5])


def test_movingai_map_keeps_its_cells_as_zones(shared: Path) -> None:
    grid = read_map(shared / "benchmarks/movingai/maps/random-32-32-20.map")
    zones = zone_grid(grid, 1.0)
    assert zones.free.shape == (32, 32)
    assert np.array_equal(zones.free, grid.free_mask())


def test_phase_and_free_fraction_together() -> None:
    image = np.full((30, 30), OCCUPIED, dtype=np.uint8)
    image[5:25, 5:25] = FREE
    image[5:8, 5:15] = OCCUPIED  # 30 % of the zone at the room's top-left
    zones = zone_grid(_grid(image), 1.0, free_fraction=0.7, phase=(5, 5))
    assert zones.free.tolist() == [[True, True], [True, True]]
    assert not zone_grid(_grid(image), 1.0, free_fraction=0.71, phase=(5, 5)).free[0, 0]


def test_a_tiny_free_fraction_still_needs_one_free_pixel() -> None:
    image = zones_image([".#"])
    zones = zone_grid(_grid(image), 1.0, free_fraction=1e-12, crop=False)
    assert zones.free.tolist() == [[True, False]]


def test_zone_larger_than_the_map_raises() -> None:
    with pytest.raises(ParameterError, match="larger than the whole map"):
        zone_grid(_grid(zones_image(["..", ".."])), zone_size=5.0)


def _naive_zones(free: np.ndarray, k: int, phase: tuple[int, int], fraction: float) -> np.ndarray:
    """Zones by the definition, pixel by pixel: the reference for the fast reductions."""
    h, w = free.shape
    starts_r = ([phase[0] - k] if phase[0] else []) + list(range(phase[0], h, k))
    starts_c = ([phase[1] - k] if phase[1] else []) + list(range(phase[1], w, k))
    out = np.zeros((len(starts_r), len(starts_c)), dtype=bool)
    for i, r in enumerate(starts_r):
        for j, c in enumerate(starts_c):
            count = sum(
                1
                for y in range(r, r + k)
                for x in range(c, c + k)
                if 0 <= y < h and 0 <= x < w and free[y, x]
            )
            out[i, j] = count >= max(1, math.ceil(fraction * k * k - 1e-9))
    return out


@settings(max_examples=150, deadline=None)
@given(
    arrays(np.bool_, st.tuples(st.integers(1, 23), st.integers(1, 23))),
    st.integers(1, 6),
    st.data(),
    st.sampled_from([1.0, 0.5, 0.25]),
)
def test_zoning_matches_the_definition(free, k, data, fraction) -> None:
    if k > max(free.shape):
        return
    phase = (data.draw(st.integers(0, k - 1)), data.draw(st.integers(0, k - 1)))
    grid = OccupancyGrid(np.where(free, FREE, OCCUPIED).astype(np.uint8), 206, 89, 0.1)
    expected = _naive_zones(free, k, phase, fraction)
    if not expected.any():
        with pytest.raises(EmptyFloorError):
            zone_grid(grid, k * 0.1, fraction, crop=False, phase=phase)
        return
    zones = zone_grid(grid, k * 0.1, fraction, crop=False, phase=phase)
    assert np.array_equal(zones.free, expected)


@settings(max_examples=60, deadline=None)
@given(arrays(np.bool_, st.tuples(st.integers(4, 30), st.integers(4, 30))), st.integers(2, 4))
def test_best_phase_gives_the_most_whole_zones(free, k) -> None:
    grid = OccupancyGrid(np.where(free, FREE, OCCUPIED).astype(np.uint8), 206, 89, 0.1)

    def whole(phase: tuple[int, int]) -> int:
        return int(_naive_zones(free, k, phase, 1.0).sum())

    counts = {(r, c): whole((r, c)) for r in range(k) for c in range(k)}
    chosen = best_phase(grid, k)
    assert counts[chosen] == max(counts.values())
