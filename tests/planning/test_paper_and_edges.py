"""The paper's planner in more situations, and the guards around plan() and the validator."""

import numpy as np
import pytest

from agvtwin.errors import ParameterError, PlanError, PlanValidationError
from agvtwin.planning import Instance, PlanOptions, plan, validate_plan
from agvtwin.planning.domain import arrival_times
from tests.planning.conftest import floor, instance

OPEN = [".....", ".....", "....."]
LOOP = [".....", ".###.", "....."]  # a top aisle and a longer way round below
BAY_BELOW = [".....", "##.##"]  # a one-lane aisle with a bay under its middle


def test_paper_plan_ends_when_the_last_agv_arrives() -> None:
    inst = instance(OPEN, [(1, 1), (0, 2)], [(1, 4), (2, 2)])
    result = plan(inst, PlanOptions(planner="paper"))
    assert result.solved and result.makespan == int(arrival_times(result.plan).max()) == 3


def test_paper_waiting_resolves_two_crossing_flows() -> None:
    size = 10
    g = floor(["." * size] * size)
    starts = [g.index(r, 0) for r in range(1, size - 1)]
    starts += [g.index(0, c) for c in range(1, size - 1)]
    goals = [g.index(r, size - 1) for r in range(1, size - 1)]
    goals += [g.index(size - 1, c) for c in range(1, size - 1)]
    result = plan(Instance(g, starts, goals), PlanOptions(planner="paper"))
    assert result.solved and not result.deadlock and result.info["waits"] > 0


def test_paper_tie_does_not_depend_on_agv_numbering() -> None:
    a = instance(["...", "#.#"], [(0, 2), (1, 1)], [(0, 1), (0, 0)])
    b = instance(["...", "#.#"], [(1, 1), (0, 2)], [(0, 0), (0, 1)])
    ra = plan(a, PlanOptions(planner="paper"))
    rb = plan(b, PlanOptions(planner="paper"))
    assert ra.solved and rb.solved


def test_paper_recalculates_a_path_around_an_agv_parked_on_its_goal() -> None:
    # AGV 0 stops on the top aisle; AGV 1's shortest path runs through it. Waiting cannot help,
    # so AGV 1, on reaching its waiting zone (0, 1), recalculates its path around the parked
    # AGV: back and the long way round the bottom aisle.
    inst = instance(LOOP, [(0, 1), (0, 0)], [(0, 2), (0, 4)])
    paper = plan(inst, PlanOptions(planner="paper"))
    assert paper.solved and paper.info["replans"] == 1
    assert paper.sum_of_costs == 1 + 10  # AGV 0 arrives at step 1, AGV 1 at step 10


def test_paper_deadlocks_where_only_stepping_aside_helps_and_lacam_does_not() -> None:
    # AGV 0 parks on the junction of a one-lane aisle; AGV 1 must pass it. There is no way
    # round, so the paper's method deadlocks; LaCAM lets AGV 0 step into the bay and back.
    inst = instance(BAY_BELOW, [(0, 1), (0, 0)], [(0, 2), (0, 4)])
    paper = plan(inst, PlanOptions(planner="paper"))
    assert paper.deadlock and not paper.solved
    assert paper.info["collision_area"] == [inst.graph.index(0, 2)]
    assert plan(inst, PlanOptions(planner="lacam", time_limit=1.0)).solved


def test_time_limit_must_be_finite_and_positive() -> None:
    inst = instance(["....."], [(0, 0), (0, 4)], [(0, 4), (0, 0)])
    for bad in (float("inf"), float("nan"), 0.0, -1.0):
        with pytest.raises(ParameterError, match="time limit"):
            plan(inst, PlanOptions(planner="prioritized", time_limit=bad))


def test_validator_casts_zone_indices_and_refuses_floats() -> None:
    g = floor(["." * 300] * 300)  # 90,000 zones: u * size overflows int32
    u, v = g.index(299, 100), g.index(299, 101)
    inst = Instance(g, [u, v], [v, u])
    with pytest.raises(PlanValidationError, match=r"AGVs \[0, 1\] swap"):
        validate_plan(inst, np.array([[u, v], [v, u]], dtype=np.int32))
    with pytest.raises(PlanValidationError, match="integers"):
        validate_plan(inst, np.array([[u, v], [v, u]], dtype=np.float64))


def test_validator_sees_a_jump_across_a_row_end_and_zones_off_the_grid() -> None:
    inst = instance(["...", "..."], [(0, 2)], [(1, 0)])
    with pytest.raises(PlanValidationError, match="jumps"):  # index 2 -> 3 wraps to the next row
        validate_plan(inst, np.array([[2], [3]]))
    inst2 = instance(["..."], [(0, 0)], [(0, 2)])
    with pytest.raises(PlanValidationError, match="not free"):
        validate_plan(inst2, np.array([[0], [7], [2]]))


def test_instance_refuses_zones_that_are_not_integers() -> None:
    g = floor(["..."])
    with pytest.raises(PlanError, match="integers"):
        Instance(g, np.array([0.7]), np.array([2]))


@pytest.mark.parametrize("name", ["paper", "pibt", "prioritized", "lacam", "lacam-first"])
def test_agvs_already_at_their_goals_need_no_steps(name) -> None:
    inst = instance(OPEN, [(0, 0), (2, 4)], [(0, 0), (2, 4)])
    result = plan(inst, PlanOptions(planner=name, time_limit=0.5))
    assert result.solved and result.makespan == 0 and result.sum_of_costs == 0
