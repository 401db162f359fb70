"""EPIBT's operations and step kernel, guidance tables, and escapes."""

import heapq
import itertools
import math
import time

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from agvtwin.planning import epibt
from agvtwin.planning.escape import SETBACKS, Escape, plan_escape
from agvtwin.planning.guidance import STEP, lane_costs
from agvtwin.planning.lattice import (
    Lattice,
    bfs_distances,
    lattice_of,
    rotation_distances,
    weighted_distances,
    weighted_rotation_distances,
)
from agvtwin.planning.lifelong import EpibtPlanner, Goals
from tests.planning.conftest import floor

LETTERS = "FRCW"


def test_the_pool_keeps_one_operation_per_footprint_and_starts_with_all_wait() -> None:
    ops = epibt.operations(epibt.MAPF_T, 3)
    names = ["".join(LETTERS[a] for a in row) for row in ops]
    assert names[0] == "WWW" and len(names) == len(set(names)) == 31
    assert "RCW" not in names and "WWW" in names  # RC is a wait
    assert "CWW" in names and "WWC" not in names  # same cells: the one that acts first
    assert "FFR" in names and "FFW" in names  # same cells, but another heading at the end
    assert len(epibt.operations(epibt.MAPF, 2)) == 25  # every pair of moves differs


def test_carrying_an_operation_one_step_on_appends_a_wait() -> None:
    lat = lattice_of(floor(["...."]))
    model = epibt.mapf_t_model(lat)
    ops = epibt.operations(epibt.MAPF_T, 3)
    names = ["".join(LETTERS[a] for a in row) for row in ops]
    shift = epibt.shift_table(model, ops)
    assert names[shift[names.index("FFR")]] == "FRW"
    assert names[shift[names.index("RFF")]] == "FFW"
    assert shift[0] == 0


def test_an_edge_has_one_id_from_both_ends() -> None:
    lat = lattice_of(floor(["..", ".."]))
    model = epibt.mapf_t_model(lat)
    east_from_0 = model.edge[4 * 0 + 0, 0]
    west_from_1 = model.edge[4 * 1 + 2, 0]
    assert east_from_0 == west_from_1 >= 0
    assert model.succ[4 * 1 + 0, 0] == -1  # forward off the floor


def _conflict_free(before: np.ndarray, after: np.ndarray) -> bool:
    if np.unique(after).size != after.size:
        return False
    moved = {(int(a), int(b)) for a, b in zip(before, after, strict=True) if a != b}
    return not any((b, a) in moved for a, b in moved)


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    n=st.integers(1, 12),
    model=st.sampled_from([epibt.MAPF_T, epibt.MAPF]),
)
def test_every_step_is_conflict_free_and_stays_on_the_floor(seed: int, n: int, model: str) -> None:
    rng = np.random.default_rng(seed)
    free = rng.random((6, 7)) > 0.25
    free[0, :] = True  # keep enough room
    layout = ["".join("." if f else "#" for f in row) for row in free]
    lat = lattice_of(floor(layout))
    n = min(n, lat.n_vertices)
    planner = EpibtPlanner(lat, n, model=model, depth=3, seed=seed, think=0.01)
    vertex = rng.choice(lat.n_vertices, n, replace=False).astype(np.int32)
    heading = rng.integers(0, 4, n).astype(np.int64)
    for _ in range(15):
        targets = rng.choice(lat.n_vertices, n).astype(np.int32)
        act = planner.step(vertex, heading, Goals.only(targets))
        state = planner.model.states(vertex, heading)
        nxt = planner.model.succ[state, act]
        assert (nxt >= 0).all()
        after = planner.model.cell[nxt]
        assert _conflict_free(vertex, after)
        vertex = after.astype(np.int32)
        if model == epibt.MAPF_T:
            heading = planner.model.heading[nxt].astype(np.int64)


