"""How well do the rankings pick grasps that work when executed? The comparison of a suite's
simulated grasps (suite setting ``simulate``), per task and per hand.

For each task, the *pool* is every grasp it kept and simulated (with ``top = samples``, every
candidate it evaluated).  Within it:

* **top-k by the measure**: the first k of the pool by nominal rank (the project's ranking
  at the planned pose: holding grasps first, by ``min``, ties by the sum; with ``top =
  samples`` the nominal ranks 1..k, with a smaller ``top`` under uncertainty the pool is the
  robust ranking's first ``top``);
* **top-k robust** (a suite with ``uncertainty``): the ranks 1..k of the ranking under
  uncertainty (:mod:`cagegrasp.planner.uncertainty`), and the precision and recall of
  "holds robustly";
* **top-k by epsilon**: the k of highest Ferrari-Canny epsilon (ties by nominal rank; a grasp
  without force closure counts as epsilon 0);
* **top-k at random**: the expected successes of k grasps drawn from the pool without
  replacement, ``k s / n`` (``s`` successes among ``n``): an expectation, not a draw, so the
  figure has no seed;
* with ``k`` at most ``n`` (a pool of 6 has a top-10 of 6: ``top10_of`` says how many);
* **precision** of "holds": of the grasps the measure calls holding, the share that succeed;
  **recall**: of the grasps that succeed, the share the measure calls holding;
* **Spearman rho** of the measure's order (``-rank``) and of epsilon with the continuous
  outcome, the largest pull held (protocol ``tug``: ``disturbance_N``), where the pool has
  at least 3 grasps and the outcome varies;
* the failure causes, and the median CPU time per simulated grasp.

**Under pose and friction error** (suite setting ``simulate_trials``: each grasp also
executed that many times with the object displaced, ``simulate --trials``), per task:

* ``trials`` per grasp and ``cpu_s_per_trial`` (the median over the pool of a grasp's trials'
  CPU time divided by their number);
* **expected successes under error** of each ranking's top-k: the sum of the success rates
  of its k grasps (``top5_err_measure`` ... ``top10_err_random``; at random ``k`` times the
  pool's mean rate), the expected number of the k that succeed when executed on an object
  that is not where it was seen;
* a grasp **succeeds under error** when its success rate is at least
  :data:`ERROR_SUCCESS_RATE` (0.5: it works more often than not);
  ``err_succeeded`` counts them, ``err_precision`` / ``err_recall`` are those of "holds"
  against it, ``err_robust_precision`` / ``err_robust_recall`` those of "holds robustly";
* ``err_causes``: the failure causes of the trials.

The totals per hand add the counts over tasks (objects and seeds) and give the precision and
recall of the pooled counts.
"""

from __future__ import annotations

import math
import os
import statistics

__all__ = ["ERROR_SUCCESS_RATE", "SIMULATION_FIELDS", "TOP_K", "simulation_rows"]

#: The k of the top-k comparisons.
TOP_K = (5, 10)

#: A grasp succeeds under pose and friction error when its trials' success rate is at least
#: this: more often than not.
ERROR_SUCCESS_RATE = 0.5

#: The rankings compared.
_BY = ("measure", "robust", "epsilon", "random")

SIMULATION_FIELDS = (
    "object",
    "hand",
    "seed",
    "protocol",
    "simulated",
    "succeeded",
    "holds",
    "holds_succeeded",
    "precision",
    "recall",
    "robust_holds",
    "robust_holds_succeeded",
    "robust_precision",
    "robust_recall",
    *(f"top{k}_{by}" for k in TOP_K for by in ("of", "measure", "robust", "epsilon", "random")),
    "rho_measure",
    "rho_epsilon",
    "causes",
    "cpu_s_per_grasp",
    "trials",
    "err_succeeded",
    "err_holds_succeeded",
    "err_precision",
    "err_recall",
    "err_robust_holds_succeeded",
    "err_robust_precision",
    "err_robust_recall",
    *(f"top{k}_err_{by}" for k in TOP_K for by in _BY),
    "err_causes",
    "cpu_s_per_trial",
)

#: The fields of the trials, blank when a task has none.
_ERROR_FIELDS = SIMULATION_FIELDS[SIMULATION_FIELDS.index("trials") :]


def _ratio(a: int, b: int):
    return round(a / b, 4) if b else ""


def _spearman(x: list[float], y: list[float]):
    if len(x) < 3 or len(set(y)) < 2 or len(set(x)) < 2:
        return ""
    from scipy.stats import spearmanr

    rho = float(spearmanr(x, y)[0])
    return "" if math.isnan(rho) else round(rho, 4)


def _causes(pool: list[dict]) -> dict[str, int]:
    out: dict[str, int] = {}
    for g in pool:
        cause = g["simulation"]["cause"]
        if cause is not None:
            out[cause] = out.get(cause, 0) + 1
    return dict(sorted(out.items(), key=lambda kv: (-kv[1], kv[0])))


def _causes_text(causes: dict[str, int]) -> str:
    return ", ".join(f"{k} {v}" for k, v in causes.items())


