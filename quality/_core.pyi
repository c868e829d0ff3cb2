# The compiled core (quality/cpp, pybind11): its names are Any to the type checker.  The
# Python wrappers that call it (lp.py, kinematics.py, cuts.py, search.py) state the types.
from typing import Any

def __getattr__(name: str) -> Any: ...
