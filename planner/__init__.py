"""The planner: the paper's examples, the ``cagegrasp`` command line and (to come) the sampler,
collision checks, ranking and escape search.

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
}

__all__ = sorted(_LAZY)


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'cagegrasp.planner' has no attribute {name!r}")
