"""The lifelong engine and the LoRR runner: every step valid, results replay exactly."""

import json

import numpy as np

from agvtwin.planning.lattice import lattice_of
from agvtwin.planning.lifelong import StepPlanner, to_actions
from agvtwin.planning.lorr import read_lorr
from agvtwin.planning.lorr_replay import replay
from agvtwin.planning.lorr_run import run_lorr
from tests.cli.test_floor_cli import run
from tests.conftest import SHARED
from tests.planning.conftest import floor
from tests.planning.test_lorr import _instance

RANDOM_01 = SHARED / "benchmarks/lorr2024/random.domain/RANDOM-01.json"


def test_an_agv_moves_forward_only_into_a_cell_that_is_vacated() -> None:
    lat = lattice_of(floor(["...."]))
    pos = np.array([0, 1, 2], dtype=np.int32)  # a queue facing east
    heading = np.zeros(3, dtype=np.int64)
    # the front AGV turns instead of moving, so the two behind must wait
    nxt = np.array([1, 2, 3], dtype=np.int32)
    assert to_actions(lat.nbr, pos, heading, nxt) == ["F", "F", "F"]
    heading[2] = 1  # the front AGV faces south: it must turn (left) to face east
    assert to_actions(lat.nbr, pos, heading, nxt) == ["W", "W", "C"]


def test_step_planner_turns_towards_a_target_behind() -> None:
    lat = lattice_of(floor(["...."]))
    planner = StepPlanner(lat, 1)
    actions = planner.step(np.array([2], np.int32), np.zeros(1, np.int64), np.array([0], np.int32))
    assert actions == ["R"]  # a 180-degree turn starts clockwise


def test_runner_result_replays_to_the_same_count(tmp_path) -> None:
    inst = read_lorr(_instance(tmp_path, ["1,3", "4", "2", "0", "3"], [0, 9]), steps=30)
    result = run_lorr(inst)
    assert result["numTaskFinished"] >= 3
    assert replay(inst, result).num_finished == result["numTaskFinished"]


def test_random_01_short_run_replays_and_meets_the_step_budget() -> None:
    inst = read_lorr(RANDOM_01, steps=60)
    result = run_lorr(inst, step_time=1.0)
    assert replay(inst, result).num_finished == result["numTaskFinished"] > 0
    assert len(result["plannerTimes"]) == 60 and result["makespan"] == 60
    assert {"schedule", "tasksFinished", "actualPaths", "start"} <= result.keys()


def test_cli_writes_a_result_that_replays(monkeypatch, capsys, tmp_path) -> None:
    out = tmp_path / "result.json"
    code, text, _ = run(
        monkeypatch, capsys, "lorr", str(RANDOM_01), "--steps", "40", "--out", str(out)
    )
    assert code == 0 and "replayed and checked" in text
    result = json.loads(out.read_text())
    assert result["teamSize"] == 100 and result["makespan"] == 40
    assert replay(read_lorr(RANDOM_01, steps=40), result).num_finished == result["numTaskFinished"]


def test_rotation_distances_count_turns_and_moves() -> None:
    from agvtwin.planning.lattice import rotation_distances

    lat = lattice_of(floor(["...."]))
    d = rotation_distances(lat.nbr, 3)  # to the east end of a corridor
    east, south, west, north = range(4)
    assert d[4 * 0 + east] == 3  # three moves
    assert d[4 * 0 + west] == 5  # turn round (two turns), then three moves
    assert d[4 * 0 + north] == 4  # one turn, three moves
    assert d[4 * 3 + south] == 0  # at the goal any heading will do
