import numpy as np
import pytest

from agvtwin.errors import PlanValidationError
from agvtwin.planning import validate_plan
from tests.planning.conftest import instance

ROOM = ["...", "...", "..."]


def _plan(inst, *rows):
    return np.array([[inst.graph.index(*z) for z in row] for row in rows])


def test_a_valid_plan_passes() -> None:
    inst = instance(ROOM, [(0, 0), (2, 2)], [(0, 2), (2, 0)])
    validate_plan(inst, _plan(inst, [(0, 0), (2, 2)], [(0, 1), (2, 1)], [(0, 2), (2, 0)]))


def test_following_into_a_vacated_zone_and_a_three_cycle_are_allowed() -> None:
    inst = instance(ROOM, [(0, 0), (0, 1)], [(0, 1), (0, 2)])
    validate_plan(inst, _plan(inst, [(0, 0), (0, 1)], [(0, 1), (0, 2)]))
    cyc = instance(ROOM, [(0, 0), (0, 1), (1, 1), (1, 0)], [(0, 1), (1, 1), (1, 0), (0, 0)])
    validate_plan(
        cyc, _plan(cyc, [(0, 0), (0, 1), (1, 1), (1, 0)], [(0, 1), (1, 1), (1, 0), (0, 0)])
    )


@pytest.mark.parametrize(
    "rows, message",
    [
        ([[(0, 1), (2, 2)], [(0, 2), (2, 1)], [(0, 2), (2, 0)]], "starts at"),
        ([[(0, 0), (2, 2)], [(0, 1), (2, 1)]], "ends at"),
        ([[(0, 0), (2, 2)], [(0, 2), (2, 0)]], "jumps"),
        ([[(0, 0), (2, 2)], [(1, 1), (1, 1)], [(0, 2), (2, 0)]], "jumps|both in zone"),
    ],
)
def test_broken_plans_raise(rows, message) -> None:
    inst = instance(ROOM, [(0, 0), (2, 2)], [(0, 2), (2, 0)])
    with pytest.raises(PlanValidationError, match=message):
        validate_plan(inst, _plan(inst, *rows))


def test_vertex_conflict_raises() -> None:
    inst = instance(ROOM, [(0, 0), (0, 2)], [(0, 2), (0, 0)])
    plan = _plan(inst, [(0, 0), (0, 2)], [(0, 1), (0, 1)], [(0, 2), (0, 0)])
    with pytest.raises(PlanValidationError, match="both in zone"):
        validate_plan(inst, plan)


def test_swap_conflict_raises() -> None:
    inst = instance(ROOM, [(0, 0), (0, 1)], [(0, 1), (0, 0)])
    with pytest.raises(PlanValidationError, match="swap"):
        validate_plan(inst, _plan(inst, [(0, 0), (0, 1)], [(0, 1), (0, 0)]))


def test_a_plan_through_a_blocked_zone_raises() -> None:
    inst = instance([".#.", "..."], [(0, 0)], [(0, 2)])
    with pytest.raises(PlanValidationError, match="not free"):
        validate_plan(inst, _plan(inst, [(0, 0)], [(0, 1)], [(0, 2)]))