def _paths(planner: EpibtPlanner, states: np.ndarray) -> np.ndarray:
    """``(D + 1, N)`` cells of every AGV's chosen operation, step by step."""
    m, s = planner.model, states.copy()
    cells = [m.cell[s]]
    for t in range(planner.ops.shape[1]):
        s = m.succ[s, planner.ops[planner.desire, t]]
        cells.append(m.cell[s])
    return np.array(cells)


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(2, 14))
def test_the_local_search_only_keeps_changes_that_lower_the_weighted_scores(
    seed: int, n: int
) -> None:
    rng = np.random.default_rng(seed)
    free = rng.random((5, 6)) > 0.2
    free[0, :] = True
    lat = lattice_of(floor(["".join("." if f else "#" for f in row) for row in free]))
    n = min(n, lat.n_vertices)
    planner = EpibtPlanner(lat, n, seed=seed, think=math.inf, sweeps=1)  # no search in step
    vertex = rng.choice(lat.n_vertices, n, replace=False).astype(np.int32)
    heading = rng.integers(0, 4, n).astype(np.int64)
    planner.step(vertex, heading, Goals.only(rng.choice(lat.n_vertices, n).astype(np.int32)))
    states = planner.model.states(vertex, heading).astype(np.int32)
    weight = rng.random(n)
    who = np.arange(n)
    before = float((weight * planner.op_score[who, planner.desire]).sum())
    none = np.empty(0, dtype=np.int32)
    kept = epibt.epibt_lns(
        planner.model.succ, planner.model.cell, planner.model.edge, planner.ops, states,
        planner.cand, planner.n_cand, planner.op_score, weight, planner.desire,
        planner.used_pos, planner.used_edge, 50, none, time.perf_counter() + 0.02, seed, 0.3, 10**9,
    )  # fmt: skip
    after = float((weight * planner.op_score[who, planner.desire]).sum())
    assert after <= before and (kept == 0) == (after == before)
    paths = _paths(planner, states)
    for t in range(1, paths.shape[0]):
        assert _conflict_free(paths[t - 1], paths[t])
    assert (planner.used_pos == -1).all() and (planner.used_edge == -1).all()  # left clean


def test_an_agv_turns_round_for_a_target_behind_it() -> None:
    lat = lattice_of(floor(["....."]))
    planner = EpibtPlanner(lat, 1, lanes=None)
    act = planner.step(np.array([2], np.int32), np.zeros(1, np.int64), Goals.only(np.array([0])))
    assert LETTERS[act[0]] in "RC"


def test_an_agv_with_a_target_is_offered_only_operations_that_move_it() -> None:
    # AGV 0 heads for the cell where AGV 1 idles facing the floor's edge; restless, none of
    # AGV 0's candidates is a wait or a turn on the spot, and it takes one with a move
    lat = lattice_of(floor(["...", "..."]))
    planner = EpibtPlanner(lat, 2, lanes=None)
    vertex = np.array([0, 2], dtype=np.int32)
    heading = np.array([0, 3], dtype=np.int64)  # AGV 1 faces north, off the floor
    goals = Goals.only(np.array([2, 2], dtype=np.int32))
    planner.step(vertex, heading, goals)
    chosen = "".join(LETTERS[a] for a in planner.ops[planner.desire[0]])
    assert "F" in chosen
    assert all("F" in "".join(LETTERS[a] for a in planner.ops[k])
               for k in planner.cand[0, : planner.n_cand[0]])  # fmt: skip


def test_a_step_past_its_deadline_stops_sweeping_and_still_fits_together() -> None:
    # the clock is read inside a sweep: with the deadline gone, nobody is improved and every
    # AGV keeps the operation it came with (all-wait on the first step), which always fits
    lat = lattice_of(floor(["......", "......"]))
    planner = EpibtPlanner(lat, 3, lanes=None)
    vertex = np.array([0, 1, 2], dtype=np.int32)
    goals = Goals.only(np.array([11, 10, 9], dtype=np.int32))
    heading = np.zeros(3, dtype=np.int64)
    late = planner.step(vertex, heading, goals, deadline=time.perf_counter() - 1.0)
    assert [LETTERS[a] for a in late] == ["W", "W", "W"]
    on_time = planner.step(vertex, heading, goals)
    assert any(LETTERS[a] != "W" for a in on_time)


