"""Recorded runs as videos (``agvtwin render``), and what ``render`` and ``serve`` refuse."""

from __future__ import annotations

import math
import os
import shutil
import subprocess

import numpy as np
import pytest
from PIL import Image

from agvtwin.app import build
from agvtwin.gui.video import Run, Track, frames, run_from_csv, run_from_history, write_video
from agvtwin.sim.report import write_record
from agvtwin.sim.scenario import find_scenario, load_scenario
from agvtwin.twin.history import History
from tests.cli.test_floor_cli import run as cli


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    folder = tmp_path_factory.mktemp("run")
    path = find_scenario("example-factory")
    history = History(str(folder / "twin.db"))
    app = build(load_scenario(path), path.parent, agvs=3, duration=40.0, history=history,
                record_every=0.5)  # fmt: skip
    app.run()
    app.twin.block((2, 2))
    history.close()
    write_record(app.sim, str(folder / "run.csv"))
    return folder, app


def test_a_track_interpolates_between_records_and_knows_nothing_before() -> None:
    tr = Track()
    tr.add(0.0, 0.0, 0.0, 0.0)
    tr.add(2.0, 2.0, 4.0, math.pi / 2)
    assert tr.at(-1.0) is None
    x, y, yaw = tr.at(1.0)  # type: ignore[misc]
    assert (x, y) == (1.0, 2.0) and yaw == pytest.approx(math.pi / 4)


def test_a_history_and_its_trajectories_give_the_same_run(recorded) -> None:
    folder, _ = recorded
    history = History(str(folder / "twin.db"), create=False)
    from_db = run_from_history(history.events())
    history.close()
    from_csv = run_from_csv(folder / "run.csv")
    assert sorted(from_db.tracks) == sorted(from_csv.tracks) == ["agv-1", "agv-2", "agv-3"]
    a, b = from_db.tracks["agv-2"].at(30.0), from_csv.tracks["agv-2"].at(30.0)
    assert a is not None and b is not None and math.dist(a[:2], b[:2]) < 0.6  # 1 s vs 0.5 s
    assert (2, 2) in from_db.closed_at(from_db.end) and not from_db.closed_at(10.0)


def test_frames_show_the_agvs_and_the_closed_zones(recorded) -> None:
    _, app = recorded
    run = Run({"agv-1": Track()}, [(0.0, frozenset({(2, 2)}))])
    x, y = app.floor.graph.geometry.centres(5, 5)
    run.tracks["agv-1"].add(0.0, float(x), float(y), 0.0)
    run.tracks["agv-1"].add(10.0, float(x), float(y), 0.0)
    pictures = list(frames(app.floor, run, {}, fps=2, speed=5, width=480))
    assert len(pictures) == 5  # 0, 2.5, 5, 7.5, 10 s
    img = np.asarray(pictures[0].convert("RGB")).astype(int)
    k = pictures[0].width / (app.floor.graph.shape[1] + 2)
    red = img[int((2 + 1.5) * k), int((2 + 1.5) * k)]  # the closed zone (2, 2)
    agv = img[int((5 + 1.5) * k), int((5 + 1.2) * k)]  # the AGV at zone (5, 5)
    assert red[0] > red[1] + 60 and tuple(agv) != (250, 250, 250)


def test_render_writes_a_gif_of_the_run(recorded, monkeypatch, capsys) -> None:
    folder, _ = recorded
    out = folder / "run.gif"
    code, text, _ = cli(monkeypatch, capsys, "render", str(folder / "twin.db"), "--out", str(out),
                        "--fps", "5", "--speed", "10")  # fmt: skip
    assert code == 0 and "frames" in text
    gif = Image.open(out)
    assert gif.n_frames == math.floor((40.0 - 0.0) * 5 / 10) + 1


def test_render_writes_an_mp4_with_ffmpeg(recorded, monkeypatch, capsys) -> None:
    if shutil.which("ffmpeg") is None:
        if os.environ.get("AGVTWIN_REQUIRE_TOOLS"):
            pytest.fail("ffmpeg is missing: install Debian's ffmpeg package")
        pytest.skip("ffmpeg is missing (scripts/test installs it when run as root on Debian)")
    folder, _ = recorded
    out = folder / "run.mp4"
    code, _, _ = cli(monkeypatch, capsys, "render", str(folder / "run.csv"), "--out", str(out))
    assert code == 0
    probe = subprocess.run(["ffmpeg", "-i", str(out)], capture_output=True, text=True)
    assert "h264" in probe.stderr and out.stat().st_size > 1000


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["render", "nowhere.db", "--out", "x.gif"], "no such file"),
        (["render", "{csv}", "--out", "x.avi"], ".gif or .mp4"),
        (["render", "{csv}", "--out", "x.gif", "--start", "50", "--end", "10"], "nothing to show"),
        (["serve", "--host", "0.0.0.0"], "--token"),
        (["serve", "--replay", "nowhere.db"], "no such history"),
        (["serve", "--speed", "500"], "between"),
    ],
)
def test_render_and_serve_refuse_what_cannot_work(
    recorded, monkeypatch, capsys, args, says
) -> None:
    folder, _ = recorded
    monkeypatch.delenv("AGVTWIN_TOKEN", raising=False)
    args = [a.replace("{csv}", str(folder / "run.csv")) for a in args]
    code, _, err = cli(monkeypatch, capsys, *args)
    assert code == 2 and says in err and "Traceback" not in err


def test_write_video_refuses_an_empty_run(tmp_path) -> None:
    with pytest.raises(Exception, match="no frames"):
        write_video(iter([]), tmp_path / "x.gif", 10.0)
