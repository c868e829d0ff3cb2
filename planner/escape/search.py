"""The escape search, parent side: the problem, the result, and the worker process that runs
the search under hard limits.

Every search runs in a fresh Python process (:mod:`cagegrasp.planner.escape.worker`): OMPL
takes its seed only before any planner or sampler exists, so a fresh process is what makes the
same seed give the same result.  The worker

* is started isolated from the working directory (``python -P``: a ``statistics.py`` where
  the user runs ``cagegrasp escape`` is not imported);
* ends with its parent (:func:`cagegrasp.planner.workers.die_with_parent`), and ignores Ctrl-C
  (the parent kills it);
* has a hard limit per planner call (:data:`RUN_GRACE_S` beyond ``time_limit``, enforced by
  ``SIGALRM`` inside the worker even if a planner ignores its own termination condition) and
  the parent a hard limit on the whole search (:func:`hard_limit_s`);
* reports bad input as exit code 2 (:class:`~cagegrasp.errors.InputError` here) and anything
  else, a crash, a signal, an overrun, as a :class:`~cagegrasp.errors.WorkerError` with its
  cause.
"""

from __future__ import annotations

import json
import math
import os
import pickle
import signal
import subprocess
import sys
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from cagegrasp import interrupts
from cagegrasp.errors import InputError, WorkerError
from cagegrasp.objects.hands import HandModel
from cagegrasp.objects.meshes import ObjectModel
from cagegrasp.planner.sampler import Candidate
from cagegrasp.planner.scene import Scene

if TYPE_CHECKING:
    from cagegrasp.planner.record import GraspView, PlanView

__all__ = [
    "ENERGY_STEPS",
    "MAX_TIME_S",
    "PLANNERS",
    "RUN_GRACE_S",
    "EscapeProblem",
    "EscapeResult",
    "escape_search",
    "hard_limit_s",
    "planner_calls",
]

PLANNERS = ("rrtconnect", "rrt", "rrtstar", "bitstar")

#: Bisection steps of the escape energy.
ENERGY_STEPS = 7

#: Largest ``--time`` accepted per planner call, s.  A search is a cross-check; an hour per
#: call is beyond any use and most likely a typo.
MAX_TIME_S = 3600.0

#: Largest ``--runs``.
MAX_RUNS = 1000

#: Time a planner call may take beyond its ``time_limit`` before the worker is stopped, s:
#: the deterministic probes before it and the description of the path after it (both bounded
#: by the path resolution, well under a second on the built-in objects) fit many times over.
RUN_GRACE_S = 10.0

#: Time allowed for the worker to start (imports, about 0.6 s here) and build the problem
#: (a BVH of the mesh), s, on a loaded machine.
STARTUP_S = 60.0


@dataclass(frozen=True)
class EscapeProblem:
    """What the escape search needs of one grasp: the object, the hand's finger bodies at the
    placement, the scene and gravity.  Sent to the worker as it is (pickled).

    Attributes
    ----------
    obj : ObjectModel
    hand : HandModel
    candidate : Candidate
        The placement (COM frame, m).
    scene : Scene
    gravity : ndarray, shape (d,)
        m/s^2.
    """

    obj: ObjectModel
    hand: HandModel
    candidate: Candidate
    scene: Scene
    gravity: np.ndarray

    @classmethod
    def of(cls, planned: PlanView, grasp: GraspView) -> EscapeProblem:
        """The problem of one grasp of a plan (:class:`~cagegrasp.planner.record.PlanView`:
        a :class:`~cagegrasp.planner.planning.PlanResult`, or a
        :class:`~cagegrasp.planner.document.GraspsDocument`, its object rebuilt as planned)
        and one of its grasps (:class:`~cagegrasp.planner.record.GraspView`: a
        :class:`~cagegrasp.planner.planning.PlannedGrasp` or a
        :class:`~cagegrasp.planner.record.GraspRecord`): the plan's ``object``, ``hand``,
        ``scene`` and ``gravity`` (m/s^2), and the grasp's ``candidate`` (COM frame, m)."""
        return cls(
            planned.object,
            planned.hand,
            grasp.candidate,
            planned.scene,
            np.asarray(planned.gravity, dtype=float),
        )


@dataclass
class EscapeResult:
    """Outcome of an escape search (JSON form: :meth:`to_dict`).

    Attributes
    ----------
    escaped : bool
        An escape path was found in some run.
    runs, successes : int
    time_limit_s : float
        Per run.
    planner : str
    seed : int
    success_rate : float
    median_time_s : float or None
        Median wall time of the successful runs (the only timing in the result).
    path : list of list of float or None
        The shortest escape path found: object poses (SE(2): x, y, yaw; SE(3): x, y, z and a
        quaternion x, y, z, w), COM frame of the start, m and rad.
    min_clearance : float or None
        Smallest distance between the object and the (shrunk) finger bodies along that path, m.
    energy : float or None
        Escape energy, J: ``None`` without ``energy=True`` or when no escape was found.
    energy_bracket : list of float or None
        ``[lo, hi]`` the bisection ended on, J.
    goal_radius_m, clearance_m : float
    verdict : str
    """

    escaped: bool
    runs: int
    successes: int
    time_limit_s: float
    planner: str
    seed: int
    success_rate: float
    median_time_s: float | None
    path: list | None
    min_clearance: float | None
    energy: float | None
    energy_bracket: list | None
    goal_radius_m: float
    clearance_m: float
    verdict: str

    def to_dict(self, timings: bool = True) -> dict:
        """JSON form; ``timings=False`` leaves out ``median_time_s`` (for the grasps
        document, which holds no timings)."""
        out = asdict(self)
        if not timings:
            del out["median_time_s"]
        return out


