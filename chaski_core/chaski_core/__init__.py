"""Chaski core: plan model, STN engine, ICA-MAP, the component-STN baseline, dispatcher, benchmarks.

Pure algorithms: no ROS, no wall clock inside the logic.
"""

from .baseline import ComponentSTNSet, component_stns
from .compile import CompiledPlan, ica_map, load_compiled
from .errors import ChaskiError, CompiledPlanError, InfeasiblePlanError, NegativeCycle, PlanError, TraceError
from .plan import Activity, Constraint, Plan, load_plan, parse_plan

__all__ = [
    "Activity",
    "ChaskiError",
    "CompiledPlan",
    "CompiledPlanError",
    "ComponentSTNSet",
    "Constraint",
    "InfeasiblePlanError",
    "NegativeCycle",
    "Plan",
    "PlanError",
    "TraceError",
    "component_stns",
    "ica_map",
    "load_compiled",
    "load_plan",
    "parse_plan",
]

__version__ = "0.1.0"
