"""``agvtwin experiment`` from the command line: a small study run, then resumed."""

import yaml

from tests.cli.test_floor_cli import run
from tests.study.test_study import SMALL


def test_experiment_runs_a_study_writes_its_table_and_report_and_resumes(
    monkeypatch, capsys, tmp_path
) -> None:
    study = tmp_path / "small.yaml"
    study.write_text(yaml.safe_dump({**SMALL, "planners": ["epibt"]}))
    out = tmp_path / "out"
    code, text, err = run(monkeypatch, capsys, "experiment", str(study), "--out", str(out),
                          "--workers", "2")  # fmt: skip
    assert code == 0, err
    assert "2 runs on 2 local processes" in text and "2 runs this time (0 failed)" in text
    assert (out / "runs.csv").is_file() and (out / "report.md").is_file()
    code, text, _ = run(monkeypatch, capsys, "experiment", str(study), "--out", str(out))
    assert code == 0 and "resuming: 2 runs done before are kept" in text
    assert "0 runs this time" in text


def test_a_study_file_with_an_error_exits_2_naming_it(monkeypatch, capsys, tmp_path) -> None:
    study = tmp_path / "bad.yaml"
    study.write_text(yaml.safe_dump({**SMALL, "agvs": [2, -1]}))
    code, _, err = run(monkeypatch, capsys, "experiment", str(study), "--out", str(tmp_path))
    assert code == 2 and "agvs[1]" in err and str(study) in err and "Traceback" not in err
