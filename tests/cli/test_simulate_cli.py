"""``agvtwin simulate`` and ``agvtwin scenarios`` from the command line."""

import json
import math

from agvtwin.twin.events import StateReported
from agvtwin.twin.history import History
from tests.cli.test_floor_cli import run
from tests.conftest import strict_json


def test_simulate_writes_the_figures_and_the_trajectories(monkeypatch, capsys, tmp_path) -> None:
    out, record = tmp_path / "m.json", tmp_path / "r.csv"
    code, text, _ = run(
        monkeypatch, capsys, "simulate", "--duration", "60", "--agvs", "3",
        "--out", str(out), "--record", str(record), "--record-every", "1",
    )  # fmt: skip
    assert code == 0 and "collisions" in text
    figures = json.loads(out.read_text())
    for key in ("sim_seconds", "wall_seconds", "agvs", "missions_completed", "throughput_per_hour",
                "mean_mission_seconds", "p95_mission_seconds", "distance_m", "energy_wh",
                "collisions", "safety_stops", "deadlocks", "zone_occupancy"):  # fmt: skip
        assert key in figures
    assert figures["agvs"] == 3 and figures["sim_seconds"] == 60 and figures["collisions"] == 0
    lines = record.read_text().splitlines()
    assert lines[0] == "t,agv,x,y,yaw,v,charge_wh" and len(lines) == 1 + 61 * 3  # t = 0, 1, ..., 60


def test_a_bad_scenario_file_exits_2_with_its_path_and_no_traceback(
    monkeypatch, capsys, tmp_path
) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("fleet:\n  count: -3\n")
    code, _, err = run(monkeypatch, capsys, "simulate", str(bad))
    assert code == 2 and "fleet.count" in err and str(bad) in err
    assert "Traceback" not in err


def test_scenarios_lists_the_shipped_ones(monkeypatch, capsys) -> None:
    code, text, _ = run(monkeypatch, capsys, "scenarios")
    assert code == 0 and "example-factory" in text and "aws-warehouse" in text


def test_an_output_into_a_missing_folder_is_refused_before_the_run(
    monkeypatch, capsys, tmp_path
) -> None:
    missing = tmp_path / "nowhere" / "m.json"
    code, _, err = run(monkeypatch, capsys, "simulate", "--duration", "1", "--out", str(missing))
    assert code == 2 and "does not exist" in err and "Traceback" not in err


def test_simulate_stores_the_history_and_replay_shows_the_twin_at_a_time(
    monkeypatch, capsys, tmp_path
) -> None:
    db, out = tmp_path / "twin.db", tmp_path / "m.json"
    code, text, _ = run(
        monkeypatch, capsys, "simulate", "factory-twin", "--duration", "40", "--db", str(db),
        "--out", str(out),
    )  # fmt: skip
    assert code == 0 and "batteries" in text and "map" in text
    figures = json.loads(out.read_text())
    for key in ("charging_events", "min_soc", "replans", "map_updates", "alarms", "twin"):
        assert key in figures
    code, text, _ = run(monkeypatch, capsys, "replay", str(db), "--at", "20", "--json")
    snapshot = json.loads(text)
    assert code == 0 and 19.0 <= snapshot["t"] <= 20.0 and len(snapshot["agvs"]) == 8
    assert snapshot["agvs"]["agv-1"]["status"] in ("idle", "busy", "charging", "fault")
    png = tmp_path / "soc.png"
    code, text, _ = run(monkeypatch, capsys, "replay", str(db), "--battery-png", str(png))
    assert code == 0 and "agv-8" in text and "map version" in text
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_replay_of_a_missing_history_says_how_to_make_one(monkeypatch, capsys, tmp_path) -> None:
    code, _, err = run(monkeypatch, capsys, "replay", str(tmp_path / "none.db"))
    assert code == 2 and "agvtwin simulate --db" in err


def test_replay_of_a_file_that_is_no_history_says_so_and_leaves_it_alone(
    monkeypatch, capsys, tmp_path
) -> None:
    import sqlite3

    other = tmp_path / "other.db"
    with sqlite3.connect(other) as conn:
        conn.execute("CREATE TABLE orders (id INTEGER)")
    code, _, err = run(monkeypatch, capsys, "replay", str(other))
    assert code == 2 and "not an agvtwin history" in err and "\n" not in err.strip()
    with sqlite3.connect(other) as conn:
        tables = {r[0] for r in conn.execute("SELECT name FROM sqlite_master")}
    assert tables == {"orders"}


def test_simulate_with_both_control_layers_in_the_twin_counts_the_trajectories_it_sends(
    monkeypatch, capsys, tmp_path
) -> None:
    out = tmp_path / "m.json"
    code, text, _ = run(
        monkeypatch, capsys, "simulate", "--duration", "30", "--agvs", "3",
        "--layers", "first,second", "--latency", "0.2", "--out", str(out),
    )  # fmt: skip
    assert code == 0 and "first+second in the twin" in text
    link = json.loads(out.read_text())["link"]
    assert link["layers_in_twin"] == ["first", "second"] and link["latency_seconds"] == 0.2
    assert link["messages"]["trajectory"] > 0 and link["messages"]["pose"] == 3 * 300
    assert "order" not in link["messages"]


def test_simulate_refuses_the_first_layer_without_the_second(monkeypatch, capsys) -> None:
    code, _, err = run(monkeypatch, capsys, "simulate", "--duration", "5", "--layers", "first")
    assert code == 2 and "second layer always runs in the twin" in err and "Traceback" not in err


def test_the_figures_and_the_replay_hold_null_for_a_number_that_is_not_finite(
    monkeypatch, capsys, tmp_path
) -> None:
    import agvtwin.cli.simulate as simulate

    figures_of = simulate.report
    monkeypatch.setattr(simulate, "report", lambda sim, wall: {**figures_of(sim, wall),
                                                               "energy_wh": math.inf})  # fmt: skip
    out = tmp_path / "m.json"
    code, _, _ = run(monkeypatch, capsys, "simulate", "--duration", "5", "--agvs", "2",
                     "--out", str(out))  # fmt: skip
    assert code == 0 and strict_json(out.read_text())["energy_wh"] is None
    db = tmp_path / "twin.db"
    History(str(db)).append([StateReported(0.0, "agv-1", 1.0, 2.0, 0.0, 0.0, math.inf, 0.0)])
    code, text, _ = run(monkeypatch, capsys, "replay", str(db), "--json")
    assert code == 0 and strict_json(text)["agvs"]["agv-1"]["charge_wh"] is None
