"""Closing and opening zones at random while a fleet runs keeps every bookkeeping promise.

Checked after every tick: each footprint lies only over zones its AGV holds, no two AGVs are
planned into one zone, each zone's head is the first of its queue, and each AGV is queued in
exactly the zones its plan owes (where it is, the zone behind, its exit or the zones it keeps
while it aborts, the exits of its maneuvers to come and its route). After everything opens
again, missions go on.
"""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from agvtwin.physical import AgvParams
from agvtwin.sim.engine import Setup, SimOptions, Simulation
from agvtwin.sim.link import LinkOptions
from agvtwin.sim.missions import listed_missions
from tests.planning.conftest import floor
from tests.sim.test_engine import _under


def _random_floor(rng: np.random.Generator) -> list[str]:
    rows, cols = [(3, 10), (5, 8), (4, 9)][int(rng.integers(3))]
    while True:
        free = np.ones((rows, cols), dtype=bool)
        for _ in range(int(rng.integers(0, rows * cols // 8))):
            free[rng.integers(rows), rng.integers(cols)] = False
        seen, todo = set(), [tuple(np.argwhere(free)[0])]
        while todo:  # one connected floor
            a, b = todo.pop()
            if (a, b) in seen or not (0 <= a < rows and 0 <= b < cols) or not free[a, b]:
                continue
            seen.add((a, b))
            todo += [(a + 1, b), (a - 1, b), (a, b + 1), (a, b - 1)]
        if len(seen) == free.sum():
            return ["".join("." if f else "#" for f in row) for row in free]


def _owed(sim: Simulation, i: int) -> Counter[int]:
    owed: Counter[int] = Counter([int(sim.fleet.zone[i])])
    if sim.fleet.behind[i] >= 0:
        owed[int(sim.fleet.behind[i])] += 1
    # left (or kept while braking), the twin not told yet: one place for each such release
    owed.update({v: k for (j, v), k in sim.link.in_flight.items() if j == i})
    if sim.fleet.cut_at[i] >= 0:
        owed.update(sim.fleet.kept[i])
    elif sim.fleet.exit[i] >= 0:
        owed[int(sim.fleet.exit[i])] += 1
    owed.update(e for _, _, e in sim.fleet.todo[i] if e >= 0)
    owed.update(e for e in sim.control.route[i] if isinstance(e, int))
    return owed


def _check(sim: Simulation) -> None:
    free = sim.setup.graph.free
    for i in range(sim.n):
        for a, b in _under(sim.state.x[i], sim.state.y[i], sim.params.footprint_radius, free.shape):
            v = sim.lattice.vertex_of_zone[a * free.shape[1] + b]
            assert free[a, b] and sim.control.reservations.head[v] == i, (
                f"t={sim.t:.1f}: AGV {i} over {(a, b)}"
            )
    assert len(set(sim.control.front.tolist())) == sim.n, (
        f"t={sim.t:.1f}: fronts {sim.control.front}"
    )
    have: list[Counter[int]] = [Counter() for _ in range(sim.n)]
    for v, q in enumerate(sim.control.reservations.queue):
        assert sim.control.reservations.head[v] == (q[0] if q else -1), (
            f"t={sim.t:.1f}: head of {v}"
        )
        for j in q:
            have[j][v] += 1
    for i in range(sim.n):
        assert have[i] == _owed(sim, i), f"t={sim.t:.1f}: AGV {i} queued {have[i]}"


@pytest.mark.parametrize(
    ("seed", "link"),
    [
        (20, LinkOptions()),
        (117, LinkOptions()),
        (3, LinkOptions()),
        (8, LinkOptions()),
        (5, LinkOptions(latency=0.5)),  # grants and releases on their way while zones close
        (6, LinkOptions(("first", "second"), latency=0.3, feedback=0.5)),
        # slow enough for AGVs to come back to zones before the twin heard they left them
        (29, LinkOptions(latency=3.0)),
        (17, LinkOptions(latency=8.0)),
        (20, LinkOptions(("first", "second"), latency=8.0, feedback=0.5)),
    ],
)
def test_random_closings_keep_every_zone_promise_and_missions_go_on(
    seed: int, link: LinkOptions
) -> None:
    rng = np.random.default_rng(seed)
    layout = _random_floor(rng)
    cells = [(a, b) for a, row in enumerate(layout) for b, c in enumerate(row) if c == "."]
    pick = rng.permutation(len(cells))
    stations = {name: cells[pick[k]] for k, name in enumerate("abcd")}
    starts = [cells[pick[4 + k]] for k in range(5)]
    times = np.cumsum(rng.exponential(6.0, 30))
    pairs = [rng.choice(4, 2, replace=False) for _ in times]
    missions = listed_missions(
        [(float(t), "abcd"[a], "abcd"[b]) for t, (a, b) in zip(times, pairs, strict=True)]
    )
    setup = Setup(floor(layout), stations, starts, [0] * len(starts), AgvParams(), missions)
    sim = Simulation(setup, SimOptions(duration=200.0, dwell=2.0, seed=seed, link=link))
    n_v = sim.lattice.n_vertices
    closed = np.zeros(n_v, dtype=bool)
    next_change, done_at_open = float(rng.uniform(2, 10)), -1
    while sim.t < 200.0:
        sim.tick()
        if sim.t < 100.0 and sim.t >= next_change:
            new = closed.copy()
            fast = int(np.argmax(sim.state.v))
            ahead = [int(sim.fleet.exit[fast])] + [
                e for e in sim.control.route[fast] if isinstance(e, int)
            ]
            choice = int(rng.integers(4))
            if choice == 0:  # just ahead of the fastest AGV
                new[ahead[min(len(ahead) - 1, int(rng.integers(2)))]] = ahead[0] >= 0
            elif choice == 1:  # where an AGV stands
                new[int(sim.fleet.zone[rng.integers(sim.n)])] = True
            elif choice == 2:  # a few anywhere
                new[rng.integers(n_v, size=int(rng.integers(1, 4)))] = True
            elif new.any():  # open one again
                new[rng.choice(np.flatnonzero(new))] = False
            if new.sum() <= 0.3 * n_v:
                sim.close_zones(new)
                closed = new
            quick = rng.random() < 0.3  # sometimes again before the last change settled
            next_change = sim.t + float(rng.uniform(0.1, 1.5) if quick else rng.uniform(2, 15))
        if sim.t >= 100.0 and done_at_open < 0:
            sim.close_zones(np.zeros(n_v, dtype=bool))
            done_at_open = sim.metrics.missions_completed
        _check(sim)
    assert sim.metrics.collisions == 0
    assert sim.metrics.missions_completed > done_at_open  # missions go on once all is open
