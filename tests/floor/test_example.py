from pathlib import Path

import numpy as np
import yaml

from agvtwin.floor.example import example_map_path, stations, write_example
from agvtwin.floor.model import load_floor


def test_shipped_example_is_what_the_module_draws(tmp_path: Path) -> None:
    write_example(tmp_path)
    shipped = example_map_path().parent
    for name in ("map.pgm", "map.yaml", "stations.yaml"):
        assert (tmp_path / name).read_bytes() == (shipped / name).read_bytes(), name


def test_example_floor_is_one_connected_hall_of_whole_zones() -> None:
    model = load_floor(example_map_path())
    assert model.graph.shape == (24, 40)
    assert model.components.count == 1
    assert model.zones.geometry.corner.x == 0.0 and model.zones.geometry.corner.y == 24.0


def test_every_station_stands_on_a_free_zone() -> None:
    graph = load_floor(example_map_path()).graph
    for s in stations():
        zone = graph.zone_at(s.x, s.y)
        assert zone is not None and graph.is_free(zone), s.name


def test_chargers_are_at_the_ends_of_dead_end_alcoves() -> None:
    graph = load_floor(example_map_path()).graph
    chargers = [s for s in stations() if s.kind == "charger"]
    assert len(chargers) == 3
    for s in chargers:
        zone = graph.zone_at(s.x, s.y)
        assert zone is not None and len(graph.neighbours(zone)) == 1, s.name


def test_a_one_zone_wide_corridor_joins_the_two_halls() -> None:
    free = load_floor(example_map_path()).graph.free
    corridor = free[19, 25:28]
    assert corridor.all() and not free[18, 25:28].any() and not free[20, 25:28].any()


def test_stations_file_lists_all_stations() -> None:
    listed = yaml.safe_load((example_map_path().parent / "stations.yaml").read_text())
    assert [s["name"] for s in listed["stations"]] == [s.name for s in stations()]
    kinds = {s.kind for s in stations()}
    assert kinds == {"workstation", "charger", "dock", "storage"}
    assert np.isfinite([s.x for s in stations()]).all()
