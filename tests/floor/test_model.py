import math

import numpy as np
import pytest

from agvtwin.errors import ParameterError
from agvtwin.floor.diff import diff_graphs
from agvtwin.floor.example import example_map_path
from agvtwin.floor.grid import OccupancyGrid
from agvtwin.floor.model import FloorOptions, build_floor, load_floor, rebuild_floor
from agvtwin.floor.readers import read_map
from tests.conftest import OCCUPIED


def _drop_pallet(grid: OccupancyGrid, x: float, y: float, side: float = 0.8) -> OccupancyGrid:
    """The same map with a square pallet (side in metres) centred on a world point."""
    r, c = grid.world_to_pixel(x, y)
    half = round(side / grid.resolution / 2)
    levels = grid.levels.copy()
    levels[int(r) - half : int(r) + half, int(c) - half : int(c) + half] = OCCUPIED
    return grid.with_levels(levels)


def test_rebuild_on_the_same_map_changes_nothing() -> None:
    model = load_floor(example_map_path())
    again = rebuild_floor(read_map(example_map_path()), model)
    assert diff_graphs(model.graph, again.graph).empty


def test_a_dropped_pallet_blocks_exactly_its_zone() -> None:
    grid = read_map(example_map_path())
    model = build_floor(grid)
    newer = rebuild_floor(_drop_pallet(grid, 33.5, 10.5), model)
    d = diff_graphs(model.graph, newer.graph)
    assert [model.graph.zone(int(z)) for z in d.blocked] == [(13, 33)]
    assert len(d.edges_removed) == 4 and d.unblocked.size == 0
    # and taking it away again restores the graph
    assert diff_graphs(model.graph, rebuild_floor(grid, newer).graph).empty


def test_rebuild_of_an_aligned_map_keeps_its_rotation(shared) -> None:
    path = shared / "maps/aws_small_warehouse/002/map.yaml"
    model = load_floor(path, FloorOptions(align=True))
    centre = model.graph.centre(model.graph.index(9, 10))
    assert model.graph.free[9, 10]
    newer = rebuild_floor(_drop_pallet(read_map(path), *centre, side=0.5), model)
    d = diff_graphs(model.graph, newer.graph)
    assert [model.graph.zone(int(z)) for z in d.blocked] == [(9, 10)]
    assert newer.angle_deg == model.angle_deg


def test_rebuild_refuses_a_map_of_another_resolution() -> None:
    grid = read_map(example_map_path())
    model = build_floor(grid)
    coarse = OccupancyGrid(
        grid.levels[::2, ::2].copy(),
        grid.free_min,
        grid.occupied_max,
        grid.resolution * 2,
        grid.origin,
    )
    with pytest.raises(ParameterError, match="resolution"):
        rebuild_floor(coarse, model)


def test_summary_reports_the_applied_rotation() -> None:
    model = build_floor(read_map(example_map_path()), FloorOptions(align=True))
    assert model.summary()["angle_deg"] == 0.0
    assert math.isclose(model.summary()["zone_size"], 1.0)
    assert np.array_equal(model.graph.free, model.zones.free)


def test_align_never_turns_a_movingai_map(tmp_path) -> None:
    size = 64
    rows = []
    for r in range(size):  # walls two cells thick at 45 degrees
        rows.append("".join("@" if (r + c) % 16 in (0, 1) else "." for c in range(size)))
    (tmp_path / "diag.map").write_text(
        f"type octile\nheight {size}\nwidth {size}\nmap\n" + "\n".join(rows) + "\n"
    )
    model = load_floor(tmp_path / "diag.map", FloorOptions(align=True))
    assert model.angle_deg == 0.0 and model.graph.shape == (size, size)


def test_options_are_checked_before_the_map_is_aligned() -> None:
    grid = read_map(example_map_path())
    for options, message in [
        (FloorOptions(align=True, free_fraction=2.0), "free fraction"),
        (FloorOptions(align=True, wait=-1.0), "wait parameter"),
        (FloorOptions(align=True, zone_size=100.0), "larger than the whole map"),
    ]:
        with pytest.raises(ParameterError, match=message):
            build_floor(grid, options)
