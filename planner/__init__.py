"""The planner: sampler, FCL collision checks, ranking, the paper's examples and the
``cagegrasp`` command line (the OMPL escape search is to come).

Names are imported on first use (PEP 562), so that ``cagegrasp evaluate`` starts without
loading what it does not need.
"""

from importlib import import_module

_LAZY = {
    "PaperCase": "cagegrasp.planner.paper",
    "paper_cases": "cagegrasp.planner.paper",
    "paper_values": "cagegrasp.planner.paper",
    "square_case": "cagegrasp.planner.paper",
    "t_case_2d": "cagegrasp.planner.paper",
    "t_case_3d": "cagegrasp.planner.paper",
    "main": "cagegrasp.planner.cli",
    "plan": "cagegrasp.planner.plan",
    "PlanResult": "cagegrasp.planner.plan",
    "write_json_atomic": "cagegrasp.planner.plan",
    "Candidate": "cagegrasp.planner.sampler",
    "candidates": "cagegrasp.planner.sampler",
    "edge_midpoints": "cagegrasp.planner.sampler",
    "surface_points": "cagegrasp.planner.sampler",
    "CollisionChecker": "cagegrasp.planner.collision",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'cagegrasp.planner' has no attribute {name!r}")
