"""The planner's main job: an object and a hand in, a ranked grasp list (a JSON document) out.

Pipeline: sampler (candidate placements) -> FCL checks (rejections counted by reason) ->
robustness profile per surviving candidate (:func:`cagegrasp.quality.robustness`) -> ranking
-> the ``cagegrasp.grasps/1`` document (README, "Grasps document").

Ranking (paper section 4.1.1): grasps that hold before those that do not; then by
``z = min_i z_i`` (larger first, blocked-everywhere first of all); ties and near-ties (relative
difference below :data:`TIE_RTOL`) by the sum of the finite ``z_i``; then by candidate index,
so the order is total and deterministic.
"""

from __future__ import annotations

import functools
import json
import math
import os
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from cagegrasp import __version__
from cagegrasp.errors import InputError
from cagegrasp.objects.hands import HandModel
from cagegrasp.objects.meshes import ObjectModel
from cagegrasp.planner.collision import REJECT_REASONS, CollisionChecker
from cagegrasp.planner.sampler import Candidate, candidates
from cagegrasp.quality import Contact, Finger, Grasp, parse_directions, robustness
from cagegrasp.quality.epsilon import ferrari_canny_epsilon
from cagegrasp.quality.spec import grasp_to_spec

__all__ = ["SCHEMA", "TIE_RTOL", "PlanResult", "finger_contacts", "plan", "write_json_atomic"]

SCHEMA = "cagegrasp.grasps/1"

#: Relative difference of ``z`` under which two grasps count as tied (then the sum decides).
TIE_RTOL = 1e-6


@dataclass
class PlanResult:
    """A planning run: the document (JSON-ready) and wall-clock timings (not in the document,
    which must be byte-identical for the same inputs and seed)."""

    document: dict
    timings: dict = field(default_factory=dict)


def _grasp_of(obj: ObjectModel, hand: HandModel, cand: Candidate, mu, gravity, tau_max):
    fingers = []
    tau = hand.tau_max if tau_max is None else tau_max
    for k, (n, m) in enumerate(zip(cand.normals, cand.joints, strict=True)):
        contacts = [Contact(p, n) for p in cand.finger_contacts(k)]
        fingers.append(Finger.prismatic(contacts, joint=m, tau_max=tau, name=f"f{k}"))
    g = np.asarray(gravity, dtype=float)
    torque = np.zeros(1 if obj.dimension == 2 else 3)
    wrench = np.concatenate([obj.mass * g, torque])
    return Grasp(fingers, obj.mass, obj.inertia, wrench, mu)


def _evaluate(spec: dict) -> dict:
    """Worker: the robustness profile of one spec (module level, so processes can run it)."""
    from cagegrasp.quality.spec import parse_spec

    parsed = parse_spec(spec)
    result = robustness(parsed.grasp, parsed.directions)
    out = result.to_dict()
    for key in ("counts", "timings", "method"):
        out.pop(key, None)
    return out


def _rank_key(a: dict, b: dict) -> int:
    if a["holds"] != b["holds"]:
        return -1 if a["holds"] else 1
    za, zb = a["_z"], b["_z"]
    if za is not None and zb is not None:
        tied = za == zb or (
            math.isfinite(za)
            and math.isfinite(zb)
            and abs(za - zb) <= TIE_RTOL * max(abs(za), abs(zb), 1e-12)
        )
        if not tied:
            return -1 if za > zb else 1
        sa, sb = a["sum_finite"], b["sum_finite"]
        if sa != sb:
            return -1 if sa > sb else 1
    return -1 if a["candidate"] < b["candidate"] else (1 if a["candidate"] > b["candidate"] else 0)


def finger_contacts(grasp: dict) -> list[dict]:
    """Per finger of a document's grasp (in ``fingers`` order), its first contact: the one
    the fingertip sphere touches (a pad's further contacts follow it in ``contacts``)."""
    first: dict = {}
    for c in grasp["contacts"]:
        first.setdefault(c["finger"], c)
    return [first[f["finger"]] for f in grasp["fingers"]]


