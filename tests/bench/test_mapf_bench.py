"""The MAPF benchmark runs and summarises (timings are not asserted)."""

import json

from agvtwin.bench.mapf import Run, summarise
from tests.cli.test_floor_cli import run


def test_bench_mapf_writes_every_run(monkeypatch, capsys, tmp_path) -> None:
    out = tmp_path / "mapf.json"
    code, text, _ = run(
        monkeypatch,
        capsys,
        "bench",
        "mapf",
        "--suite",
        "smoke",
        "--planners",
        "pibt,paper",
        "--time-limit",
        "1",
        "--out",
        str(out),
    )
    assert code == 0 and "SoC / LB" in text
    runs = json.loads(out.read_text())["results"]
    assert [r["planner"] for r in runs] == ["pibt", "paper"]
    assert runs[0]["solved"] and runs[0]["agents"] == 20 and runs[0]["error"] == ""
    assert runs[0]["soc_lb"] == runs[1]["soc_lb"] > 0


def test_summary_counts_success_and_deadlocks() -> None:
    runs = [
        Run("paper", "m", "s1", 10, False, True, 0.1, 0.1, 0, 50, 0, 10),
        Run("paper", "m", "s2", 10, True, False, 0.2, 0.2, 60, 50, 12, 10),
    ]
    (row,) = summarise(runs)
    assert (row.success, row.deadlock_share, row.soc_ratio, row.makespan_ratio) == (
        0.5,
        0.5,
        1.2,
        1.2,
    )


def test_bad_bench_options_are_refused(monkeypatch, capsys) -> None:
    for args, message in [
        (["--suite", "huge"], "unknown suite"),
        (["--planners", "magic"], "unknown planner"),
    ]:
        code, _, err = run(monkeypatch, capsys, "bench", "mapf", *args)
        assert code == 2 and message in err
