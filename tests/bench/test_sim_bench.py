"""``agvtwin bench sim`` runs both parts and reports real-time factors (no speed asserted)."""

import json

from agvtwin.bench.sim import generated_floor
from agvtwin.floor.components import components
from tests.cli.test_floor_cli import run


def test_the_generated_floor_is_a_connected_warehouse_of_aisles() -> None:
    graph = generated_floor()
    assert graph.shape == (200, 200) and 0.5 < graph.free.mean() < 0.8
    assert components(graph.free).sizes.size == 1


def test_bench_sim_reports_the_physical_layer_and_the_whole_stack(
    monkeypatch, capsys, tmp_path
) -> None:
    out = tmp_path / "sim.json"
    code, text, _ = run(
        monkeypatch, capsys, "bench", "sim", "--agvs", "3", "--duration", "5", "--out", str(out)
    )
    assert code == 0 and "x real time" in text
    rows = json.loads(out.read_text())["results"]
    assert [r["part"] for r in rows] == ["physical layer", "whole stack"]
    assert all(r["real_time_factor"] > 0 and r["agvs"] == 3 for r in rows)
    assert rows[1]["collisions"] == 0