def _task_row(result: dict) -> dict | None:
    pool = [g for g in result.get("top", []) if g.get("simulation") is not None]
    if not pool:
        return None
    spec = result["spec"]
    ok = [g["simulation"]["success"] for g in pool]
    n, s = len(pool), sum(ok)
    holds = [g["status"] == "holds" for g in pool]
    held_ok = sum(1 for h, k in zip(holds, ok, strict=True) if h and k)

    def nominal(g) -> int:
        return g.get("nominal_rank") or g["rank"]

    by_rank = sorted(pool, key=nominal)
    # a suite with uncertainty ranks robustly; a grasp without a robust entry (its
    # evaluation failed) does not hold robustly
    robust = bool((spec.get("settings") or {}).get("uncertainty")) and all(
        "nominal_rank" in g for g in pool
    )
    by_robust = sorted(pool, key=lambda g: g["rank"]) if robust else []
    by_eps = sorted(pool, key=lambda g: (-(g["epsilon"] or 0.0), nominal(g)))
    row = {
        "object": spec["label"],
        "hand": os.path.basename(spec["hand"]),
        "seed": spec["seed"],
        "protocol": (result.get("simulation") or {}).get("protocol", ""),
        "simulated": n,
        "succeeded": s,
        "holds": sum(holds),
        "holds_succeeded": held_ok,
        "precision": _ratio(held_ok, sum(holds)),
        "recall": _ratio(held_ok, s),
    }
    if robust:
        r_holds = [bool((g.get("robust") or {}).get("holds")) for g in pool]
        r_ok = sum(1 for h, k in zip(r_holds, ok, strict=True) if h and k)
        row.update(
            robust_holds=sum(r_holds),
            robust_holds_succeeded=r_ok,
            robust_precision=_ratio(r_ok, sum(r_holds)),
            robust_recall=_ratio(r_ok, s),
        )
    else:
        row.update(
            robust_holds="", robust_holds_succeeded="", robust_precision="", robust_recall=""
        )
    for k in TOP_K:
        m = min(k, n)
        row[f"top{k}_of"] = m
        row[f"top{k}_measure"] = sum(g["simulation"]["success"] for g in by_rank[:m])
        row[f"top{k}_robust"] = (
            sum(g["simulation"]["success"] for g in by_robust[:m]) if robust else ""
        )
        row[f"top{k}_epsilon"] = sum(g["simulation"]["success"] for g in by_eps[:m])
        row[f"top{k}_random"] = round(m * s / n, 4)
    outcome = [g["simulation"].get("disturbance_N") for g in pool]
    if all(v is not None for v in outcome):
        row["rho_measure"] = _spearman(
            [-float(g.get("nominal_rank") or g["rank"]) for g in pool], outcome
        )
        row["rho_epsilon"] = _spearman([g["epsilon"] or 0.0 for g in pool], outcome)
    else:
        row["rho_measure"] = row["rho_epsilon"] = ""
    row["causes"] = _causes_text(_causes(pool))
    row["cpu_s_per_grasp"] = round(
        statistics.median(g["simulation"]["cpu_time_s"] for g in pool), 4
    )
    row.update(dict.fromkeys(_ERROR_FIELDS, ""))
    if all(g["simulation"].get("trials") for g in pool):
        _error_row(row, pool, holds, robust, by_rank, by_robust, by_eps)
    return row


def _error_row(row, pool, holds, robust, by_rank, by_robust, by_eps) -> None:
    """The fields under pose and friction error (module docstring) into ``row``."""
    rate = {id(g): g["simulation"]["trials"]["success_rate"] for g in pool}
    ok = [rate[id(g)] >= ERROR_SUCCESS_RATE for g in pool]
    n, s = len(pool), sum(ok)
    held_ok = sum(1 for h, k in zip(holds, ok, strict=True) if h and k)
    row.update(
        trials=pool[0]["simulation"]["trials"]["count"],
        err_succeeded=s,
        err_holds_succeeded=held_ok,
        err_precision=_ratio(held_ok, sum(holds)),
        err_recall=_ratio(held_ok, s),
    )
    if robust:
        r_holds = [bool((g.get("robust") or {}).get("holds")) for g in pool]
        r_ok = sum(1 for h, k in zip(r_holds, ok, strict=True) if h and k)
        row.update(
            err_robust_holds_succeeded=r_ok,
            err_robust_precision=_ratio(r_ok, sum(r_holds)),
            err_robust_recall=_ratio(r_ok, s),
        )
    mean = sum(rate.values()) / n
    for k in TOP_K:
        m = min(k, n)
        row[f"top{k}_err_measure"] = round(sum(rate[id(g)] for g in by_rank[:m]), 4)
        row[f"top{k}_err_robust"] = (
            round(sum(rate[id(g)] for g in by_robust[:m]), 4) if robust else ""
        )
        row[f"top{k}_err_epsilon"] = round(sum(rate[id(g)] for g in by_eps[:m]), 4)
        row[f"top{k}_err_random"] = round(m * mean, 4)
    causes: dict[str, int] = {}
    for g in pool:
        for run in g["simulation"]["trials"].get("runs", []):
            if run.get("cause") is not None:
                causes[run["cause"]] = causes.get(run["cause"], 0) + 1
    row["err_causes"] = _causes_text(dict(sorted(causes.items(), key=lambda kv: (-kv[1], kv[0]))))
    row["cpu_s_per_trial"] = round(
        statistics.median(
            g["simulation"]["trials"]["cpu_time_s"] / g["simulation"]["trials"]["count"]
            for g in pool
        ),
        4,
    )


