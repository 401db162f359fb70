"""Rescues: a complete plan for the whole fleet when the step planner stops making progress.

A step planner decides one step at a time; nothing in it guarantees that the fleet ever gets
out of a configuration where every local move makes things worse (AGVs queued into a dead
end that the one inside must leave, two streams head-on in a one-lane aisle). A regional
escape (:mod:`agvtwin.planning.escape`) resolves small knots; a rescue takes the whole fleet:
LaCAM (complete: it finds a plan whenever one exists and the search is given the iterations)
from where every AGV stands to a goal configuration where

- every AGV with a target is on it, the most urgent first when two share one (the others as
  near to it as free places allow, on open vertices where possible: not in a dead end, not
  in a lane);
- every AGV without a target stands on an open vertex (its own, if it is one): out of the way.

Where no such configuration can be reached (AGVs cannot pass each other on a ring or in a
lane, so their order along it never changes, and an AGV without work stands between another
and its target), the rescue falls back on PIBT with the most urgent AGV first and the others
pushed out of its way wherever they must go, until it stands on its target: on a floor where
every two neighbouring zones lie on a cycle this always gets there (PIBT's guarantee).

The AGVs then follow that plan (executed configuration by configuration, or, by the
simulation, put on their routes whole, where zone queues keep its order); the most urgent AGV
reaches its target, which is the progress the rescue proves.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from agvtwin.planning.escape import Escape
from agvtwin.planning.lacam import plan_lacam, rotates
from agvtwin.planning.lattice import UNREACHABLE, Lattice, distance_table
from agvtwin.planning.pibt import pibt_step, pibt_workspace, seed_kernels
from agvtwin.planning.topology import open_vertices

RESCUE_AGENTS = 64
"""Fleets up to this size are rescued whole (LaCAM solves such instances in milliseconds)."""
RESCUE_ITERS = 20_000
"""LaCAM* iterations a rescue may take when it must not depend on the clock (the first plan
LaCAM finds wanders; the iterations after it shorten it)."""
TIME_LIMIT = 0.5
"""Seconds a rescue may search (when the clock may decide)."""


def rescue_goals(
    nbr: NDArray[np.int32],
    vertices: NDArray[np.int32],
    targets: NDArray[np.int32],
    urgency: NDArray[np.float64],
    open_mask: NDArray[np.bool_],
) -> NDArray[np.int32]:
    """Distinct goals for a rescue (see the module docstring): in order of ``urgency``
    (lowest first), AGVs with a target take it if it is free; the others, and every AGV
    without a target, take the nearest free open vertex (from their target, or from where
    they stand), or the nearest free vertex where no open one is left."""
    n = vertices.size
    goals = np.full(n, -1, dtype=np.int32)
    taken = np.zeros(nbr.shape[0], dtype=np.bool_)
    busy = targets != vertices
    order = np.lexsort((urgency, ~busy))  # AGVs with work first, the most urgent first
    for i in order.tolist():
        if busy[i] and not taken[targets[i]]:
            goals[i] = targets[i]
            taken[targets[i]] = True
    for i in order.tolist():
        if goals[i] < 0:
            goals[i] = _nearest_free(nbr, int(targets[i]), taken, open_mask)
            taken[goals[i]] = True
    return goals


def plan_rescue(
    lattice: Lattice,
    vertices: NDArray[np.int32],
    targets: NDArray[np.int32],
    urgency: NDArray[np.float64],
    seed: int = 0,
    acyclic: bool = False,
    time_limit: float = TIME_LIMIT,
    first: bool = False,
    open_mask: NDArray[np.bool_] | None = None,
) -> Escape | None:
    """A rescue of the whole fleet as an :class:`~agvtwin.planning.escape.Escape` (its region
    the whole floor, its stuck AGV the most urgent one with a target), or None when LaCAM
    finds no plan within its budget. ``first``: the best plan within :data:`RESCUE_ITERS`
    iterations and no clock (the same on any machine); else the best within ``time_limit``.
    ``acyclic``: no step moves AGVs in a cycle."""
    nbr = lattice.nbr
    n = vertices.size
    busy = np.flatnonzero(targets != vertices)
    if n == 0 or busy.size == 0:
        return None
    mask = open_vertices(nbr) if open_mask is None else open_mask
    goals = rescue_goals(nbr, vertices, targets, urgency, mask)
    dist = distance_table(lattice, goals)
    if (dist[np.arange(n), vertices] >= UNREACHABLE).any():
        return None
    out = plan_lacam(
        nbr, dist, vertices.astype(np.int32), goals, math.inf if first else time_limit, seed,
        star=True, improve_for=None if first else 0.05, acyclic=acyclic,
        max_iters=RESCUE_ITERS if first else None,
    )  # fmt: skip
    stuck = int(busy[np.argmin(urgency[busy])])
    configs = out.configs
    if not out.solved or configs is None:
        configs = _push_through(lattice, vertices, targets, urgency, stuck, acyclic, seed)
        if configs is None:
            return None
        goals = configs[-1]
    # up to where the most urgent AGV is there: that is the progress; the step planner goes on
    there = int(np.flatnonzero(configs[:, stuck] == goals[stuck])[0])
    configs = configs[: max(there, 1) + 1]
    agents = np.arange(n, dtype=np.int64)
    region = np.arange(lattice.n_vertices, dtype=np.int32)
    return Escape(agents, region, configs.astype(np.int32), stuck, int(goals[stuck]), whole=True)


def _push_through(
    lattice: Lattice,
    vertices: NDArray[np.int32],
    targets: NDArray[np.int32],
    urgency: NDArray[np.float64],
    stuck: int,
    acyclic: bool,
    seed: int,
) -> NDArray[np.int32] | None:
    """PIBT steps with ``stuck`` first (then by urgency) until it stands on its target, the
    others heading for their targets where they can and pushed aside where they must; None
    when it does not get there within four times the floor's size in steps (or, with
    ``acyclic``, a step would move AGVs in a cycle)."""
    nbr = lattice.nbr
    n, v_count = vertices.size, lattice.n_vertices
    dist = distance_table(lattice, targets.astype(np.int32))
    order = np.argsort(urgency, kind="stable").astype(np.int32)
    order = np.concatenate([[stuck], order[order != stuck]]).astype(np.int32)
    ws = pibt_workspace(n, v_count)
    seed_kernels(seed)
    none = np.empty(0, dtype=np.int32)
    C = vertices.astype(np.int32).copy()
    configs = [C.copy()]
    goal = int(targets[stuck])
    for _ in range(4 * v_count):
        Q = np.empty(n, dtype=np.int32)
        pibt_step(nbr, dist, targets.astype(np.int32), C, order, none, none, 0, Q, **ws,
                  use_swap=True)  # fmt: skip
        if acyclic and rotates(C, Q, ws["occ_now"]):
            return None
        configs.append(Q.copy())
        C = Q
        if C[stuck] == goal:
            return np.array(configs, dtype=np.int32)
    return None


def _nearest_free(
    nbr: NDArray[np.int32], source: int, taken: NDArray[np.bool_], open_mask: NDArray[np.bool_]
) -> int:
    """The free open vertex nearest ``source`` (breadth first), else the nearest free one."""
    seen = np.zeros(nbr.shape[0], dtype=np.bool_)
    seen[source] = True
    frontier = [source]
    fallback = -1
    while frontier:
        for v in frontier:
            if not taken[v]:
                if open_mask[v]:
                    return v
                if fallback < 0:
                    fallback = v
        ahead = []
        for v in frontier:
            for u in nbr[v].tolist():
                if u >= 0 and not seen[u]:
                    seen[u] = True
                    ahead.append(u)
        frontier = ahead
    return fallback
