"""cagegrasp: a caging-aware grasp planner.

Subpackages
-----------
cagegrasp.quality
    The robustness measure of Makita & Makihara (pure numerics: numpy + HiGHS).
cagegrasp.objects
    Meshes, mass properties, built-in objects and hand models.
cagegrasp.planner
    Sampler, collision checks, ranking, escape search and the ``cagegrasp`` command line.

Importing :mod:`cagegrasp` is cheap: the subpackages are imported on first use, and so is
``__version__``: the installed package's version (``pyproject.toml`` holds the one copy), read
from its metadata when first asked for.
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


def __getattr__(name: str) -> str:
    """``__version__``, read once from the installed package's metadata (PEP 562: importing
    :mod:`importlib.metadata` takes longer than ``cagegrasp evaluate`` needs to start)."""
    if name == "__version__":
        from importlib.metadata import PackageNotFoundError, version

        try:
            value = version("cagegrasp")
        except PackageNotFoundError:  # pragma: no cover - the mapped folders need an install
            value = "0+unknown"
        globals()["__version__"] = value
        return value
    raise AttributeError(f"module 'cagegrasp' has no attribute {name!r}")
