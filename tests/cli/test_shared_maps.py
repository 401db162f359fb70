"""``agvtwin floor`` on every real map in ../shared: the ROS maps and the MovingAI benchmark."""

import json
from pathlib import Path

import numpy as np
import pytest

from agvtwin.floor.movingai import read_movingai_map
from tests.cli.test_floor_cli import run
from tests.conftest import SHARED

ROS_MAPS = sorted((SHARED / "maps").glob("*/*/map.yaml"))
MOVINGAI_MAPS = sorted((SHARED / "benchmarks/movingai/maps").glob("*.map"))


def test_shared_maps_are_there() -> None:
    assert len(ROS_MAPS) == 2 and len(MOVINGAI_MAPS) == 33


@pytest.mark.parametrize("path", ROS_MAPS, ids=lambda p: p.parent.name)
@pytest.mark.parametrize("align", [False, True])
def test_ros_map_gives_one_connected_floor(monkeypatch, capsys, path: Path, align: bool) -> None:
    code, out, _ = run(
        monkeypatch, capsys, "floor", str(path), *(["--align"] if align else []), "--json"
    )
    assert code == 0
    doc = json.loads(out)
    assert doc["zones_free"] > 100 and doc["components"] == 1
    assert doc["edges"] >= doc["zones_free"] - 1


@pytest.mark.parametrize("path", MOVINGAI_MAPS, ids=lambda p: p.stem)
def test_movingai_map_keeps_one_zone_per_cell(monkeypatch, capsys, tmp_path, path: Path) -> None:
    out_map = tmp_path / "zones.map"
    code, out, _ = run(
        monkeypatch, capsys, "floor", str(path), "--align", "--json", "--out", str(out_map)
    )
    assert code == 0
    doc = json.loads(out)
    cells = read_movingai_map(path).free_mask()
    assert (doc["rows"], doc["cols"]) == cells.shape
    assert doc["zones_free"] == int(cells.sum())
    assert doc["angle_deg"] == 0.0
    assert np.array_equal(read_movingai_map(out_map).free_mask(), cells)
