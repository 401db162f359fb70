"""Lifelong planning with turning (MAPF_T): one step at a time, AGVs that keep getting tasks.

This first engine follows the League of Robot Runners' default approach: PIBT chooses a next
cell for every AGV towards its current target (distance tables per target, cached); an AGV
facing its cell moves forward, the others turn towards it; a forward move is kept only when
the cell's occupant moves away too (cycles are fine), so every step is valid by construction.
A neighbour cell is ranked by its distance plus the turns needed to face it, and waiting away
from the target ranks below any move that gets nearer. Like PIBT it can livelock in dead
ends and it congests at high density: a complete, windowed engine is the next step.
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np
from numpy.typing import NDArray

from agvtwin.planning.lattice import Lattice, bfs_distances
from agvtwin.planning.pibt import pibt_step, pibt_workspace, seed_kernels

# Heading order E, S, W, N, as in LoRR; lattice.nbr uses the same order.
TURN_TO = {1: "R", 2: "R", 3: "C"}  # (wanted - heading) % 4 -> action (180 degrees: turn right)
TURN_COST = np.array([0, 1, 2, 1], dtype=np.int32)  # steps of turning for (wanted - heading) % 4


class DistanceCache:
    """BFS distance rows by target vertex, least recently used ones dropped first."""

    def __init__(self, lattice: Lattice, capacity: int = 4096) -> None:
        self.lattice = lattice
        self.capacity = capacity
        self.rows: OrderedDict[int, NDArray[np.int32]] = OrderedDict()

    def row(self, target: int) -> NDArray[np.int32]:
        """Distances from every vertex to ``target``."""
        found = self.rows.get(target)
        if found is not None:
            self.rows.move_to_end(target)
            return found
        row = bfs_distances(self.lattice.nbr, target)
        self.rows[target] = row
        if len(self.rows) > self.capacity:
            self.rows.popitem(last=False)
        return row


class StepPlanner:
    """Chooses every AGV's action for one step (vertex ids, headings 0..3)."""

    def __init__(self, lattice: Lattice, n_agents: int, seed: int = 0) -> None:
        self.lattice = lattice
        self.cache = DistanceCache(lattice)
        v = lattice.n_vertices
        self.prio = np.zeros(n_agents, dtype=np.float64)
        self.rng = np.random.default_rng(seed)
        self.prio += self.rng.random(n_agents) * 1e-3
        seed_kernels(seed)  # PIBT's tie-breaking draws from numba's own generator
        self.ws = pibt_workspace(n_agents, v)
        self.empty = np.empty(0, dtype=np.int32)

    def step(
        self, pos: NDArray[np.int32], heading: NDArray[np.int64], targets: NDArray[np.int32]
    ) -> list[str]:
        """Actions (F, R, C, W) that take every AGV towards its target without a conflict."""
        n = pos.size
        dist = np.stack([self.cache.row(int(t)) for t in targets]) if n else np.empty((0, 0))
        dist = dist.astype(np.int32, copy=False)
        # Turning costs steps: rank each neighbour cell by the turns needed to face it plus
        # its distance, so that an AGV keeps its heading on ties instead of spinning.
        near = self.lattice.nbr[pos]
        turns = TURN_COST[(np.arange(4)[None, :] - heading[:, None]) % 4]
        rows, dirs = np.nonzero(near >= 0)
        dist[rows, near[rows, dirs]] += turns[rows, dirs]
        # Waiting away from the target gains nothing, while a turn makes progress: rank staying
        # below any move that gets nearer, however many turns it needs.
        here = np.arange(pos.size)
        away = dist[here, pos] > 0
        dist[here[away], pos[away]] += int(TURN_COST.max())
        at_target = pos == targets
        self.prio[~at_target] += 1.0
        self.prio[at_target] -= np.floor(self.prio[at_target])
        order = np.argsort(-self.prio, kind="stable").astype(np.int32)
        nxt = np.empty(n, dtype=np.int32)
        pibt_step(
            self.lattice.nbr,
            dist,
            targets.astype(np.int32),
            pos.astype(np.int32),
            order,
            self.empty,
            self.empty,
            0,
            nxt,
            self.ws["occ_now"],
            self.ws["occ_next"],
            self.ws["touched"],
            self.ws["agent"],
            self.ws["cursor"],
            self.ws["count"],
            self.ws["cand"],
            self.ws["partner"],
            True,
        )
        return to_actions(self.lattice.nbr, pos, heading, nxt)


def to_actions(
    nbr: NDArray[np.int32],
    pos: NDArray[np.int32],
    heading: NDArray[np.int64],
    nxt: NDArray[np.int32],
) -> list[str]:
    """Turn chosen next cells into actions; keep F only where the cell is being vacated."""
    n = pos.size
    actions = ["W"] * n
    forward = np.zeros(n, dtype=bool)
    for i in range(n):
        if nxt[i] == pos[i]:
            continue
        want = int(np.flatnonzero(nbr[pos[i]] == nxt[i])[0])
        turn = (want - int(heading[i])) % 4
        if turn == 0:
            forward[i] = True
        else:
            actions[i] = TURN_TO[turn]
    occupant = {int(pos[i]): i for i in range(n)}
    changed = True
    while changed:  # an AGV may only move into a cell whose occupant moves on as well
        changed = False
        for i in np.flatnonzero(forward).tolist():
            j = occupant.get(int(nxt[i]))
            if j is not None and not forward[j]:
                forward[i] = False
                changed = True
    for i in np.flatnonzero(forward).tolist():
        actions[i] = "F"
    return actions