def _error_totals(tot: dict, mine: list[dict], robust: bool) -> None:
    """The totals of the fields under pose and friction error (sums of counts and of
    expected successes; precision and recall of the sums; the median CPU per trial)."""
    counts = sorted({r["trials"] for r in mine})
    tot["trials"] = counts[0] if len(counts) == 1 else "/".join(map(str, counts))
    for key in ("err_succeeded", "err_holds_succeeded"):
        tot[key] = sum(r[key] for r in mine)
    tot["err_precision"] = _ratio(tot["err_holds_succeeded"], tot["holds"])
    tot["err_recall"] = _ratio(tot["err_holds_succeeded"], tot["err_succeeded"])
    if robust:
        tot["err_robust_holds_succeeded"] = sum(r["err_robust_holds_succeeded"] for r in mine)
        tot["err_robust_precision"] = _ratio(tot["err_robust_holds_succeeded"], tot["robust_holds"])
        tot["err_robust_recall"] = _ratio(tot["err_robust_holds_succeeded"], tot["err_succeeded"])
    for k in TOP_K:
        for by in _BY:
            if by == "robust" and not robust:
                continue
            tot[f"top{k}_err_{by}"] = round(sum(r[f"top{k}_err_{by}"] for r in mine), 4)
    causes: dict[str, int] = {}
    for r in mine:
        for part in filter(None, r["err_causes"].split(", ")):
            name, n = part.rsplit(" ", 1)
            causes[name] = causes.get(name, 0) + int(n)
    tot["err_causes"] = _causes_text(dict(sorted(causes.items(), key=lambda kv: (-kv[1], kv[0]))))
    tot["cpu_s_per_trial"] = round(statistics.median(r["cpu_s_per_trial"] for r in mine), 4)


def simulation_rows(results: list[dict]) -> tuple[list[dict], list[dict]]:
    """The comparison rows of a suite's results (module docstring).

    Parameters
    ----------
    results : list of dict
        Results as the store reads them back (:func:`~cagegrasp.planner.bench.store.read_result`).

    Returns
    -------
    tasks : list of dict
        One row per task with simulated grasps (keys :data:`SIMULATION_FIELDS`), sorted by
        object, hand and seed.
    totals : list of dict
        One row per hand (``object`` is ``"all"``, ``seed`` blank): the counts summed,
        precision and recall of the sums, the rank correlations left blank (a correlation of
        pooled tasks mixes objects), the median of the tasks' CPU medians.
    """
    rows = [r for r in (_task_row(x) for x in results if x.get("status") == "ok") if r]
    rows.sort(key=lambda r: (r["object"], r["hand"], r["seed"]))
    totals = []
    for hand in sorted({r["hand"] for r in rows}):
        mine = [r for r in rows if r["hand"] == hand]
        tot = {"object": "all", "hand": hand, "seed": "", "protocol": mine[0]["protocol"]}
        for key in ("simulated", "succeeded", "holds", "holds_succeeded"):
            tot[key] = sum(r[key] for r in mine)
        tot["precision"] = _ratio(tot["holds_succeeded"], tot["holds"])
        tot["recall"] = _ratio(tot["holds_succeeded"], tot["succeeded"])
        robust = all(r["robust_holds"] != "" for r in mine)
        for key in ("robust_holds", "robust_holds_succeeded"):
            tot[key] = sum(r[key] for r in mine) if robust else ""
        tot["robust_precision"] = (
            _ratio(tot["robust_holds_succeeded"], tot["robust_holds"]) if robust else ""
        )
        tot["robust_recall"] = (
            _ratio(tot["robust_holds_succeeded"], tot["succeeded"]) if robust else ""
        )
        for k in TOP_K:
            for by in ("of", "measure", "robust", "epsilon", "random"):
                if by == "robust" and not robust:
                    tot[f"top{k}_{by}"] = ""
                    continue
                tot[f"top{k}_{by}"] = round(sum(r[f"top{k}_{by}"] for r in mine), 4)
        tot["rho_measure"] = tot["rho_epsilon"] = ""
        causes: dict[str, int] = {}
        for r in mine:
            for part in filter(None, r["causes"].split(", ")):
                name, count = part.rsplit(" ", 1)
                causes[name] = causes.get(name, 0) + int(count)
        tot["causes"] = _causes_text(dict(sorted(causes.items(), key=lambda kv: (-kv[1], kv[0]))))
        tot["cpu_s_per_grasp"] = round(statistics.median(r["cpu_s_per_grasp"] for r in mine), 4)
        tot.update(dict.fromkeys(_ERROR_FIELDS, ""))
        if all(r["trials"] != "" for r in mine):
            _error_totals(tot, mine, robust)
        totals.append(tot)
    return rows, totals
