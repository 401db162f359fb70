"""LoRR 2024 instances and the independent replay of lifelong results."""

import json
from pathlib import Path

import pytest

from agvtwin.errors import PlanError
from agvtwin.planning.actions import apply_action
from agvtwin.planning.lorr import read_lorr
from agvtwin.planning.lorr_replay import LorrValidationError, replay
from tests.conftest import SHARED
from tests.planning.conftest import floor


def _instance(tmp: Path, tasks: list[str], agents: list[int], team: int = 2) -> Path:
    (tmp / "maps").mkdir(exist_ok=True)
    (tmp / "maps/m.map").write_text("type octile\nheight 2\nwidth 5\nmap\n.....\n..@..\n")
    (tmp / "a.agents").write_text(
        "# version for LoRR 2024\n" + f"{len(agents)}\n" + "\n".join(map(str, agents)) + "\n"
    )
    (tmp / "t.tasks").write_text(
        "# version for LoRR 2024\n" + f"{len(tasks)}\n" + "\n".join(tasks) + "\n"
    )
    spec = {
        "mapFile": "maps/m.map",
        "agentFile": "a.agents",
        "teamSize": team,
        "taskFile": "t.tasks",
        "numTasksReveal": 1.0,
    }
    (tmp / "I.json").write_text(json.dumps(spec))
    return tmp / "I.json"


def test_actions_move_forward_and_turn() -> None:
    g = floor(["...", ".#."])
    assert apply_action(g, 0, 0, "F") == (1, 0)  # east
    assert apply_action(g, 0, 0, "R") == (0, 1)  # now facing south
    assert apply_action(g, 1, 1, "F") is None  # (1, 1) is blocked
    assert apply_action(g, 0, 3, "F") is None  # north of row 0: off the grid
    with pytest.raises(ValueError):
        apply_action(g, 0, 0, "X")


def test_replay_counts_tasks_finished_in_order(tmp_path) -> None:
    # AGV 0 at 0 does task 0 = errands 1 then 3; AGV 1 at 9 (row 1, col 4) does task 1 = 4.
    inst = read_lorr(_instance(tmp_path, ["1,3", "4", "2"], [0, 9]), steps=4)
    result = {
        "actionModel": "MAPF_T",
        "teamSize": 2,
        "makespan": 4,
        "actualPaths": ["F,F,F,W", "C,F,W,W"],
        "schedule": [[0, 0, 0], [0, 1, 1]],
        "numTaskFinished": 2,
        "tasksFinished": [[2, 1, 1], [3, 0, 0]],
        "start": [[0, 0, "E"], [1, 4, "E"]],
    }
    r = replay(inst, result)
    assert r.finished == [(2, 1, 1), (3, 0, 0)] and r.num_finished == 2


@pytest.mark.parametrize(
    "agents, paths, schedule, message",
    [
        ([0, 2], ["W,W,F", "R,R,F"], [], "end in one cell"),  # both reach cell 1 at step 2
        ([2, 9], ["R,F", "W,W"], [], "leaves the free floor"),  # south of cell 2 is the obstacle
        ([0, 9], ["F,W", "W,W"], [[0, 0, 2]], "not a revealed"),  # only tasks 0 and 1 are revealed
        ([0, 9], ["F,X", "W,W"], [], "unknown action"),
    ],
)
def test_replay_finds_broken_rules(tmp_path, agents, paths, schedule, message) -> None:
    inst = read_lorr(_instance(tmp_path, ["1,3", "4", "2"], agents), steps=3)
    steps = len(paths[0].split(","))
    result = {"teamSize": 2, "makespan": steps, "actualPaths": paths, "schedule": schedule}
    with pytest.raises(LorrValidationError, match=message):
        replay(inst, result)