def test_an_agv_arrives_facing_the_way_to_its_next_errand() -> None:
    # target one cell east, next errand south of it: the last step of the way should not
    # need a turn afterwards, so it reaches the target and then turns at most once
    lat = lattice_of(floor(["...", "..."]))
    planner = EpibtPlanner(lat, 1, lanes=None)
    goals = Goals(np.array([1], np.int32), np.array([4], np.int32), np.zeros(1, np.int64))
    act = planner.step(np.array([0], np.int32), np.zeros(1, np.int64), goals)
    assert LETTERS[act[0]] == "F"
    best = "".join(LETTERS[a] for a in planner.ops[planner.cand[0, 0]])
    assert best.startswith("FRF")  # arrive, turn south, go on (not arrive and stand)


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_unit_weights_give_the_plain_rotation_distances(seed: int) -> None:
    rng = np.random.default_rng(seed)
    free = rng.random((5, 6)) > 0.3
    lat = lattice_of(floor(["".join("." if f else "#" for f in row) for row in free]))
    if not lat.n_vertices:
        return
    goal = int(rng.integers(lat.n_vertices))
    ones = np.ones((lat.n_vertices, 4), dtype=np.int32)
    plain = rotation_distances(lat.nbr, goal)
    assert np.array_equal(weighted_rotation_distances(lat.nbr, goal, ones, 1), plain)


def test_lanes_make_a_row_one_way_without_closing_it() -> None:
    lat = lattice_of(floor(["....", "...."]))
    cost = lane_costs(lat, 4, against=5)
    east, west = 0, 2
    assert cost[0, east] == STEP and cost[0, west] == 5  # row 0 runs east
    assert cost[4, west] == STEP and cost[4, east] == 5  # row 1 runs west
    d = weighted_rotation_distances(lat.nbr, 0, cost, STEP)
    assert d[4 * 3 + west] < 10**6  # against the lane is dearer, never impossible


# Shelves three zones wide and two deep, with one-zone aisles between them, four columns
# apart: by the index alike, every aisle would run the same way.
SHELVES = [
    "...............",
    "...###.###.###.",
    "...###.###.###.",
    "...............",
    "...###.###.###.",
    "...###.###.###.",
    "...............",
]


def test_neighbouring_aisles_run_opposite_ways_whatever_their_spacing() -> None:
    lat = lattice_of(floor(SHELVES))
    cost = lane_costs(lat, 15, against=5, against_aisle=20)
    at = lambda a, b: int(lat.vertex_of_zone[a * 15 + b])  # noqa: E731
    south, north = 1, 3
    aisles = [at(1, 6), at(1, 10), at(1, 14)]  # the one-zone aisles between shelves
    ways = [(int(cost[v, south]), int(cost[v, north])) for v in aisles]
    assert ways in ([(STEP, 20), (20, STEP), (STEP, 20)], [(20, STEP), (STEP, 20), (20, STEP)])
    assert cost[at(1, 0), south] in (STEP, 5) and cost[at(1, 0), north] in (STEP, 5)  # open
    assert cost[at(0, 4), 0] == STEP and cost[at(3, 4), 2] == STEP  # rows still alternate


def test_random_floors_keep_lanes_by_the_index() -> None:
    rng = np.random.default_rng(3)
    free = rng.random((12, 12)) > 0.2
    lat = lattice_of(floor(["".join("." if f else "#" for f in row) for row in free]))
    row, col = np.divmod(lat.zone_of_vertex, 12)
    cost = lane_costs(lat, 12)
    assert np.array_equal(cost[:, 0] == STEP, row % 2 == 0)
    assert np.array_equal(cost[:, 1] == STEP, col % 2 == 0)


