"""Escapes: a complete planner takes over where the step planner leaves an AGV stuck.

A step planner with a short horizon cannot see that two AGVs meeting head-on in a one-lane
corridor must go back to a passing bay, or that an AGV in a dead end must come out first so
that another can get in: each waits for the other for ever. When an AGV has not moved for a
while, an escape plans for it and the AGVs around it with LaCAM (complete: it finds a plan
whenever one exists) on a region around its shortest path: the stuck AGV goes to its target,
an AGV standing on that target goes to the stuck AGV's place, every other AGV in the region
returns to where it stood. The AGVs of the region then follow that plan, configuration by
configuration (turning first where their model needs it), until the stuck AGV is there; the
rest of the fleet stays out of the region meanwhile. The region grows until a plan is found.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from agvtwin.planning.lacam import plan_lacam
from agvtwin.planning.lattice import UNREACHABLE, Lattice, bfs_distances, distance_table

MARGINS = (2, 4, 8, 16)
"""Widths of the region around the stuck AGV's path that are tried, smallest first (the
region stays local: freezing the whole floor for one AGV would cost the fleet more)."""
REACH = 8
"""How far along its shortest path an escape takes the stuck AGV (at most)."""
TIME_LIMIT = 0.25
"""Seconds all LaCAM attempts of one escape may take together (at most)."""
IMPROVE = 0.02
"""Seconds LaCAM* may shorten its first plan (a short escape frees the region sooner)."""
FIRST_ITERS = 50_000
"""LaCAM iterations an escape may take when it must not depend on the clock (the regions are
small: at most :data:`MAX_GROUP` AGVs)."""
MAX_GROUP = 8
"""At most this many AGVs in an escape: more around one stuck AGV is congestion, not a
corridor or a dead end, and freezing their region costs the fleet more than it gains
(RANDOM-03, 400 AGVs: 4 escapes of crowded regions took throughput from 2.1 to 1.4)."""
SETBACKS = 8
"""Steps of its plan a group may fail to carry out before the escape is given up. A group can
be held up by something outside the plan (in the simulation, an AGV whose vehicle lags too
far behind its planned position waits); retried for ever, its escape would keep its region
closed to the rest of the fleet, and while any escape runs no rescue starts."""
F, R, C, W = range(4)


@dataclass
class Escape:
    """A plan for a group of AGVs, executed one configuration after the other.

    Attributes:
        agents: the AGVs of the group (indices into the fleet).
        region: the vertices the rest of the fleet must keep out of.
        configs: ``(T + 1, G)`` the group's vertices after each plan step.
        stuck: the AGV the escape is for, and ``target`` its target vertex.
    """

    agents: NDArray[np.int64]
    region: NDArray[np.int32]
    configs: NDArray[np.int32]
    stuck: int
    target: int
    cursor: int = field(default=1)
    whole: bool = False
    """A rescue of the whole fleet (:mod:`agvtwin.planning.rescue`), not a regional escape."""
    setbacks: int = 0
    """Steps the group did not carry out (see :data:`SETBACKS`)."""

    def done(self, vertices: NDArray[np.int32]) -> bool:
        """Whether the escape is over (the stuck AGV is on its target, or the plan is out)."""
        return bool(vertices[self.stuck] == self.target) or self.cursor >= len(self.configs)

    def actions(
        self,
        nbr: NDArray[np.int32],
        vertices: NDArray[np.int32],
        headings: NDArray[np.int64],
        turning: bool = True,
    ) -> NDArray[np.int8]:
        """The group's actions this step. MAPF_T (``turning``, actions F R C W): AGVs that move
        in the next plan step turn to face their next vertex; once all of them do, they all
        move forward together. 4-neighbour model (actions E S W N and 4 for waiting): the
        plan step itself."""
        here = vertices[self.agents]
        if not np.array_equal(here, self.configs[self.cursor - 1]):
            # the last step was not carried out (a late step: everyone waited): go back one
            self.setbacks += 1
            if (
                self.cursor >= 2
                and np.array_equal(here, self.configs[self.cursor - 2])
                and self.setbacks <= SETBACKS
            ):
                self.cursor -= 1
            else:  # off the plan, or held up: give it up, the step planner takes over again
                self.cursor = len(self.configs)
                return np.full(self.agents.size, W if turning else 4, dtype=np.int8)
        nxt = self.configs[self.cursor]
        moving = np.flatnonzero(nxt != here)
        out = np.full(self.agents.size, W if turning else 4, dtype=np.int8)
        ready = True
        for k in moving.tolist():
            want = int(np.flatnonzero(nbr[here[k]] == nxt[k])[0])
            if not turning:
                out[k] = want
                continue
            turn = (want - int(headings[self.agents[k]])) % 4
            if turn:
                out[k] = R if turn in (1, 2) else C
                ready = False
        if ready:
            if turning:
                out[moving] = F
            self.cursor += 1
        return out


def plan_escape(
    lattice: Lattice,
    vertices: NDArray[np.int32],
    stuck: int,
    target: int,
    seed: int = 0,
    targets: NDArray[np.int32] | None = None,
    time_limit: float = TIME_LIMIT,
    acyclic: bool = False,
    first: bool = False,
) -> Escape | None:
    """An escape for AGV ``stuck`` towards ``target`` (to at most :data:`REACH` vertices
    along its shortest path), or None when none is found.

    The others in the region are sent, first, as near to their own ``targets`` as the region
    allows (which helps them too, and keeps the problem solvable where "everyone back to
    where they were" is not: two AGVs cannot trade places across one passing bay), then,
    failing that, back to where they stand. ``acyclic``: no step moves AGVs in a cycle
    (see :func:`agvtwin.planning.lacam.plan_lacam`). ``first``: the first plan found within
    :data:`FIRST_ITERS` search iterations, with no clock at all, so that the result is the
    same on any machine (else the best found within the time limit).
    """
    nbr = lattice.nbr
    v_count = lattice.n_vertices
    to_target = bfs_distances(nbr, target)
    if to_target[vertices[stuck]] >= UNREACHABLE:
        return None
    path = _path(nbr, to_target, int(vertices[stuck]))[: REACH + 1]
    target = int(path[-1])  # past the blockage is enough: the step planner does the rest
    near = _multi_source(nbr, path)  # hops from the path
    agent_at = np.full(v_count, -1, dtype=np.int64)
    agent_at[vertices] = np.arange(vertices.size)
    deadline = math.inf if first else time.perf_counter() + min(time_limit, TIME_LIMIT)
    for margin in MARGINS:
        region = np.flatnonzero(near <= margin).astype(np.int32)
        group = agent_at[region]
        group = np.sort(group[group >= 0])
        if group.size > MAX_GROUP:
            return None
        sub, local = _sublattice(nbr, region)
        choices = [_stay_goals(vertices, group, stuck, target, agent_at)]
        if targets is not None:
            choices.insert(0, _toward_goals(nbr, vertices, targets, group, stuck, target, region))
        for goals in choices:
            left = deadline - time.perf_counter()
            if left <= 0:
                return None
            starts_l, goals_l = local[vertices[group]], local[goals]
            dist = distance_table(sub, goals_l)
            if (dist[np.arange(group.size), starts_l] >= UNREACHABLE).any():
                continue
            out = plan_lacam(
                sub.nbr, dist, starts_l, goals_l, math.inf if first else left, seed,
                star=not first, improve_for=IMPROVE, acyclic=acyclic,
                max_iters=FIRST_ITERS if first else None,
            )  # fmt: skip
            if out.solved and out.configs is not None:
                return Escape(group, region, region[out.configs], stuck, target)
    return None


def _stay_goals(
    vertices: NDArray[np.int32],
    group: NDArray[np.int64],
    stuck: int,
    target: int,
    agent_at: NDArray[np.int64],
) -> NDArray[np.int32]:
    """The stuck AGV to its target, an AGV on that target to the stuck AGV's place, every
    other AGV back where it stands."""
    goals = vertices[group].copy()
    goals[group == stuck] = target
    owner = agent_at[target]
    if owner >= 0 and owner != stuck:
        goals[group == owner] = vertices[stuck]
    return goals


def _toward_goals(
    nbr: NDArray[np.int32],
    vertices: NDArray[np.int32],
    targets: NDArray[np.int32],
    group: NDArray[np.int64],
    stuck: int,
    target: int,
    region: NDArray[np.int32],
) -> NDArray[np.int32]:
    """The stuck AGV to its target, every other AGV to the free region vertex nearest its own
    target (in turn, so that no two share one)."""
    goals = np.empty(group.size, dtype=np.int32)
    taken = {target}
    for k, agent in enumerate(group.tolist()):
        if agent == stuck:
            goals[k] = target
            continue
        d = bfs_distances(nbr, int(targets[agent]))[region].astype(np.int64)
        for v in region[np.argsort(d, kind="stable")].tolist():
            if v not in taken:
                goals[k] = v
                taken.add(v)
                break
    return goals


def _path(nbr: NDArray[np.int32], dist: NDArray[np.int32], start: int) -> NDArray[np.int32]:
    """The vertices of one shortest path from ``start`` down a distance table to its zero."""
    path = [start]
    v = start
    while dist[v] > 0:
        v = next(int(u) for u in nbr[v] if u >= 0 and dist[u] == dist[v] - 1)
        path.append(v)
    return np.array(path, dtype=np.int32)


def _multi_source(nbr: NDArray[np.int32], sources: NDArray[np.int32]) -> NDArray[np.int32]:
    """Hops from the nearest of ``sources`` to every vertex."""
    v_count = nbr.shape[0]
    dist = np.full(v_count, UNREACHABLE, dtype=np.int32)
    dist[sources] = 0
    frontier = np.unique(sources)
    level = 0
    while frontier.size:
        level += 1
        ahead = nbr[frontier].ravel()
        ahead = np.unique(ahead[ahead >= 0])
        ahead = ahead[dist[ahead] == UNREACHABLE]
        dist[ahead] = level
        frontier = ahead
    return dist


def _sublattice(
    nbr: NDArray[np.int32], region: NDArray[np.int32]
) -> tuple[Lattice, NDArray[np.int32]]:
    """The lattice of the region's vertices, and the map from vertex to its local id."""
    local = np.full(nbr.shape[0], -1, dtype=np.int32)
    local[region] = np.arange(region.size, dtype=np.int32)
    sub_nbr = np.where(nbr[region] >= 0, local[np.maximum(nbr[region], 0)], -1).astype(np.int32)
    sub = Lattice(local, region.astype(np.int64), np.ascontiguousarray(sub_nbr))
    return sub, local
