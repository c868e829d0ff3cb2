"""The planner: sampler, FCL collision checks, ranking, the grasps document, the OMPL escape
search, pictures, the paper's examples and the ``cagegrasp`` command line.

Names are imported on first use (PEP 562), so that ``cagegrasp evaluate`` starts without
loading what it does not need.
"""

from importlib import import_module

_LAZY = {
    "Candidate": "cagegrasp.planner.sampler",
    "CollisionChecker": "cagegrasp.planner.hands",
    "DocumentGrasp": "cagegrasp.planner.document",
    "EscapeProblem": "cagegrasp.planner.escape",
    "EscapeResult": "cagegrasp.planner.escape",
    "FileFrame": "cagegrasp.planner.record",
    "GraspRecord": "cagegrasp.planner.record",
    "GraspsDocument": "cagegrasp.planner.document",
    "HAND_KINDS": "cagegrasp.planner.hands",
    "HandCandidate": "cagegrasp.planner.hands.urdf_closing",
    "HandKind": "cagegrasp.planner.hands",
    "HandPlacer": "cagegrasp.planner.hands.urdf_closing",
    "PaperCase": "cagegrasp.planner.paper",
    "PlanResult": "cagegrasp.planner.planning",
    "PlanSettings": "cagegrasp.planner.planning",
    "PlannedGrasp": "cagegrasp.planner.planning",
    "SCHEMA": "cagegrasp.planner.document",
    "Scene": "cagegrasp.planner.scene",
    "agreement": "cagegrasp.planner.escape",
    "edge_midpoints": "cagegrasp.planner.sampler",
    "escape_search": "cagegrasp.planner.escape",
    "hand_kind": "cagegrasp.planner.hands",
    "hand_stream": "cagegrasp.planner.hands.urdf_closing",
    "load_document": "cagegrasp.planner.document",
    "main": "cagegrasp.planner.cli",
    "paper_cases": "cagegrasp.planner.paper",
    "paper_values": "cagegrasp.planner.paper",
    "plan": "cagegrasp.planner.planning",
    "plan_document": "cagegrasp.planner.document",
    "rank_order": "cagegrasp.planner.ranking",
    "square_case": "cagegrasp.planner.paper",
    "surface_points": "cagegrasp.planner.sampler",
    "t_case_2d": "cagegrasp.planner.paper",
    "t_case_3d": "cagegrasp.planner.paper",
    "write_document": "cagegrasp.planner.document",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'cagegrasp.planner' has no attribute {name!r}")
