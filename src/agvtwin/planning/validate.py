"""The plan validator: the test oracle, and the guard every plan passes before it leaves a planner.

A plan is valid when it starts at the starts and ends at the goals, every step of every AGV is a
wait or a move to a neighbouring free zone (an edge of H), no two AGVs are in one zone at one
step (vertex conflict), and no two AGVs swap zones across one border (swap conflict). Following
into a zone that is being vacated, and rotating cycles of three or more, are allowed, as in the
MAPF literature and the League of Robot Runners.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from agvtwin.errors import PlanValidationError
from agvtwin.floor.graph import FloorGraph
from agvtwin.planning.domain import Instance, Plan


def validate_plan(instance: Instance, plan: Plan) -> None:
    """Check a plan against its instance.

    Raises:
        PlanValidationError: naming the first broken rule, the step and the AGVs.
    """
    plan = np.asarray(plan)
    if not np.issubdtype(plan.dtype, np.integer):
        raise PlanValidationError(f"a plan holds zone indices (integers), not {plan.dtype}")
    plan = plan.astype(np.int64)
    n_agents = instance.n_agents
    if plan.ndim != 2 or plan.shape[1] != n_agents or plan.shape[0] < 1:
        raise PlanValidationError(f"a plan for {n_agents} AGVs must have shape (T+1, {n_agents})")
    graph = instance.graph
    if not np.array_equal(plan[0], instance.starts):
        i = int(np.flatnonzero(plan[0] != instance.starts)[0])
        raise PlanValidationError(f"AGV {i} starts at {graph.zone(int(plan[0, i]))}, not its start")
    if not np.array_equal(plan[-1], instance.goals):
        i = int(np.flatnonzero(plan[-1] != instance.goals)[0])
        raise PlanValidationError(f"AGV {i} ends at {graph.zone(int(plan[-1, i]))}, not its goal")
    on_free = _free_at(graph, plan)
    if not on_free.all():
        t, i = np.argwhere(~on_free)[0]
        raise PlanValidationError(f"AGV {i} is on a zone that is not free at step {t}")
    m = graph.shape[1]
    a, b = np.divmod(plan, m)
    steps = np.abs(np.diff(a, axis=0)) + np.abs(np.diff(b, axis=0))
    if (steps > 1).any():
        t, i = np.argwhere(steps > 1)[0]
        here, there = graph.zone(int(plan[t, i])), graph.zone(int(plan[t + 1, i]))
        raise PlanValidationError(
            f"AGV {i} jumps from {here} to {there} at step {t}: not a neighbouring zone"
        )
    ordered = np.sort(plan, axis=1)
    clash = ordered[:, 1:] == ordered[:, :-1]
    if clash.any():
        t, k = np.argwhere(clash)[0]
        zone = int(ordered[t, k])
        agents = np.flatnonzero(plan[t] == zone).tolist()
        raise PlanValidationError(f"AGVs {agents} are both in zone {graph.zone(zone)} at step {t}")
    size = graph.n_zones
    for t in range(plan.shape[0] - 1):
        moved = plan[t] != plan[t + 1]
        if not moved.any():
            continue
        forward = plan[t][moved] * size + plan[t + 1][moved]
        backward = plan[t + 1][moved] * size + plan[t][moved]
        crossing = np.intersect1d(forward, backward)
        if crossing.size:
            u, v = divmod(int(crossing[0]), size)
            agents = np.flatnonzero(moved & ((plan[t] == u) | (plan[t] == v))).tolist()
            raise PlanValidationError(
                f"AGVs {agents} swap zones {graph.zone(u)} and {graph.zone(v)} at step {t}"
            )


def _free_at(graph: FloorGraph, plan: Plan) -> NDArray[np.bool_]:
    """True where the zone of a plan entry exists and is free."""
    free = graph.free.ravel()
    inside = (plan >= 0) & (plan < free.size)
    out = np.zeros(plan.shape, dtype=bool)
    out[inside] = free[plan[inside]]
    return out