def _dijkstra(nbr: np.ndarray, goal: int, cost: np.ndarray) -> np.ndarray:
    dist = np.full(nbr.shape[0], 2**30, dtype=np.int64)
    dist[goal] = 0
    queue = [(0, goal)]
    while queue:
        c, v = heapq.heappop(queue)
        if c > dist[v]:
            continue
        for d in range(4):
            u = nbr[v, (d + 2) % 4]  # u moves into v heading d
            if u >= 0 and c + cost[u, d] < dist[u]:
                dist[u] = c + cost[u, d]
                heapq.heappush(queue, (int(dist[u]), int(u)))
    return dist


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_vertex_tables_on_lanes_are_the_cheapest_ways(seed: int) -> None:
    rng = np.random.default_rng(seed)
    free = rng.random((6, 7)) > 0.3
    lat = lattice_of(floor(["".join("." if f else "#" for f in row) for row in free]))
    if not lat.n_vertices:
        return
    goal = int(rng.integers(lat.n_vertices))
    cost = rng.integers(1, 12, size=(lat.n_vertices, 4)).astype(np.int32)
    assert np.array_equal(weighted_distances(lat.nbr, goal, cost), _dijkstra(lat.nbr, goal, cost))
    ones = np.ones_like(cost)
    assert np.array_equal(weighted_distances(lat.nbr, goal, ones), bfs_distances(lat.nbr, goal))


def _head_on_escape() -> tuple[Lattice, np.ndarray, Escape]:
    """Two AGVs head-on in a corridor with one bay: the escape for AGV 0 to the far end."""
    lat = lattice_of(floor(["#.#####", "......."]))
    at = lambda a, b: int(lat.vertex_of_zone[a * 7 + b])  # noqa: E731
    vertices = np.array([at(1, 2), at(1, 3)], dtype=np.int32)
    out = plan_escape(lat, vertices, 0, at(1, 6))
    assert out is not None
    return lat, vertices, out


def test_an_escape_takes_an_agv_past_one_coming_head_on_in_a_corridor() -> None:
    lat, vertices, out = _head_on_escape()
    configs = lat.vertices(lat.zones(out.configs))
    assert configs[0].tolist() == vertices[out.agents].tolist()
    row = int(np.flatnonzero(out.agents == 0)[0])
    assert configs[-1, row] == out.target != vertices[0]
    for before, after in itertools.pairwise(configs):
        assert _conflict_free(before, after)
        assert all(a == b or b in lat.nbr[a] for a, b in zip(before, after, strict=True))


def test_an_escape_repeats_a_step_that_was_not_carried_out() -> None:
    lat, vertices, out = _head_on_escape()
    headings = np.zeros(2, dtype=np.int64)
    # walk the plan until some AGV moves, then pretend that step was late (nobody moved)
    for _ in range(20):
        before = out.cursor
        act = out.actions(lat.nbr, vertices, headings)
        if out.cursor > before:
            break
        for k, agent in enumerate(out.agents.tolist()):
            headings[agent] = (headings[agent] + {0: 0, 1: 1, 2: 3, 3: 0}[int(act[k])]) % 4
    moving = out.cursor
    again = out.actions(lat.nbr, vertices, headings)  # the same positions as before
    assert out.cursor == moving and (again == act).all()


def test_an_escape_whose_group_stays_held_up_is_given_up() -> None:
    lat, vertices, out = _head_on_escape()
    # 4-neighbour model: every call moves someone; nobody ever does (held up outside it)
    for _ in range(SETBACKS + 1):
        assert not out.done(vertices)
        out.actions(lat.nbr, vertices, np.zeros(2, dtype=np.int64), turning=False)
    out.actions(lat.nbr, vertices, np.zeros(2, dtype=np.int64), turning=False)
    assert out.done(vertices)  # its region opens again, and a rescue may start


def test_an_idle_agv_makes_way_for_a_busy_one() -> None:
    lat = lattice_of(floor(["#.###", "....."]))
    at = lambda a, b: int(lat.vertex_of_zone[a * 5 + b])  # noqa: E731
    planner = EpibtPlanner(lat, 2)
    vertex = np.array([at(1, 0), at(1, 2)], dtype=np.int32)  # AGV 1 idles in the way
    heading = np.zeros(2, dtype=np.int64)
    for _ in range(120):  # the window cannot see the bay behind: an escape must do it
        goals = Goals.only(np.array([at(1, 4), vertex[1]], dtype=np.int32))
        act = planner.step(vertex, heading, goals)
        nxt = planner.model.succ[planner.model.states(vertex, heading), act]
        vertex = planner.model.cell[nxt].astype(np.int32)
        heading = planner.model.heading[nxt].astype(np.int64)
        if vertex[0] == at(1, 4):
            break
    assert vertex[0] == at(1, 4) and planner.escapes >= 1
