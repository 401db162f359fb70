"""``agvtwin plan`` on the MovingAI benchmark: solution file, JSON header, errors."""

import json
import math
import re

import numpy as np

from agvtwin.floor.model import load_floor
from agvtwin.planning import Instance, validate_plan
from agvtwin.planning.scen import read_scen
from agvtwin.planning.solution_io import read_solution_plan
from tests.cli.test_floor_cli import run
from tests.conftest import SHARED, strict_json

MAP = SHARED / "benchmarks/movingai/maps/random-32-32-20.map"
SCEN = SHARED / "benchmarks/movingai/scen/random-32-32-20-random-1.scen"


def test_plan_writes_a_solution_that_replays_validly(monkeypatch, capsys, tmp_path) -> None:
    out = tmp_path / "solution.txt"
    code, text, _ = run(
        monkeypatch,
        capsys,
        "plan",
        str(MAP),
        str(SCEN),
        "-N",
        "50",
        "--time-limit",
        "1",
        "--out",
        str(out),
        "--json",
    )
    assert code == 0
    doc = json.loads(text)
    assert doc["solved"] == 1 and doc["agents"] == 50 and doc["solver"] == "lacam"
    assert doc["soc_lb"] == 1082 and doc["makespan_lb"] == 48  # the published 4-connected bounds
    assert doc["soc"] >= doc["soc_lb"] and doc["makespan"] >= doc["makespan_lb"]
    lines = out.read_text().splitlines()
    assert lines[0] == "agents=50" and "solution=" in lines
    graph = load_floor(MAP).graph
    scen = read_scen(SCEN)
    m = graph.shape[1]
    inst = Instance(
        graph,
        scen.starts[:50, 0] * m + scen.starts[:50, 1],
        scen.goals[:50, 0] * m + scen.goals[:50, 1],
    )
    plan = read_solution_plan(out, m)
    validate_plan(inst, plan)
    assert plan.shape[0] - 1 == doc["makespan"]
    assert lines[lines.index("solution=") + 1].startswith("0:(5,16),")  # x = column, y = row
    assert np.array_equal(plan[0], inst.starts)


def test_summary_names_the_deadlock_of_the_paper_planner(monkeypatch, capsys) -> None:
    code, text, _ = run(
        monkeypatch, capsys, "plan", str(MAP), str(SCEN), "-N", "50", "--planner", "paper"
    )
    assert code == 0 and re.search(r"│ result +│ deadlock", text)
    assert "AGVs [" in text and "at zones [(" in text  # names the AGVs and the collision area


def test_plan_errors_are_one_line(monkeypatch, capsys, tmp_path) -> None:
    for args, message in [
        (["-N", "100000"], "-N must be between 1 and"),
        (["--planner", "magic"], "unknown planner"),
        (["--time-limit", "0"], "time limit"),
    ]:
        code, _out, err = run(monkeypatch, capsys, "plan", str(MAP), str(SCEN), *args)
        assert code == 2 and message in err and err.count("\n") == 1, err
    (tmp_path / "bad.scen").write_text("hello\n")
    code, _, err = run(monkeypatch, capsys, "plan", str(MAP), str(tmp_path / "bad.scen"))
    assert code == 2 and "not a MovingAI scenario" in err


def test_the_json_header_holds_null_for_a_number_that_is_not_finite(monkeypatch, capsys) -> None:
    import agvtwin.cli.plan as plan_cli

    header_of = plan_cli.header
    monkeypatch.setattr(plan_cli, "header", lambda *a: {**header_of(*a), "comp_time": math.inf})
    code, text, _ = run(monkeypatch, capsys, "plan", str(MAP), str(SCEN), "-N", "5",
                        "--time-limit", "1", "--json")  # fmt: skip
    assert code == 0 and strict_json(text)["comp_time"] is None
