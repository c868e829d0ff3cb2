"""One task of a suite: a plan, its counts, its top grasps, its timings.

:func:`execute` (what a Dask worker runs) starts ``python -P -m cagegrasp.planner.bench.task``
for the task, with the task's time limit: a crash or an overrun of the plan cannot take the
worker with it, and is recorded as a failed task with its cause.  :func:`run_task` is the plan
itself (in that process).  Every result is a JSON-ready dict with ``status`` ``"ok"`` or
``"failed"`` (``error_class``, ``error``); a mesh that fails intake is such a result, not a
crash of the suite.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time

__all__ = ["execute", "run_task"]

#: Time a task process gets to start and to write its result beyond the task's limit, s.
STARTUP_S = 60.0

#: The hands a setting that models some hand kinds only applies to (a task's warning).
_APPLIES_TO = {
    "uncertainty": "the parallel gripper and URDF hands",
    "normals": "the parallel gripper",
}


def run_task(spec: dict) -> dict:
    """Plan one task (see :class:`~cagegrasp.planner.bench.suite.Task`) in this process."""
    from cagegrasp.errors import CagegraspError
    from cagegrasp.objects.hands import load_hand
    from cagegrasp.objects.loading import load_object
    from cagegrasp.objects.meshes import Intake
    from cagegrasp.planner.hands import hand_kind
    from cagegrasp.planner.planning import plan
    from cagegrasp.planner.scene import scene_for

    t0 = time.perf_counter()
    out = {"status": "ok", "error_class": None, "error": None}
    try:
        options = {"units": "auto", **spec["intake"]}
        if isinstance(options.get("scale"), list):
            options["scale"] = tuple(options["scale"])
        hand = load_hand(spec["hand"])
        s = spec["settings"]
        obj = load_object(
            spec["object"],
            Intake(**options),
            graspable=hand.graspable(s["friction"]),
            time_limit_s=float(spec["time_limit"]),
        )
        scene, gravity = scene_for(obj, s["table"], s["pose"])
        t1 = time.perf_counter()
        # uncertainty models the parallel gripper and URDF hands (their closing again), surface
        # normals the gripper's pads: another hand of the suite plans without them, and its
        # result says so
        kind = hand_kind(hand)
        unused = [
            k
            for k, off in (("uncertainty", 0), ("normals", "facet"))
            if s.get(k, off) != off and k not in kind.options
        ]
        res = plan(
            obj,
            hand,
            samples=spec["samples"],
            seed=spec["seed"],
            friction=s["friction"],
            directions=s["directions"],
            top=spec["top"],
            scene=scene,
            gravity=gravity,
            uncertainty=(
                {"samples": s["uncertainty"]}
                if "uncertainty" in kind.options and s.get("uncertainty")
                else None
            ),
            normals=s.get("normals", "facet") if "normals" in kind.options else "facet",
            safety_margin_m=s.get("clearance", 0.0),  # absent: a task of before it
        )
        top = []
        for pg in res.top:
            entry = {
                "rank": pg.rank,
                "status": pg.status,
                "min": pg.min,
                "all_blocked": pg.all_blocked,
                "sum_finite": pg.sum_finite,
                "epsilon": pg.epsilon,
                "contacts": pg.grasp.num_contacts,
                "escape": None,
            }
            if pg.nominal_rank is not None:
                entry["nominal_rank"] = pg.nominal_rank
            if pg.robust is not None:
                entry["robust"] = {
                    "p_hold": pg.robust.p_hold,
                    "min_q_N": None if math.isinf(pg.robust.min_q_N) else pg.robust.min_q_N,
                    "holds": pg.robust.holds,
                }
            if s["escape"] and pg.status == "holds":
                entry["escape"] = _escape(res, pg, s)
            top.append(entry)
        simulation = None
        if s.get("simulate"):
            simulation = _simulate(res, obj, s["simulate"], top, s.get("simulate_trials", 0))
        out.update(
            object={
                "name": obj.name,
                "mass_kg": obj.mass,
                "size_m": obj.size,
                "faces": len(obj.mesh.faces),
                "notes": list(obj.notes),
                "units": None if obj.units is None else obj.units.to_dict(),
            },
            hand=hand.name,
            counts={
                "candidates": res.candidates,
                "rejected": dict(res.rejected),
                "evaluated": len(res.grasps),
                "holding": res.holding,
                "pruned": res.pruned,
                "failed": res.failed,
                "failures": dict(res.failures),
            },
            top=top,
            warnings=list(res.warnings)
            + [
                f"settings.{k} applies to {_APPLIES_TO[k]}: the {hand.name} hand planned without it"
                for k in unused
            ],
            timings={"intake_s": t1 - t0, **res.timings},
        )
        if simulation is not None:
            out["simulation"] = simulation
            out["timings"]["simulation_s"] = simulation.pop("cpu_s")
    except CagegraspError as exc:
        out.update(status="failed", error_class=type(exc).__name__, error=str(exc))
    out.setdefault("timings", {})["wall_s"] = time.perf_counter() - t0
    return out


def _escape(res, pg, s) -> dict:
    from cagegrasp.planner.escape import EscapeProblem, agreement, escape_search

    found = escape_search(
        EscapeProblem.of(res, pg), runs=s["escape_runs"], time_limit=s["escape_time"]
    )
    verdict = agreement(pg.grasp, found.escaped, res.settings.directions)
    return {"escaped": found.escaped, "outcome": verdict.outcome}


def _simulate(res, obj, protocol: str, top: list, trials: int = 0) -> dict:
    """Simulate every kept grasp of the plan under ``protocol`` (``cagegrasp simulate``, in
    this process), each outcome into its ``top`` entry as ``simulation`` (with ``trials``,
    also ``trials`` executions under pose and friction error: ``simulation.trials``, as
    ``simulate --trials`` gives them, with their CPU time); returns the task's
    ``simulation`` section: ``protocol``, ``trials`` (when on), ``skipped`` (why no grasp was
    simulated, or ``None``), and ``cpu_s`` (taken out into the timings)."""
    from cagegrasp.errors import InputError
    from cagegrasp.planner.document import GraspsDocument, plan_document
    from cagegrasp.planner.physics.simulate import check_simulatable, simulate_document

    t0 = time.process_time()
    data = json.loads(json.dumps(plan_document(res)))  # the document as a file holds it
    doc = GraspsDocument(data, "the task's plan", obj=obj)
    section = {"protocol": protocol, "skipped": None, "cpu_s": 0.0}
    if trials:
        section["trials"] = trials
    for entry in top:
        entry["simulation"] = None
    try:
        check_simulatable(doc)
    except InputError as exc:
        section["skipped"] = str(exc).removeprefix("the task's plan: ")
        return section
    if top:
        outcomes = simulate_document(doc, [g["rank"] for g in top], protocol, jobs=1, trials=trials)
        for entry, o in zip(top, outcomes, strict=True):
            entry["simulation"] = o.to_dict()
            if o.trials is not None:
                entry["simulation"]["trials"] = o.trials
    section["cpu_s"] = time.process_time() - t0
    return section


def execute(spec: dict) -> dict:
    """Run one task in its own process under the task's time limit (what Dask workers run)."""
    limit = float(spec["time_limit"]) + STARTUP_S
    t0 = time.perf_counter()
    cmd = [sys.executable, "-P", "-m", "cagegrasp.planner.bench.task", "--parent", str(os.getpid())]
    try:
        proc = subprocess.run(
            cmd, input=json.dumps(spec), capture_output=True, text=True, timeout=limit
        )
    except subprocess.TimeoutExpired:
        return _failed("Timeout", f"the task ran past its limit of {spec['time_limit']} s", t0)
    if proc.returncode != 0:
        lines = proc.stderr.strip().splitlines()
        cause = lines[-1] if lines else f"exit code {proc.returncode}"
        if proc.returncode < 0:
            cause = f"killed by signal {-proc.returncode}"
        return _failed("Crash", cause, t0)
    try:
        return json.loads(proc.stdout)
    except ValueError:
        return _failed("Crash", "unreadable task output", t0)


def _failed(kind: str, message: str, t0: float) -> dict:
    return {
        "status": "failed",
        "error_class": kind,
        "error": message,
        "timings": {"wall_s": time.perf_counter() - t0},
    }


def main(argv=None) -> int:
    import argparse

    from cagegrasp.planner.workers import die_with_parent, quiet_worker_signals

    parser = argparse.ArgumentParser(prog="cagegrasp-bench-task")
    parser.add_argument("--parent", type=int, required=True)
    args = parser.parse_args(argv)
    die_with_parent(args.parent)
    quiet_worker_signals()
    spec = json.loads(sys.stdin.read())
    sys.stdout.write(json.dumps(run_task(spec), allow_nan=False))
    sys.stdout.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
