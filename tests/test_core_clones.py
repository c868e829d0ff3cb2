"""The compiled core's two code paths give the same bits: the AVX2 clones of the simplex's hot
loops (picked at load on a CPU that has AVX2) and the baseline x86-64 code (every other CPU).

``.ci/run`` builds the core a second time with ``CAGEGRASP_NO_CLONES=1`` (the baseline alone)
and names it in ``CAGEGRASP_BASELINE_CORE``; this test then evaluates the same grasps (Table
1, the 3D T, seeded random 3D grasps of 3 and 8 contacts) in a fresh process with each build
and compares the results' JSON form (all but the timings: the LP and node counts too), every
float to the last bit.  Without that variable it is skipped (a plain checkout has one build)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

BASELINE = os.environ.get("CAGEGRASP_BASELINE_CORE")

SCRIPT = r"""
import importlib.util, json, sys
path = sys.argv[1]
if path != "-":  # the baseline build, loaded as the package's core before anything imports it
    spec = importlib.util.spec_from_file_location("cagegrasp.quality._core", path)
    core = importlib.util.module_from_spec(spec)
    sys.modules["cagegrasp.quality._core"] = core
    spec.loader.exec_module(core)
import numpy as np
from cagegrasp.quality import _core, robustness
from cagegrasp.quality.random_grasps import random_grasp
from cagegrasp.planner.paper import paper_cases, t_case_3d
grasps = [c.grasp for c in paper_cases()] + [t_case_3d(True).grasp, t_case_3d(False).grasp]
rng = np.random.default_rng(7)
grasps += [random_grasp(rng, 3, 3) for _ in range(12)] + [random_grasp(rng, 3, 8) for _ in range(3)]
out = []
for g in grasps:
    d = robustness(g, "paper" if g.dimension == 2 else "uniform:76:1").to_dict()
    d.pop("timings")  # wall-clock: the one field that is not the answer
    out.append(d)
print(json.dumps({"file": _core.__file__, "clones": bool(_core.VECTORISED_CLONES), "out": out}))
"""


def _run(core: str) -> dict:
    import json

    proc = subprocess.run(
        [sys.executable, "-c", SCRIPT, core], capture_output=True, text=True, timeout=600
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout)


@pytest.mark.slow
@pytest.mark.skipif(BASELINE is None, reason="no baseline build (CAGEGRASP_BASELINE_CORE)")
def test_the_baseline_build_gives_the_bits_of_the_default():
    default, baseline = _run("-"), _run(BASELINE)
    assert baseline["file"] == BASELINE and default["file"] != BASELINE  # two builds ran
    assert not baseline["clones"]
    assert len(default["out"]) == len(baseline["out"]) > 20
    for k, (a, b) in enumerate(zip(default["out"], baseline["out"], strict=True)):
        assert a == b, f"grasp {k}: the builds differ"
