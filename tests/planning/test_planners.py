import time

import numpy as np
import pytest

from agvtwin.errors import ParameterError, PlanError
from agvtwin.planning import PLANNERS, PlanOptions, plan, validate_plan
from agvtwin.planning.api import prepare
from agvtwin.planning.lattice import bfs_distances, lattice_of
from agvtwin.planning.pibt import plan_pibt
from agvtwin.planning.refine import refine
from tests.planning.conftest import floor, instance, optimal_sum_of_loss

BAY = ["##.##", "....."]  # a corridor with one passing bay
CORRIDOR = ["....."]
OPEN = [".....", ".....", "....."]


def test_lattice_lists_neighbours_east_south_west_north() -> None:
    g = floor(["...", ".#.", "..."])
    lat = lattice_of(g)
    v = lat.vertex_of_zone[g.index(0, 1)]
    east, south, west, north = lat.nbr[v]
    assert lat.zones(np.array([east, west])).tolist() == [g.index(0, 2), g.index(0, 0)]
    assert south == -1 and north == -1
    dist = bfs_distances(lat.nbr, int(lat.vertex_of_zone[g.index(2, 1)]))
    assert dist[lat.vertex_of_zone[g.index(0, 1)]] == 4


@pytest.mark.parametrize("name", ["lacam", "lacam-star", "lacam-first", "pibt"])
def test_two_agvs_swap_through_a_passing_bay(name) -> None:
    inst = instance(BAY, [(1, 0), (1, 4)], [(1, 4), (1, 0)])
    result = plan(inst, PlanOptions(planner=name, time_limit=2.0))
    assert result.solved
    assert result.plan[:, 0].tolist()[0] == inst.starts[0]


def test_lacam_star_finds_the_optimum_on_small_instances() -> None:
    cases = [
        instance(BAY, [(1, 0), (1, 4)], [(1, 4), (1, 0)]),
        instance(OPEN, [(0, 0), (0, 4), (2, 2)], [(0, 4), (0, 0), (0, 2)]),
        instance(["...", ".#.", "..."], [(0, 0), (2, 2)], [(2, 2), (0, 0)]),
    ]
    for inst in cases:
        result = plan(inst, PlanOptions(planner="lacam", time_limit=3.0))
        assert result.solved and result.info["optimal"]
        loss = _sum_of_loss(result.plan, inst.goals)
        assert loss == optimal_sum_of_loss(inst)


def _sum_of_loss(plan_zones: np.ndarray, goals: np.ndarray) -> int:
    stay = (plan_zones[:-1] == goals) & (plan_zones[1:] == goals)
    return int((~stay).sum())


def test_lacam_says_when_there_is_no_solution() -> None:
    inst = instance(CORRIDOR, [(0, 0), (0, 4)], [(0, 4), (0, 0)])  # head-on, nowhere to pass
    result = plan(inst, PlanOptions(planner="lacam", time_limit=3.0))
    assert not result.solved and result.info["optimal"]  # the search space was exhausted


def test_paper_planner_solves_light_traffic_with_waiting() -> None:
    inst = instance(OPEN, [(1, 1), (0, 2)], [(1, 4), (2, 2)])  # both reach (1, 2) at step 1
    result = plan(inst, PlanOptions(planner="paper"))
    assert result.solved and not result.deadlock
    assert result.info["waits"] == 1
    wait = result.info["wait_list"][0]
    lattice_zone = inst.graph.index(1, 2)
    assert wait.collision_area == (lattice_zone,) and wait.waiting_zone == inst.starts[1]
    assert wait.agent == 1 and wait.first == 0  # a tie: the lower id goes first
    assert result.plan[1, 1] == inst.starts[1]  # AGV 1 holds its waiting zone for a step
    assert result.plan[2, 1] == lattice_zone and result.sum_of_costs == 3 + 3


def test_paper_planner_deadlocks_head_on_in_a_corridor_and_says_so() -> None:
    inst = instance(BAY, [(1, 0), (1, 4)], [(1, 4), (1, 0)])
    result = plan(inst, PlanOptions(planner="paper", time_limit=5.0))
    assert not result.solved and result.deadlock
    assert sorted(result.info["deadlock_agents"]) == [0, 1]
    assert result.plan.shape == (0, 2)


def test_paper_planner_deadlocks_behind_an_agv_resting_on_its_goal() -> None:
    inst = instance([*CORRIDOR, "#####"], [(0, 1), (0, 0)], [(0, 2), (0, 4)])
    result = plan(inst, PlanOptions(planner="paper"))
    assert result.deadlock


def test_every_planner_is_deterministic_for_a_seed() -> None:
    inst = instance(OPEN, [(0, 0), (0, 4), (2, 1)], [(2, 4), (2, 0), (0, 2)])
    for name in PLANNERS:
        a = plan(inst, PlanOptions(planner=name, time_limit=0.3, seed=3))
        b = plan(inst, PlanOptions(planner=name, time_limit=0.3, seed=3))
        assert a.solved, name
        if name not in ("lacam", "lacam-star"):  # anytime: how far they get depends on the clock
            assert np.array_equal(a.plan, b.plan), name


