"""``agvtwin floor`` as a user runs it: figures on stdout, one-line errors with status 2."""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from agvtwin.cli import main
from agvtwin.floor.model import FloorModel
from tests.conftest import FREE, OCCUPIED, strict_json, write_ros_map, zones_image


def run(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], *args: str
) -> tuple[int, str, str]:
    """Run the CLI in-process; return (status, stdout, stderr)."""
    monkeypatch.setattr(sys, "argv", ["agvtwin", *args])
    monkeypatch.setenv("COLUMNS", "120")
    with pytest.raises(SystemExit) as exit_info:
        main()
    out, err = capsys.readouterr()
    code = exit_info.value.code
    return (code if isinstance(code, int) else 0), out, err


def test_json_prints_exactly_one_object_with_the_figures(monkeypatch, capsys) -> None:
    code, out, _ = run(monkeypatch, capsys, "floor", "--json")
    assert code == 0
    doc = json.loads(out)
    for key in ("rows", "cols", "zones_free", "edges", "components", "zone_size", "angle_deg"):
        assert key in doc
    assert (doc["rows"], doc["cols"], doc["components"]) == (24, 40, 1)


def test_summary_is_readable_and_lists_written_files(monkeypatch, capsys, tmp_path) -> None:
    outs = [tmp_path / f"f.{s}" for s in ("npz", "mtx", "graphml", "json", "map")]
    args = [arg for p in outs for arg in ("--out", str(p))]
    code, out, _ = run(monkeypatch, capsys, "floor", *args, "--png", str(tmp_path / "f.png"))
    assert code == 0
    assert "free zones" in out and "edges" in out
    for p in [*outs, tmp_path / "f.png"]:
        assert p.is_file() and p.stat().st_size > 0, p


def test_options_change_the_model(monkeypatch, capsys) -> None:
    _, out, _ = run(monkeypatch, capsys, "floor", "--zone-size", "0.5", "--wait", "3", "--json")
    doc = json.loads(out)
    assert (doc["rows"], doc["cols"], doc["zone_size"], doc["wait"]) == (48, 80, 0.5, 3.0)


def test_largest_component_keeps_one_part(monkeypatch, capsys, tmp_path) -> None:
    path = write_ros_map(tmp_path, zones_image(["..#...", "..#..."]))
    _, out, _ = run(monkeypatch, capsys, "floor", str(path), "--json")
    assert json.loads(out)["components"] == 2
    _, out, _ = run(monkeypatch, capsys, "floor", str(path), "--largest-component", "--json")
    doc = json.loads(out)
    assert (doc["components"], doc["zones_free"], doc["cols"]) == (1, 6, 3)


def test_plain_image_with_resolution_and_origin(monkeypatch, capsys, tmp_path) -> None:
    Image.fromarray(zones_image(["...", "..."])).save(tmp_path / "p.png")
    _, out, _ = run(
        monkeypatch,
        capsys,
        "floor",
        str(tmp_path / "p.png"),
        "--resolution",
        "0.1",
        "--origin",
        "5,5",
        "--json",
    )
    doc = json.loads(out)
    assert doc["zones_free"] == 6 and doc["corner"][:2] == [5.0, 7.0]


def test_inexact_zone_size_is_noted_on_stderr(monkeypatch, capsys) -> None:
    code, out, err = run(monkeypatch, capsys, "floor", "--zone-size", "0.33", "--json")
    assert code == 0 and "using 7 px = 0.35 m" in err
    assert json.loads(out)["zone_size"] == pytest.approx(0.35)


def _files(tmp: Path) -> None:
    """The bad (and one good) input files the cases below refer to as {tmp}/NAME."""
    (tmp / "text.png").write_text("not an image")
    (tmp / "cut.pgm").write_bytes(b"P5\n100 100\n255\n" + bytes(10))
    Image.fromarray(np.full((64, 64), FREE, dtype=np.uint8)).save(tmp / "ok.png")
    (tmp / "cut.png").write_bytes((tmp / "ok.png").read_bytes()[:80])
    (tmp / "noimage.yaml").write_text("resolution: 0.05\n")
    (tmp / "nores.yaml").write_text("image: ok.png\n")
    (tmp / "missing.yaml").write_text("image: gone.pgm\nresolution: 0.05\n")
    (tmp / "imagedir").mkdir()
    (tmp / "dir.yaml").write_text("image: imagedir\nresolution: 0.05\n")
    (tmp / "full").mkdir()
    write_ros_map(tmp / "full", np.full((30, 30), OCCUPIED, dtype=np.uint8))


