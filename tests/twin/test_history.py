"""The history: events stored in order, replayed to any time, kept when a process is killed."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from sqlalchemy import text

from agvtwin.twin.events import MissionAssigned, StateReported, ZoneBlocked
from agvtwin.twin.history import History, HistoryError, database_url
from agvtwin.twin.model import replay
from tests.conftest import ROOT, strict_json

EVENTS = [
    StateReported(0.0, "a1", 1.0, 2.0, 0.0, 0.0, 900.0, 0.0, (1, 1)),
    MissionAssigned(1.0, "a1", 7),
    ZoneBlocked(2.0, (3, 3)),
    StateReported(3.0, "a1", 2.0, 2.0, 0.0, 1.0, 899.0, 1.0, (1, 2)),
]
POSTGRES = os.environ.get("AGVTWIN_TEST_POSTGRES")


def test_events_come_back_in_order_from_a_sqlite_file_in_wal_mode(tmp_path: Path) -> None:
    h = History(str(tmp_path / "twin.db"))
    assert h.append(EVENTS[:2]) == 2 and h.append(EVENTS[2:]) == 2
    assert list(h.events()) == EVENTS and h.count() == 4 and h.last_time() == 3.0
    with h.engine.connect() as conn:
        assert conn.execute(text("PRAGMA journal_mode")).scalar_one() == "wal"
    assert replay(h.events(until=2.0)).blocked == {(3, 3)}
    h.set_info(scenario="x", seed=3)
    assert h.info() == {"scenario": "x", "seed": 3}


def test_a_number_that_is_not_finite_is_stored_as_json_null_and_reads_back_as_nan(
    tmp_path: Path,
) -> None:
    h = History(str(tmp_path / "twin.db"))
    h.append([StateReported(0.0, "a1", 1.0, 2.0, 0.0, math.nan, math.inf, 0.0, (1, 1))])
    with h.engine.connect() as conn:
        (body,) = conn.execute(text("SELECT body FROM twin_events")).one()
    record = strict_json(body)
    assert record["charge_wh"] is None and record["speed"] is None and record["x"] == 1.0
    (back,) = h.events()
    assert math.isnan(back.charge_wh) and math.isnan(back.speed) and back.zone == (1, 1)
    assert math.isnan(replay([back]).agvs["a1"].charge_wh)  # the twin's types hold
    h.set_info(battery_wh=math.inf)
    with h.engine.connect() as conn:
        (value,) = conn.execute(text("SELECT value FROM twin_info")).one()
    assert strict_json(value) is None and h.info() == {"battery_wh": None}


def test_a_history_in_a_missing_folder_is_refused_with_the_folder_named(tmp_path: Path) -> None:
    with pytest.raises(HistoryError, match="does not exist"):
        History(str(tmp_path / "nowhere" / "twin.db"))


def test_postgresql_urls_use_the_psycopg_driver() -> None:
    assert database_url("postgresql://u:p@127.0.0.1/db") == "postgresql+psycopg://u:p@127.0.0.1/db"
    assert database_url("twin.db") == "sqlite:///twin.db"


@pytest.mark.postgres
@pytest.mark.skipif(POSTGRES is None, reason="AGVTWIN_TEST_POSTGRES is not set (.ci/run sets it)")
def test_the_same_history_works_on_a_postgresql_server() -> None:
    assert POSTGRES is not None
    h = History(POSTGRES)
    with h.engine.begin() as conn:
        conn.execute(text("DELETE FROM twin_events"))
    h.append(EVENTS)
    assert list(h.events()) == EVENTS
    assert replay(h.events(until=1.5)).agvs["a1"].mission == 7
    h.close()


def _simulate(db: Path, duration: float) -> subprocess.Popen[bytes]:
    command = [sys.executable, "-m", "agvtwin", "simulate", "factory-twin", "--duration",
               str(duration), "--db", str(db)]  # fmt: skip
    return subprocess.Popen(command, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def test_a_twin_killed_mid_run_loses_nothing_and_goes_on_from_its_history(tmp_path: Path) -> None:
    db = tmp_path / "twin.db"
    run = _simulate(db, 3600.0)
    history = None
    deadline = time.monotonic() + 300  # generous: CI machines may be busy
    while time.monotonic() < deadline:
        time.sleep(0.5)
        if db.exists():
            history = History(str(db))
            if (history.last_time() or 0.0) >= 30.0:
                break
    run.send_signal(signal.SIGKILL)
    run.wait()
    assert history is not None
    before = list(history.events())
    killed_at = before[-1].t
    assert killed_at >= 30.0
    snapshot = replay(before)  # what was stored is whole: it replays
    assert len(snapshot.agvs) == 8
    again = _simulate(db, killed_at + 30.0)
    out, err = again.communicate(timeout=300)
    assert again.returncode == 0, err.decode()
    assert b"continuing the history" in out
    after = list(History(str(db)).events())
    assert after[: len(before)] == before  # nothing recorded was lost
    new = after[len(before) :]
    assert new and min(e.t for e in new) >= killed_at and max(e.t for e in new) >= killed_at + 29
    first = {}
    for e in new:
        if isinstance(e, StateReported) and e.agv not in first:
            first[e.agv] = e
    assert {a: first[a].zone for a in first} == {a: s.zone for a, s in snapshot.agvs.items()}
    replay(after)  # the whole history still applies, event by event


def test_a_history_of_another_scenario_is_not_continued(tmp_path: Path) -> None:
    from agvtwin.app import build
    from agvtwin.sim.scenario import find_scenario, load_scenario

    db = str(tmp_path / "twin.db")
    path = find_scenario("factory-twin")
    build(load_scenario(path), path.parent, duration=2.0, history=History(db)).run()
    other = find_scenario("example-factory")
    with pytest.raises(HistoryError, match="run with scenario 'factory-twin'"):
        build(load_scenario(other), other.parent, history=History(db))


def test_a_history_is_continued_only_beyond_where_it_ends(tmp_path: Path) -> None:
    from agvtwin.app import build
    from agvtwin.sim.scenario import find_scenario, load_scenario

    db = str(tmp_path / "twin.db")
    path = find_scenario("factory-twin")
    build(load_scenario(path), path.parent, duration=3.0, history=History(db)).run()
    with pytest.raises(HistoryError, match="already reaches 3 s"):
        build(load_scenario(path), path.parent, duration=2.0, history=History(db))
