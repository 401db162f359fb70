"""What-if studies: study files checked with clear messages, the matrix expanded, runs on a
process pool and on a Dask LocalCluster giving the same rows, a failed run recorded while the
study goes on, an interrupted study resumed without repeating a run, and the report."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest
import yaml

from agvtwin.sim.scenario import find_scenario, load_scenario
from agvtwin.study.execute import RESULTS, Progress, execute, read_results, write_tables
from agvtwin.study.report import fleet_for, summarise, write_report
from agvtwin.study.run import with_settings
from agvtwin.study.spec import Run, StudyError, expand, load_study
from tests.conftest import strict_json

SMALL = {
    "name": "small",
    "scenarios": ["example-factory"],
    "planners": ["paper", "epibt"],
    "agvs": [2, 3],
    "parameters": {"mission_rate": [20.0]},
    "seeds": [0],
    "duration": 60,
    "soc_every": 20,
    "target_throughput": 60,
}
"""Four short runs on the example factory (missions 20 times as often: something to do)."""

TIMING = ("wall_seconds", "plan_seconds")
"""The figures that are the machine's, not the run's."""


def _study(folder: Path, **changes: Any) -> Path:
    path = folder / "study.yaml"
    path.write_text(yaml.safe_dump({**SMALL, **changes}))
    return path


def _runs(folder: Path, **changes: Any) -> list[Run]:
    path = _study(folder, **changes)
    return expand(load_study(path), path.parent)


def _figures(rows: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    return {r["key"]: {k: v for k, v in r.items() if k not in TIMING} for r in rows}


def test_a_study_expands_to_every_combination_with_stable_names(tmp_path: Path) -> None:
    runs = _runs(tmp_path, seeds=[0, 1], parameters={"chargers": [1, 2], "wait": [1.0]})
    assert len(runs) == 2 * 2 * 2 * 2  # planners x chargers x agvs x seeds
    assert len({r.key for r in runs}) == len(runs)
    assert runs[0].key == "example-factory|paper|agvs=2|chargers=1|wait=1|seed=0|duration=60"
    assert [r.key for r in runs] == [r.key for r in _runs(tmp_path, seeds=[0, 1], parameters={
        "chargers": [1, 2], "wait": [1.0]})]  # fmt: skip


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"planners": ["dijkstra"]}, r"planners\[0\]"),
        ({"agvs": []}, "agvs"),
        ({"agvs": [0]}, r"agvs\[0\]"),
        ({"parameters": {"chargers": []}}, "at least one value"),
        ({"parameters": {"speed": [1.0]}}, "parameters.speed"),
        ({"scenarios": ["no-such-floor"]}, "no-such-floor"),
        ({"seeds": "zero"}, "seeds"),
    ],
)
def test_a_study_file_with_errors_gets_a_message_naming_them(
    tmp_path: Path, changes: dict[str, Any], message: str
) -> None:
    with pytest.raises(StudyError, match=message) as err:
        load_study(_study(tmp_path, **changes))
    assert str(tmp_path) in str(err.value) or "no-such-floor" in str(err.value)


def test_a_study_file_that_is_not_a_mapping_or_not_yaml_is_refused(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("- just\n- a list\n")
    with pytest.raises(StudyError, match="YAML mapping"):
        load_study(bad)
    bad.write_text("name: [unclosed\n")
    with pytest.raises(StudyError, match="not valid YAML"):
        load_study(bad)
    with pytest.raises(StudyError, match="cannot read"):
        load_study(tmp_path / "missing.yaml")


def test_a_runs_settings_change_its_scenario() -> None:
    scenario = load_scenario(find_scenario("example-factory"))
    settings = (("chargers", 1.0), ("mission_rate", 2.0), ("wait", 3.0), ("zone_size", 2.0))
    run = Run("example-factory", "", "epibt", 2, 0, None, settings)
    changed = with_settings(scenario, run)
    assert [s.name for s in changed.stations if s.kind == "charger"] == ["charger-1"]
    assert len(changed.stations) == len(scenario.stations) - 2
    row = scenario.missions.per_hour["dock-1"]
    assert changed.missions.per_hour["dock-1"] == {k: 2 * v for k, v in row.items()}
    assert changed.floor.wait == 3.0 and changed.floor.zone_size == 2.0
    with pytest.raises(StudyError, match="has 3 charger"):
        with_settings(scenario, Run("example-factory", "", "epibt", 2, 0, None, (("chargers", 4),)))


def test_a_study_on_the_pool_and_on_dask_yields_the_same_rows(tmp_path: Path) -> None:
    runs = _runs(tmp_path)
    pool = execute(runs, tmp_path / "pool", workers=2)
    dask = execute(runs, tmp_path / "dask", workers=2, dask="local")
    assert pool.done == dask.done == len(runs) and pool.failed == dask.failed == 0
    on_pool, on_dask = read_results(tmp_path / "pool"), read_results(tmp_path / "dask")
    assert _figures(on_pool) == _figures(on_dask)
    assert all(r["missions_completed"] > 0 for r in on_pool)  # the runs did something


def test_a_failed_run_is_recorded_and_the_study_goes_on(tmp_path: Path) -> None:
    runs = _runs(tmp_path, planners=["epibt"], parameters={"chargers": [1, 5]}, agvs=[2])
    state = execute(runs, tmp_path / "out", workers=1)
    assert state.done == 2 and state.failed == 1
    rows = {r["key"]: r for r in read_results(tmp_path / "out")}
    failed = rows[runs[1].key]
    assert "has 3 charger(s)" in failed["error"] and "Traceback" in failed["trace"]
    assert rows[runs[0].key]["error"] is None


def test_a_rows_number_that_is_not_finite_is_written_as_json_null(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import agvtwin.study.execute as study_execute

    runs = _runs(tmp_path)[:1]
    row = {"key": runs[0].key, "error": None, "mean_mission_seconds": math.inf, "soc": [math.nan]}
    monkeypatch.setattr(study_execute, "_on_pool", lambda left, workers: iter([row]))
    execute(runs, tmp_path / "out", workers=1)
    (line,) = (tmp_path / "out" / RESULTS).read_text().splitlines()
    assert strict_json(line) == {**row, "mean_mission_seconds": None, "soc": [None]}


def test_an_interrupted_study_resumes_without_repeating_finished_runs(tmp_path: Path) -> None:
    runs = _runs(tmp_path)
    out = tmp_path / "out"

    def stop_after_one(state: Progress, row: dict[str, Any] | None) -> None:
        if row is not None:
            raise KeyboardInterrupt  # Ctrl+C while the others run

    with pytest.raises(KeyboardInterrupt):
        execute(runs, out, workers=1, progress=stop_after_one)
    first = read_results(out)
    assert len(first) == 1
    with (out / RESULTS).open("a") as f:
        f.write('{"key": "cut off mid-line')  # a line the interruption cut short
    state = execute(runs, out, workers=2)
    assert state.skipped == 1 and state.done == len(runs) - 1
    keys = [r["key"] for r in read_results(out)]
    assert sorted(keys) == sorted(r.key for r in runs)  # each run once
    again = execute(runs, out, workers=2)
    assert again.done == 0 and again.skipped == len(runs)


def test_the_report_has_its_tables_plots_and_the_fleet_size_for_the_target(
    tmp_path: Path,
) -> None:
    path = _study(tmp_path)
    study = load_study(path)
    out = tmp_path / "out"
    execute(expand(study, path.parent), out, workers=2)
    rows = read_results(out)
    table = write_tables(out, rows)
    header = table.read_text().splitlines()[0].split(",")
    assert {"key", "planner", "agvs", "throughput_per_hour", "deadlocked"} <= set(header)
    assert "soc" not in header and "occupancy" not in header
    report = write_report(study, rows, out, "a test machine", 1.0).read_text()
    for picture in ("throughput", "mission-time", "deadlocks", "state-of-charge", "congestion"):
        assert (out / f"{picture}.png").stat().st_size > 1000
        assert f"({picture}.png)" in report
    points = summarise(rows)
    assert set(points) == {"example-factory, paper, mission_rate=20",
                           "example-factory, epibt, mission_rate=20"}  # fmt: skip
    assert "Fleet size for 60 missions per hour" in report
    for variant, ps in points.items():
        size = fleet_for(ps, 60.0)
        assert f"| {variant} | {size if size is not None else 'none measured'}" in report
    assert json.loads((out / RESULTS).read_text().splitlines()[0])["soc"][0][0] == 0.0
    beyond = study.model_copy(update={"target_throughput": 1e6})
    report = write_report(beyond, rows, out, "a test machine", 1.0).read_text()
    assert report.count("none measured (best ") == 2  # no fleet meets it: the best is named