def test_lacam_does_not_depend_on_how_its_run_is_cut_into_chunks(monkeypatch) -> None:
    import agvtwin.planning.lacam as lacam

    layout = [".......", "..#.#..", ".......", "..#.#..", "......."]
    free = [(a, b) for a in range(5) for b in range(7) if layout[a][b] == "."]
    rng = np.random.default_rng(7)
    inst = instance(
        layout,
        [free[k] for k in rng.permutation(len(free))[:12]],
        [free[k] for k in rng.permutation(len(free))[:12]],
    )
    plans = []
    for chunk in (1, 7, 1 << 20):
        monkeypatch.setattr(lacam, "FIRST_CHUNK", chunk)
        monkeypatch.setattr(lacam, "ADAPT_CHUNKS", False)
        plans.append(plan(inst, PlanOptions(planner="lacam-first", time_limit=5.0, seed=1)).plan)
    assert all(np.array_equal(plans[0], p) for p in plans[1:])


def test_lower_bounds_and_costs() -> None:
    inst = instance(OPEN, [(0, 0), (2, 4)], [(0, 4), (2, 0)])
    result = plan(inst, PlanOptions(planner="lacam", time_limit=1.0))
    assert result.info["soc_lb"] == 8 and result.info["makespan_lb"] == 4
    assert result.sum_of_costs == 8 and result.makespan == 4


def test_bad_requests_raise() -> None:
    inst = instance(OPEN, [(0, 0)], [(0, 4)])
    with pytest.raises(ParameterError, match="unknown planner"):
        plan(inst, PlanOptions(planner="magic"))
    with pytest.raises(ParameterError, match="time limit"):
        plan(inst, PlanOptions(time_limit=0))
    with pytest.raises(PlanError, match="cannot reach"):
        plan(instance(["..#.."], [(0, 0)], [(0, 4)]), PlanOptions())
    with pytest.raises(PlanError, match="share the start"):
        instance(OPEN, [(0, 0), (0, 0)], [(0, 1), (0, 2)])
    with pytest.raises(PlanError, match="not a free zone"):
        instance([".#."], [(0, 1)], [(0, 2)])


def test_prioritized_planning_solves_an_open_floor() -> None:
    inst = instance(OPEN, [(0, 0), (0, 4), (2, 0), (2, 4)], [(2, 4), (2, 0), (0, 4), (0, 0)])
    result = plan(inst, PlanOptions(planner="prioritized", time_limit=2.0))
    assert result.solved and result.sum_of_costs >= result.info["soc_lb"]


def test_prioritized_planning_reports_failure_in_a_dead_end() -> None:
    inst = instance(CORRIDOR, [(0, 0), (0, 4)], [(0, 4), (0, 0)])
    assert not plan(inst, PlanOptions(planner="prioritized", time_limit=0.3)).solved


def test_lns_refinement_never_makes_a_plan_worse() -> None:

    layout = ["........", "..#..#..", "........", "..#..#..", "........"]
    starts = [(0, 0), (0, 7), (4, 0), (4, 7), (2, 0), (2, 7)]
    goals = [(4, 7), (4, 0), (0, 7), (0, 0), (2, 7), (2, 0)]
    inst = instance(layout, starts, goals)
    p = prepare(inst)
    configs, solved = plan_pibt(p.lattice.nbr, p.dist, p.starts, p.goals, 1.0, 0)
    assert solved
    before = _sum_of_costs(configs, p.goals)
    better, _ = refine(p.lattice.nbr, p.dist, configs, p.goals, time.perf_counter() + 0.5, 0)
    validate_plan(inst, p.lattice.zones(better))
    assert _sum_of_costs(better, p.goals) <= before


def _sum_of_costs(configs: np.ndarray, goals: np.ndarray) -> int:
    away = configs != goals
    last = np.where(away.any(axis=0), configs.shape[0] - 1 - np.argmax(away[::-1], axis=0), -1)
    return int((last + 1).sum())


def test_lacam_with_lns_reaches_a_plan_on_a_dense_floor() -> None:
    layout = [".......", "..#.#..", ".......", "..#.#..", "......."]
    g_free = [(a, b) for a in range(5) for b in range(7) if layout[a][b] == "."]
    rng = np.random.default_rng(1)
    starts = [g_free[k] for k in rng.permutation(len(g_free))[:14]]
    goals = [g_free[k] for k in rng.permutation(len(g_free))[:14]]
    inst = instance(layout, starts, goals)
    result = plan(inst, PlanOptions(planner="lacam", time_limit=1.0))
    assert result.solved  # validated inside plan()
    assert result.sum_of_costs >= result.info["soc_lb"]


@pytest.mark.parametrize("name", list(PLANNERS))
def test_every_planner_finds_the_optimum_of_a_light_crossing(name) -> None:
    # Two AGVs reach (1, 2) at step 1: one must wait or go round once; the optimum is 6.
    inst = instance(OPEN, [(1, 1), (0, 2)], [(1, 4), (2, 2)])
    assert optimal_sum_of_loss(inst) == 6
    result = plan(inst, PlanOptions(planner=name, time_limit=1.0))
    assert result.solved and result.sum_of_costs == 6


@pytest.mark.parametrize("name", ["pibt", "prioritized", "lacam-first"])
def test_incomplete_or_first_plans_are_never_below_the_optimum(name) -> None:
    inst = instance(["...", ".#.", "..."], [(0, 0), (2, 2)], [(2, 2), (0, 0)])
    best = optimal_sum_of_loss(inst)
    result = plan(inst, PlanOptions(planner=name, time_limit=1.0))
    assert best is not None and result.solved and result.sum_of_costs >= best