def write_json_atomic(path: str, document: dict) -> None:
    """Write JSON so that ``path`` holds either the old content or the whole new document."""
    directory = os.path.dirname(os.path.abspath(path)) or "."
    try:
        fd, tmp = tempfile.mkstemp(prefix=".cagegrasp-", suffix=".json", dir=directory)
    except OSError as exc:
        raise InputError(f"{path}: cannot write: {exc.strerror}") from None
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            json.dump(document, fh, indent=1, allow_nan=False)
            fh.write("\n")
            fh.flush()
            os.fsync(fh.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the file the usual mode
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def plan(
    obj: ObjectModel,
    hand: HandModel,
    samples: int = 100,
    seed: int = 0,
    friction: float = 0.5,
    gravity=None,
    directions: str = "paper",
    tau_max: float | None = None,
    top: int = 10,
    jobs: int = 1,
    support_plane: float | None = None,
    points=None,
    progress: Callable[[int, int], None] | None = None,
) -> PlanResult:
    """Plan grasps of ``obj`` with ``hand``.

    Parameters
    ----------
    obj : ObjectModel
    hand : HandModel
    samples : int
        Candidate placements to draw.
    seed : int
        Seed of the ``numpy.random.Generator`` behind every random choice.
    friction : float
        Coulomb ``mu``.
    gravity : array_like, shape (d,), optional
        m/s^2 in the object's (file) axes; default ``(0, 0, -9.81)`` (3D), ``(0, -9.81)``
        (planar).
    directions : str
        Disturbance directions (``paper``, ``uniform:N``).
    tau_max : float, optional
        Override of the hand's joint limit, N.
    top : int
        Grasps kept in the document (all candidates are ranked).
    jobs : int
        Processes evaluating candidates (the result does not depend on it).
    support_plane : float, optional
        Height of a support plane, m, in the object's COM frame.
    points : (positions, normals), optional
        Restrict contacts to these points (COM frame).
    progress : callable(done, total), optional

    Returns
    -------
    PlanResult
    """
    d = obj.dimension
    if gravity is None:
        gravity = [0.0, -9.81] if d == 2 else [0.0, 0.0, -9.81]
    gravity = np.asarray(gravity, dtype=float)
    if gravity.shape != (d,) or not np.all(np.isfinite(gravity)):
        raise InputError(f"--gravity: expected {d} finite numbers (m/s^2), got {gravity.tolist()}")
    if not (math.isfinite(friction) and friction >= 0):
        raise InputError(f"--mu must be >= 0, got {friction!r}")
    if samples < 1 or top < 1 or jobs < 1:
        raise InputError("--samples, --top and --jobs must be >= 1")
    parse_directions(directions, d)  # validate before any work
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    cands = candidates(obj, hand, samples, rng, points=points)
    t1 = time.perf_counter()
    checker = CollisionChecker(obj, hand, support_plane=support_plane)
    rejected = dict.fromkeys(REJECT_REASONS, 0)
    kept: list[tuple[int, Candidate, Grasp]] = []
    for i, cand in enumerate(cands):
        reason = checker.check(cand)
        if reason is not None:
            rejected[reason] += 1
            continue
        kept.append((i, cand, _grasp_of(obj, hand, cand, friction, gravity, tau_max)))
    t2 = time.perf_counter()
    specs = [grasp_to_spec(g, directions) for _, _, g in kept]
    results = _run(specs, jobs, progress)
    t3 = time.perf_counter()
    rho = float(np.max(np.linalg.norm(obj.mesh.vertices, axis=1)))
    if d == 2:
        rho = float(np.max(np.linalg.norm(obj.polygon, axis=1)))
    ranked = []
    for (i, cand, g), res, spec in zip(kept, results, specs, strict=True):
        z = None
        if res["holds"]:
            z = math.inf if res["all_blocked"] else res["min"]
        entry = {
            "candidate": i,
            "_z": z,
            "holds": res["holds"],
            "min": res["min"],
            "all_blocked": res["all_blocked"],
            "sum_finite": res["sum_finite"],
            "num_blocked": res["num_blocked"],
            "weakest": res["weakest"],
            "gaps": res["gaps"],
            "epsilon": ferrari_canny_epsilon(g, rho),
            "contacts": _contacts_out(obj, cand),
            "fingers": [
                {
                    "finger": k,
                    "joint": cand.joints[k].tolist(),
                    "tau_max": None
                    if g.fingers[k].tau_max[0] == math.inf
                    else float(g.fingers[k].tau_max[0]),
                }
                for k in range(len(cand.positions))
            ],
            "profile": res["profile"],
            "spec": spec,
        }
        ranked.append(entry)
    ranked.sort(key=functools.cmp_to_key(_rank_key))
    for r, entry in enumerate(ranked, start=1):
        entry["rank"] = r
        del entry["_z"]
    t4 = time.perf_counter()
    document = {
        "schema": SCHEMA,
        "generator": f"cagegrasp {__version__}",
        "object": obj.to_dict(),
        "hand": hand.to_dict() | ({"tau_max": tau_max} if tau_max is not None else {}),
        "gravity_m_s2": gravity.tolist(),
        "friction": friction,
        "directions": directions,
        "seed": seed,
        "samples": samples,
        "candidates": len(cands),
        "rejected": rejected,
        "evaluated": len(kept),
        "holding": sum(1 for e in ranked if e["holds"]),
        "epsilon_torque_length_m": rho,
        "grasps": [_ordered(e) for e in ranked[:top]],
    }
    return PlanResult(
        document,
        {
            "sampling_s": t1 - t0,
            "fcl_s": t2 - t1,
            "lp_s": t3 - t2,
            "ranking_s": t4 - t3,
            "total_s": t4 - t0,
        },
    )


def _ordered(entry: dict) -> dict:
    keys = [
        "rank",
        "candidate",
        "holds",
        "min",
        "all_blocked",
        "sum_finite",
        "num_blocked",
        "weakest",
        "gaps",
        "epsilon",
        "contacts",
        "fingers",
        "profile",
        "spec",
    ]
    return {k: entry[k] for k in keys}


def _contacts_out(obj: ObjectModel, cand: Candidate) -> list[dict]:
    out = []
    for k, n in enumerate(cand.normals):
        for p in cand.finger_contacts(k):
            p_file = (p / obj.scale) + np.asarray(obj.com_in_file)
            out.append(
                {
                    "finger": k,
                    "position": p_file.tolist(),
                    "normal": n.tolist(),
                    "position_com_m": p.tolist(),
                }
            )
    return out


def _run(specs: list[dict], jobs: int, progress) -> list[dict]:
    total = len(specs)
    if progress:
        progress(0, total)
    if jobs == 1 or total < 2:
        out = []
        for k, spec in enumerate(specs, start=1):
            out.append(_evaluate(spec))
            if progress:
                progress(k, total)
        return out
    import multiprocessing as mp

    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else mp.get_context()
    out = []
    with ctx.Pool(processes=jobs) as pool:
        for k, res in enumerate(pool.imap(_evaluate, specs, chunksize=4), start=1):
            out.append(res)
            if progress:
                progress(k, total)
    return out