def test_a_task_cannot_change_agv_after_its_first_errand(tmp_path) -> None:
    inst = read_lorr(_instance(tmp_path, ["1,3", "4"], [0, 9]), steps=3)
    result = {
        "teamSize": 2,
        "makespan": 3,
        "actualPaths": ["F,W,W", "W,W,W"],
        "schedule": [[0, 0, 0], [2, 1, 0]],
    }
    with pytest.raises(LorrValidationError, match="after its first errand"):
        replay(inst, result)


def test_swapping_cells_is_refused(tmp_path) -> None:
    inst = read_lorr(_instance(tmp_path, ["4"], [0, 1]), steps=1)
    # AGV 1 turns round to face west (two steps), then both move into each other's cell
    result = {"teamSize": 2, "makespan": 2, "actualPaths": ["W,W", "R,R"], "schedule": []}
    replay(inst, result)  # turning is fine
    result = {"teamSize": 2, "makespan": 3, "actualPaths": ["W,W,F", "R,R,F"], "schedule": []}
    with pytest.raises(LorrValidationError, match="swap"):
        replay(inst, result)


def test_misreported_figures_are_caught(tmp_path) -> None:
    inst = read_lorr(_instance(tmp_path, ["1"], [0, 9]), steps=1)
    result = {
        "teamSize": 2,
        "makespan": 1,
        "actualPaths": ["F", "W"],
        "schedule": [[0, 0, 0]],
        "numTaskFinished": 2,
    }
    with pytest.raises(LorrValidationError, match="replay finds 1"):
        replay(inst, result)


def test_real_instance_reads_with_its_simulation_time() -> None:
    inst = read_lorr(SHARED / "benchmarks/lorr2024/random.domain/RANDOM-01.json")
    assert (inst.team_size, inst.steps, inst.n_tasks) == (100, 600, 100000)
    assert inst.revealed_target == 150
    assert inst.task(0).tolist() == [566, 822, 422, 356]


def test_bad_instance_files_raise(tmp_path) -> None:
    (tmp_path / "x.json").write_text("{}")
    with pytest.raises(PlanError, match="not a LoRR instance"):
        read_lorr(tmp_path / "x.json")
    path = _instance(tmp_path, ["7"], [0, 9])  # 7 = row 1, col 2: the obstacle
    with pytest.raises(PlanError, match="errand location 7"):
        read_lorr(path)


def test_the_best_known_random_01_paths_replay_without_a_conflict() -> None:
    # The published best solution holds paths but no schedule: its moves are checked (cells,
    # headings, vertex and swap conflicts), which pins down the action model's conventions.
    import zipfile

    inst = read_lorr(SHARED / "benchmarks/lorr2024/random.domain/RANDOM-01.json")
    archive = zipfile.ZipFile(SHARED / "benchmarks/lorr2024/best_solutions/MR24-RANDOM-01.json.zip")
    best = json.loads(archive.read(archive.namelist()[0]))
    assert best["numTaskFinished"] == 696
    del best["numTaskFinished"]  # without its schedule no task can be credited
    assert replay(inst, best).num_finished == 0


def _result(paths: list[str], schedule: list[list[int]]) -> dict:
    return {
        "teamSize": len(paths),
        "makespan": len(paths[0].split(",")),
        "actualPaths": paths,
        "schedule": schedule,
    }


def test_golden_an_agv_standing_on_its_first_errand_counts_it_at_the_end_of_the_step(
    tmp_path,
) -> None:
    inst = read_lorr(_instance(tmp_path, ["0,1", "4"], [0, 9]), steps=2)
    r = replay(inst, _result(["W,F", "W,W"], [[0, 0, 0]]))
    assert r.finished == [(2, 0, 0)]  # errand 0 at the end of step 0, errand 1 after step 1
    r = replay(inst, _result(["F,W", "W,W"], [[0, 0, 0]]))
    assert r.finished == []  # moving off errand 0 in step 0: it does not count


