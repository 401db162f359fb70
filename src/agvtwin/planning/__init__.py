"""The second control layer: multi-agent path planning on the floor graph (paper section IV.C).

``plan(instance, options)`` runs a planner by name and returns a validated plan. The planners
range from the paper's own baseline (``paper``: Dijkstra per AGV plus waiting) to complete,
anytime search (``lacam``: LaCAM* with PIBT as its configuration generator).
"""

from agvtwin.planning.api import PLANNERS, plan
from agvtwin.planning.domain import Config, Instance, Plan, PlanOptions, PlanResult
from agvtwin.planning.validate import validate_plan

__all__ = [
    "PLANNERS",
    "Config",
    "Instance",
    "Plan",
    "PlanOptions",
    "PlanResult",
    "plan",
    "validate_plan",
]
