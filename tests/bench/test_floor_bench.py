"""The floor benchmark runs and reports its figures (its timings are not asserted: see README)."""

import json

import numpy as np

from agvtwin.bench.floor import synthetic_warehouse
from tests.cli.test_floor_cli import run
from tests.conftest import SHARED


def test_bench_floor_writes_one_row_per_map(monkeypatch, capsys, tmp_path) -> None:
    out = tmp_path / "bench.json"
    aws = SHARED / "maps/aws_small_warehouse/002/map.yaml"
    code, text, _ = run(
        monkeypatch,
        capsys,
        "bench",
        "floor",
        "--size",
        "400",
        "--repeat",
        "1",
        "--aws-map",
        str(aws),
        "--out",
        str(out),
    )
    assert code == 0 and "total / raw" in text
    doc = json.loads(out.read_text())
    assert doc["machine"]["cores"] >= 1
    names = [r["name"] for r in doc["results"]]
    assert names == ["aws_small_warehouse/002", "synthetic 400x400"]
    synthetic = doc["results"][1]
    # 400 px at 0.05 m in 0.5 m zones: a 40 x 40 lattice, cropped to the hall inside the walls
    assert 30 * 30 <= synthetic["zones"] < 40 * 40 and synthetic["zone_size"] == 0.5
    assert 0 < synthetic["zones_free"] < synthetic["zones"]
    for row in doc["results"]:
        assert row["total_ms"] > 0 and row["ratio"] > 0


def test_bench_floor_writes_csv(monkeypatch, capsys, tmp_path) -> None:
    out = tmp_path / "bench.csv"
    code, _, _ = run(
        monkeypatch,
        capsys,
        "bench",
        "floor",
        "--size",
        "200",
        "--repeat",
        "1",
        "--aws-map",
        str(tmp_path / "none.yaml"),
        "--out",
        str(out),
    )
    assert code == 0
    lines = out.read_text().splitlines()
    assert lines[0].startswith("name,pixels,") and len(lines) == 2


def test_synthetic_warehouse_has_free_aisles_and_an_unknown_margin() -> None:
    image = synthetic_warehouse(800)
    assert set(np.unique(image).tolist()) == {0, 205, 254}
    assert image[0, 0] == 205 and image[:, 0].tolist() == [205] * 800  # unknown margin
    assert (image == 254).mean() > 0.5
    rack_rows = np.flatnonzero((image == 0).sum(axis=1) > 400)  # rows crossing long racks
    assert rack_rows.size > 0