def planner_calls(runs: int, energy: bool) -> int:
    """Planner calls a search makes at most: ``runs``, and with the energy one more attempt
    batch per bisection step (each ``max(1, runs // 2)`` calls)."""
    tries = max(1, runs // 2)
    return runs + ((1 + ENERGY_STEPS) * tries if energy else 0)


def hard_limit_s(runs: int, time_limit: float, energy: bool) -> float:
    """The parent's hard limit on a whole search, s: start-up plus every call's own limit."""
    return STARTUP_S + planner_calls(runs, energy) * (time_limit + RUN_GRACE_S)


def check_settings(runs, time_limit, planner: str) -> None:
    """Refuse settings the search cannot run with.

    Raises
    ------
    InputError
    """
    if planner not in PLANNERS:
        raise InputError(f"--planner must be one of {', '.join(PLANNERS)}, got {planner!r}")
    if isinstance(runs, bool) or not isinstance(runs, int) or not 1 <= runs <= MAX_RUNS:
        raise InputError(f"--runs must be an integer 1-{MAX_RUNS}, got {runs!r}")
    if not (
        isinstance(time_limit, int | float)
        and math.isfinite(time_limit)
        and 0 < time_limit <= MAX_TIME_S
    ):
        raise InputError(f"--time must be > 0 and <= {MAX_TIME_S:g} s, got {time_limit!r}")


def escape_search(
    problem: EscapeProblem,
    runs: int = 5,
    time_limit: float = 1.0,
    seed: int = 0,
    planner: str = "rrtconnect",
    energy: bool = False,
) -> EscapeResult:
    """Search for escape paths of the object of ``problem`` among its fixed finger bodies.

    Runs in a worker process (see the module docstring); the arguments are checked here.

    Parameters
    ----------
    problem : EscapeProblem
    runs : int
        Planner calls (each after the deterministic probes).
    time_limit : float
        Seconds per call.
    seed : int
    planner : {"rrtconnect", "rrt", "rrtstar", "bitstar"}
    energy : bool
        Also find the escape energy (by bisection; needs gravity).

    Raises
    ------
    InputError
        Bad settings, or the object collides with the fingers at the grasp pose.
    WorkerError
        The worker crashed, was killed or overran its limits.
    """
    check_settings(runs, time_limit, planner)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError(f"--seed must be an integer >= 0, got {seed!r}")
    if not np.all(np.isfinite(problem.gravity)):
        raise InputError("gravity: not finite")
    job: dict[str, Any] = {
        "problem": problem,
        "runs": runs,
        "time_limit": float(time_limit),
        "seed": seed,
        "planner": planner,
        "energy": bool(energy),
        "run_limit_s": float(time_limit) + RUN_GRACE_S,
    }
    limit = hard_limit_s(runs, time_limit, energy)
    interrupts.check()  # a signal swallowed on the way: no worker is started
    proc = subprocess.Popen(
        [
            sys.executable,
            "-P",
            "-m",
            "cagegrasp.planner.escape.worker",
            "--parent",
            str(os.getpid()),
        ],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    try:
        out, err = proc.communicate(pickle.dumps(job), timeout=limit)
    except subprocess.TimeoutExpired:
        _kill(proc)
        raise WorkerError(
            f"escape search: the worker overran its hard limit of {limit:.0f} s and was stopped"
        ) from None
    except BaseException:
        _kill(proc)
        raise
    return _read_outcome(proc.returncode, out, err, planner, job["run_limit_s"])


def _kill(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.kill()
    try:
        proc.communicate(timeout=10)
    except (subprocess.TimeoutExpired, ValueError, OSError):  # pragma: no cover
        pass


def _read_outcome(rc: int, out: bytes, err: bytes, planner: str, run_limit: float):
    lines = err.decode("utf-8", "replace").strip().splitlines()
    last = lines[-1] if lines else ""
    if rc == 0:
        try:
            return EscapeResult(**json.loads(out.decode("utf-8")))
        except (ValueError, TypeError) as exc:
            raise WorkerError(f"escape worker: unreadable result ({exc})") from None
    if rc == 2:
        raise InputError(f"escape search: {last or 'bad input'}")
    if rc == -signal.SIGALRM:
        raise WorkerError(
            f"escape search: planner {planner} did not stop within its per-run limit of "
            f"{run_limit:.0f} s; the worker was stopped"
        )
    if rc < 0:
        name = signal.Signals(-rc).name if -rc in signal.Signals._value2member_map_ else -rc
        raise WorkerError(f"escape worker killed by signal {name}")
    raise WorkerError(f"escape worker failed (exit code {rc}): {last or 'no message'}")
