"""Build of the compiled core (``cagegrasp.quality._core``, C++17, pybind11).

Everything else about the package is in ``pyproject.toml``; setuptools reads both.  The
sources live beside the Python module they serve, in ``quality/cpp/``.
"""

import os
from glob import glob

from pybind11.setup_helpers import Pybind11Extension
from setuptools import setup

core = Pybind11Extension(
    "cagegrasp.quality._core",
    sources=[
        "quality/cpp/module.cpp",
        "quality/cpp/simplex.cpp",
        "quality/cpp/force_lp.cpp",
        "quality/cpp/bind_force_lp.cpp",
        "quality/cpp/kinematics.cpp",
        "quality/cpp/bind_kinematics.cpp",
        "quality/cpp/cuts.cpp",
        "quality/cpp/bind_cuts.cpp",
        "quality/cpp/search.cpp",
        "quality/cpp/measure.cpp",
        "quality/cpp/bind_measure.cpp",
        "quality/cpp/grasp_lp.cpp",
        "quality/cpp/bind_grasp_lp.cpp",
    ],
    include_dirs=["quality/cpp"],
    depends=sorted(glob("quality/cpp/*.hpp")),  # an edited header rebuilds what includes it
    cxx_std=17,
    # -pthread: measure_batch shares a batch of grasps among std::threads; -ffp-contract=off:
    # no multiply-add is fused, so the AVX2 clones of the simplex's loops (simplex.hpp,
    # CAGEGRASP_VECTORISED) give the bits of the baseline build
    # CAGEGRASP_NO_CLONES=1 in the environment: the baseline x86-64 code alone, no AVX2 clone
    # (.ci/run builds it beside the default to hold the two equal: tests/test_core_clones.py)
    extra_compile_args=["-O3", "-pthread", "-ffp-contract=off"]
    + (["-DCAGEGRASP_NO_CLONES"] if os.environ.get("CAGEGRASP_NO_CLONES") else []),
    extra_link_args=["-pthread"],
)

setup(ext_modules=[core])
