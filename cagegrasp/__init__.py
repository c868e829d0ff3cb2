"""cagegrasp: a caging-aware grasp planner.

Subpackages
-----------
cagegrasp.quality
    The robustness measure of Makita & Makihara (pure numerics: numpy + HiGHS).
cagegrasp.objects
    Meshes, mass properties, built-in objects and hand models.
cagegrasp.planner
    Sampler, collision checks, ranking, escape search and the ``cagegrasp`` command line.

Importing :mod:`cagegrasp` is cheap: the subpackages are imported on first use.
"""

from cagegrasp.errors import (
    CagegraspError,
    ExtraMissingError,
    InputError,
    MeshError,
    SolverError,
    SpecError,
    WorkerError,
    WriteError,
)

__version__ = "0.1.0"

__all__ = [
    "CagegraspError",
    "ExtraMissingError",
    "InputError",
    "MeshError",
    "SolverError",
    "SpecError",
    "WorkerError",
    "WriteError",
    "__version__",
]