def test_golden_a_repeated_errand_counts_one_step_later(tmp_path) -> None:
    inst = read_lorr(_instance(tmp_path, ["1,1", "4"], [0, 9]), steps=2)
    assert replay(inst, _result(["F,W", "W,W"], [[0, 0, 0]])).finished == [(2, 0, 0)]


def test_golden_tasks_move_or_drop_only_before_their_first_errand(tmp_path) -> None:
    inst = read_lorr(_instance(tmp_path, ["3", "4"], [0, 9]), steps=3)
    # task 0 moves from AGV 0 to AGV 1 before anyone reached it: fine
    replay(inst, _result(["W,W,W", "W,W,W"], [[0, 0, 0], [1, 1, 0]]))
    replay(inst, _result(["W,W,W", "W,W,W"], [[0, 0, 0], [1, 0, -1]]))  # a drop, also fine
    inst2 = read_lorr(_instance(tmp_path, ["0,3", "4"], [0, 9]), steps=3)
    with pytest.raises(LorrValidationError, match="after its first errand"):
        replay(inst2, _result(["W,W,W", "W,W,W"], [[0, 0, 0], [1, 0, -1]]))


def test_golden_a_task_revealed_after_step_s_can_be_taken_at_s_plus_1(tmp_path) -> None:
    # two AGVs, reveal 1.0: tasks 0 and 1 are revealed; task 0 (errand 1) finishes at the end
    # of step 0, which reveals task 2 for step 1 but not for step 0
    inst = read_lorr(_instance(tmp_path, ["1", "4", "2"], [0, 9]), steps=2)
    replay(inst, _result(["F,W", "W,W"], [[0, 0, 0], [1, 0, 2]]))
    with pytest.raises(LorrValidationError, match="not a revealed"):
        replay(inst, _result(["F,W", "W,W"], [[0, 0, 0], [0, 1, 2]]))


@pytest.mark.parametrize(
    "broken",
    [
        {"actualPaths": ["F,W,", "W,W"]},  # an empty action
        {"actualPaths": ["FR", "W"]},  # not one of F, R, C, W
        {"schedule": [[-1, 0, 0]]},  # a step before the first
        {"schedule": [[9, 0, 0]]},  # a step after the last
        {"schedule": [[0, 0, -7]]},  # a task id below -1
        {"schedule": [[0, 0]]},  # an entry of the wrong shape
        {"start": [[0, 0, "E"]]},  # too few starts
        {"start": [[0, 0, "E"], [0, 9, "E"]]},  # a column off the map
        {"teamSize": "x"},
        {"actualPaths": None},
    ],
)
def test_malformed_results_are_refused_with_a_clear_error(tmp_path, broken) -> None:
    inst = read_lorr(_instance(tmp_path, ["1", "4"], [0, 9]), steps=2)
    result = {**_result(["W,W", "W,W"], []), **broken}
    with pytest.raises(LorrValidationError):
        replay(inst, result)


def test_a_result_of_the_wrong_length_is_refused_when_asked(tmp_path) -> None:
    inst = read_lorr(_instance(tmp_path, ["1", "4"], [0, 9]), steps=2)
    with pytest.raises(LorrValidationError, match="covers 2 steps, not 5"):
        replay(inst, _result(["W,W", "W,W"], []), require_steps=5)


@pytest.mark.parametrize(
    "agents, tasks, message",
    [
        ([0, 0], ["1"], "two AGVs start on one location"),
        ([0, 9], ["1,x"], "not a location"),
        ([0, 9], [","], "not a location"),
    ],
)
def test_malformed_instance_files_raise_plan_errors(tmp_path, agents, tasks, message) -> None:
    with pytest.raises(PlanError, match=message):
        read_lorr(_instance(tmp_path, tasks, agents))


def test_task_ids_go_on_past_the_end_of_the_file(tmp_path) -> None:
    inst = read_lorr(_instance(tmp_path, ["1", "4"], [0, 9]), steps=2)
    assert inst.task(2).tolist() == inst.task(0).tolist() == [1]