BAD_INPUTS = {
    "missing file": (["{tmp}/nothing.yaml"], "no such file"),
    "not an image": (["{tmp}/text.png", "--resolution", "0.05"], "not an image"),
    "truncated pgm": (["{tmp}/cut.pgm", "--resolution", "0.05"], "truncated PGM"),
    "corrupt png": (["{tmp}/cut.png", "--resolution", "0.05"], "truncated or corrupt"),
    "yaml without image": (["{tmp}/noimage.yaml"], "image: Field required"),
    "yaml without resolution": (["{tmp}/nores.yaml"], "resolution: Field required"),
    "yaml with missing image": (["{tmp}/missing.yaml"], "does not exist"),
    "yaml whose image is a directory": (["{tmp}/dir.yaml"], "does not exist"),
    "zone size zero": (["--zone-size", "0"], "--zone-size"),
    "zone size negative": (["--zone-size", "-1"], "positive number"),
    "zone smaller than a pixel": (["--zone-size", "0.01"], "smaller than one pixel"),
    "zone larger than the map": (["--zone-size", "1000"], "larger than the whole map"),
    "no free zone": (["{tmp}/full/map.yaml"], "no free zone"),
    "bad free fraction": (["--free-fraction", "1.5"], "--free-fraction"),
    "negative wait": (["--wait", "-1"], "--wait"),
    "resolution for a yaml": (["--resolution", "0.1"], "names its own resolution"),
    "nan resolution": (["{tmp}/ok.png", "--resolution", "nan"], "--resolution"),
    "bad origin": (["{tmp}/ok.png", "--resolution", "1", "--origin", "1"], "--origin"),
    "unknown output": (["--out", "{tmp}/x.docx"], "unknown output format"),
}


@pytest.mark.parametrize("case", list(BAD_INPUTS))
def test_bad_input_gives_one_line_and_status_2(monkeypatch, capsys, tmp_path, case) -> None:
    _files(tmp_path)
    template, message = BAD_INPUTS[case]
    args = [a.replace("{tmp}", str(tmp_path)) for a in template]
    code, out, err = run(monkeypatch, capsys, "floor", *args)
    assert code == 2
    assert out == ""
    assert err.startswith("agvtwin: error: ") and err.count("\n") == 1, err
    assert message in err
    assert "Traceback" not in err


def test_movingai_cells_merged_into_bigger_zones_are_noted(monkeypatch, capsys, shared) -> None:
    path = shared / "benchmarks/movingai/maps/empty-8-8.map"
    code, out, err = run(monkeypatch, capsys, "floor", str(path), "--zone-size", "2", "--json")
    assert code == 0 and "2x2 map cells make one zone" in err
    assert json.loads(out)["rows"] == 4


def test_the_installed_command_runs(tmp_path: Path) -> None:
    result = subprocess.run(
        [sys.executable, "-m", "agvtwin", "floor", "--json"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["zones_free"] > 0
    bad = subprocess.run(
        [sys.executable, "-m", "agvtwin", "floor", str(tmp_path / "x.yaml")],
        capture_output=True,
        text=True,
        check=False,
    )
    assert bad.returncode == 2 and "Traceback" not in bad.stderr


def test_the_json_figures_and_export_hold_null_for_a_number_that_is_not_finite(
    monkeypatch, capsys, tmp_path
) -> None:
    figures_of = FloorModel.summary
    monkeypatch.setattr(FloorModel, "summary", lambda self: {**figures_of(self),
                                                             "resolution": math.inf})  # fmt: skip
    exported = tmp_path / "floor.json"
    code, out, _ = run(monkeypatch, capsys, "floor", "--json", "--out", str(exported))
    assert code == 0 and strict_json(out)["resolution"] is None
    assert strict_json(exported.read_text())["summary"]["resolution"] is None
