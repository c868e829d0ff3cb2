"""Results of a suite on disk: one JSON file per task, named by the task's hash.

Each file is written atomically (:mod:`cagegrasp.fileio`) when its task ends, so an
interrupted suite loses nothing that finished, a task's result is there exactly once whatever
retried it, and running the suite again skips what is done.

A result is read back by one function, :func:`read_result`, which checks it against what
:meth:`ResultStore.put` writes (:func:`check_result`): a regular file, UTF-8 JSON, every key
of the right kind, every number finite and in its range.  ``report`` skips a damaged result
with a warning; ``bench`` runs its task again (:meth:`ResultStore.resume`).
"""

from __future__ import annotations

import json
import os
import stat
from collections.abc import Callable
from typing import NoReturn

from cagegrasp import validate
from cagegrasp.checks import is_finite_number, is_integer, short_repr
from cagegrasp.errors import InputError
from cagegrasp.fileio import check_input_file, json_text, parse_json_text, write_text
from cagegrasp.planner.bench.suite import (
    MAX_SAMPLES,
    MAX_SEED,
    MAX_TASK_TIME_S,
)
from cagegrasp.planner.bench.suite import SIMULATION_PROTOCOLS as SIM_PROTOCOLS
from cagegrasp.planner.uncertainty import ROBUST_HOLD_SHARE

__all__ = ["ResultStore", "check_result", "read_result"]

#: Largest result file read, bytes: a task's result is a few kB (counts, its top grasps); a
#: file beyond this is not one ``bench`` wrote.
MAX_RESULT_BYTES = 32 * 2**20

#: Ranges of a result's numbers.  Counts: placements, candidates, faces.
MAX_COUNT = 10**12
#: ``min`` of a grasp, N: forces are at most 1e9 N per contact (``quality/limits.py``), 64
#: contacts, mu <= 10.
MAX_FORCE_N = 1e12
#: ``sum_finite`` of a grasp, N: up to 10,000 directions of :data:`MAX_FORCE_N`.
MAX_SUM_N = 1e16
#: Ferrari-Canny epsilon (dimensionless; a unit force scale: at most the contacts' count).
MAX_EPSILON = 1e6
#: Any time of a result, s (a task's limit is at most a week).
MAX_SECONDS = 1e7

#: Failure causes of a simulated grasp (those of
#: :data:`cagegrasp.planner.physics.simulate.CAUSES`, named here so that reading a result
#: needs no MuJoCo).
SIM_CAUSES = (
    "penetrating_at_start",
    "collided_on_approach",
    "missed",
    "squeezed_out",
    "slipped",
    "rotated_out",
    "tugged_out",
    "shaken_out",
)

_STATUS = ("ok", "failed")
_GRASP_STATUS = ("holds", "does_not_hold", "failed")


def _kind(value) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true/false"
    if isinstance(value, int | float):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "a list"
    return "an object"


def check_result(data, where: str, key: str | None = None) -> dict:
    """Check a task's result against what :meth:`ResultStore.put` writes.

    Parameters
    ----------
    data
        The decoded JSON.
    where : str
        For messages (the file).
    key : str, optional
        The task's hash the file is named by: the result must say the same.

    Returns
    -------
    dict
        ``data``.

    Raises
    ------
    InputError
        ``"<where>: <field>: <what is wrong>"``.
    """

    def place(path: str) -> str:
        return f"{where}: {path}" if path else where

    def fail(path: str, problem: str) -> NoReturn:
        validate.fail(place(path), problem)

    def get(obj: dict, name: str, parent: str):
        return validate.required(obj, name, place(parent))

    def join(parent: str, name: str) -> str:
        return f"{parent}.{name}" if parent else name

    def table(obj: dict, name: str, parent: str = "") -> dict:
        value = get(obj, name, parent)
        if not isinstance(value, dict):
            fail(join(parent, name), f"expected an object, got {_kind(value)}")
        return value

    def text(obj: dict, name: str, parent: str = "", nullable: bool = False):
        value = get(obj, name, parent)
        if not (isinstance(value, str) or (nullable and value is None)):
            want = "a string or null" if nullable else "a string"
            fail(join(parent, name), f"expected {want}, got {_kind(value)}")
        return value

    def flag(obj: dict, name: str, parent: str = "") -> bool:
        value = get(obj, name, parent)
        if not isinstance(value, bool):
            fail(join(parent, name), f"expected true or false, got {_kind(value)}")
        return value

    def count(value, path: str, low: int = 0, high: int = MAX_COUNT) -> int:
        if not is_integer(value, low, high):
            fail(path, f"expected an integer {low}-{high:.3g}, got {short_repr(value)}")
        return value

    def number(value, path: str, high: float, low: float = 0.0, nullable: bool = False):
        if value is None and nullable:
            return None
        if not (is_finite_number(value) and low <= value <= high):
            fail(path, f"expected a number {low:g}-{high:g}, got {short_repr(value)}")
        return value

    def strings(obj: dict, name: str, parent: str = "") -> list:
        value = get(obj, name, parent)
        if not isinstance(value, list) or not all(isinstance(x, str) for x in value):
            fail(join(parent, name), "expected a list of strings")
        return value

    def counts_by_name(obj: dict, name: str, parent: str) -> None:
        for k, v in table(obj, name, parent).items():
            count(v, f"{join(parent, name)}.{k}")

    if not isinstance(data, dict):
        fail("", f"expected a JSON object (a task's result), got {_kind(data)}")
    task = text(data, "task")
    if key is not None and task != key:
        fail("task", f"{short_repr(task)} is not the file's name ({key})")
    spec = table(data, "spec")
    for name in ("object", "label", "hand"):
        text(spec, name, "spec")
    count(get(spec, "seed", "spec"), "spec.seed", 0, MAX_SEED)
    count(get(spec, "samples", "spec"), "spec.samples", 1, MAX_SAMPLES)
    top_count = count(get(spec, "top", "spec"), "spec.top", 1, MAX_SAMPLES)
    number(get(spec, "time_limit", "spec"), "spec.time_limit", MAX_TASK_TIME_S)
    table(spec, "settings", "spec")
    table(spec, "intake", "spec")
    status = get(data, "status", "")
    if status not in _STATUS:
        fail("status", f"expected 'ok' or 'failed', got {short_repr(status)}")
    failed = status == "failed"
    text(data, "error_class", nullable=not failed)
    text(data, "error", nullable=not failed)
    for k, v in table(data, "timings").items():
        number(v, f"timings.{k}", MAX_SECONDS)
    if failed:
        return data
    obj = table(data, "object")
    text(obj, "name", "object")
    number(get(obj, "mass_kg", "object"), "object.mass_kg", 1e6)
    number(get(obj, "size_m", "object"), "object.size_m", 1e4)
    count(get(obj, "faces", "object"), "object.faces")
    strings(obj, "notes", "object")
    units = get(obj, "units", "object")
    if units is not None and not isinstance(units, dict):
        fail("object.units", f"expected an object or null, got {_kind(units)}")
    text(data, "hand")
    counts = table(data, "counts")
    values = {}
    for name in ("candidates", "evaluated", "holding", "failed"):
        values[name] = count(get(counts, name, "counts"), f"counts.{name}")
    if values["holding"] > values["evaluated"]:
        fail("counts.holding", f"{values['holding']} is more than evaluated")
    counts_by_name(counts, "rejected", "counts")
    counts_by_name(counts, "failures", "counts")
    top = get(data, "top", "")
    if not isinstance(top, list):
        fail("top", f"expected a list, got {_kind(top)}")
    if len(top) > top_count:
        fail("top", f"{len(top)} grasps, more than spec.top {top_count}")
    for i, g in enumerate(top):
        at = f"top[{i}]"
        if not isinstance(g, dict):
            fail(at, f"expected an object, got {_kind(g)}")
        count(get(g, "rank", at), f"{at}.rank", 1)
        grasp_status = get(g, "status", at)
        if grasp_status not in _GRASP_STATUS:
            fail(
                f"{at}.status", f"one of {', '.join(_GRASP_STATUS)}, got {short_repr(grasp_status)}"
            )
        holds = grasp_status == "holds"
        blocked = flag(g, "all_blocked", at)
        needed = holds and not blocked
        number(get(g, "min", at), f"{at}.min", MAX_FORCE_N, nullable=not needed)
        number(get(g, "sum_finite", at), f"{at}.sum_finite", MAX_SUM_N, nullable=True)
        number(get(g, "epsilon", at), f"{at}.epsilon", MAX_EPSILON, nullable=not holds)
        count(get(g, "contacts", at), f"{at}.contacts")
        escape = get(g, "escape", at)
        if escape is not None:
            from cagegrasp.planner.escape.agreement import OUTCOMES

            if not isinstance(escape, dict):
                fail(f"{at}.escape", f"expected an object or null, got {_kind(escape)}")
            flag(escape, "escaped", f"{at}.escape")
            if get(escape, "outcome", f"{at}.escape") not in OUTCOMES:
                fail(f"{at}.escape.outcome", f"one of {', '.join(OUTCOMES)}")
        if "robust" in g:
            rob = table(g, "robust", at)
            number(get(rob, "p_hold", f"{at}.robust"), f"{at}.robust.p_hold", 1.0)
            number(
                get(rob, "min_q_N", f"{at}.robust"),
                f"{at}.robust.min_q_N",
                MAX_FORCE_N,
                nullable=True,
            )
            robust_holds = flag(rob, "holds", f"{at}.robust")
            if robust_holds != (rob["p_hold"] >= ROBUST_HOLD_SHARE):
                fail(
                    f"{at}.robust.holds",
                    f"must say whether p_hold >= {ROBUST_HOLD_SHARE:g} (holds robustly)",
                )
        if "nominal_rank" in g:
            count(g["nominal_rank"], f"{at}.nominal_rank", 1)
        if "simulation" in g and g["simulation"] is not None:
            sim = table(g, "simulation", at)
            sim_at = f"{at}.simulation"
            success = flag(sim, "success", sim_at)
            cause = get(sim, "cause", sim_at)
            if success != (cause is None) or (cause is not None and cause not in SIM_CAUSES):
                fail(
                    f"{sim_at}.cause",
                    f"null on success, else one of {', '.join(SIM_CAUSES)}; got "
                    f"{short_repr(cause)}",
                )
            text(sim, "phase", sim_at, nullable=success)
            number(
                get(sim, "disturbance_N", sim_at),
                f"{sim_at}.disturbance_N",
                MAX_FORCE_N,
                nullable=True,
            )
            number(get(sim, "cpu_time_s", sim_at), f"{sim_at}.cpu_time_s", MAX_SECONDS)
            if "trials" in sim:  # settings.simulate_trials: runs under pose and friction error
                trials = table(sim, "trials", sim_at)
                t_at = f"{sim_at}.trials"
                count(get(trials, "count", t_at), f"{t_at}.count", 1)
                number(get(trials, "success_rate", t_at), f"{t_at}.success_rate", 1.0)
                number(get(trials, "cpu_time_s", t_at), f"{t_at}.cpu_time_s", MAX_SECONDS)
                runs = trials.get("runs", [])
                if not isinstance(runs, list):
                    fail(f"{t_at}.runs", "must be a list of the trials")
                for j, run in enumerate(runs):
                    if not isinstance(run, dict):
                        fail(f"{t_at}.runs[{j}]", "must be an object")
                    text(run, "cause", f"{t_at}.runs[{j}]", nullable=True)
    if "simulation" in data:
        sim = table(data, "simulation")
        if get(sim, "protocol", "simulation") not in SIM_PROTOCOLS:
            fail("simulation.protocol", f"one of {', '.join(SIM_PROTOCOLS)}")
        text(sim, "skipped", "simulation", nullable=True)
    strings(data, "warnings")
    return data


def read_result(path: str, key: str | None = None) -> dict:
    """A task's result file, checked (:func:`check_result`).

    Raises
    ------
    InputError
        ``"<path>: <what is wrong>"``: not a regular file (a symbolic link, a directory, a
        device), larger than :data:`MAX_RESULT_BYTES`, unreadable, not UTF-8 JSON, or not a
        result as ``bench`` writes it.
    """
    try:
        st = os.lstat(path)
    except OSError as exc:
        raise InputError(f"{path}: cannot read: {exc.strerror}") from None
    if stat.S_ISLNK(st.st_mode):
        raise InputError(f"{path}: a symbolic link, not a result file (bench writes files)")
    if stat.S_ISDIR(st.st_mode):
        raise InputError(f"{path}: a directory, not a result file")
    if not stat.S_ISREG(st.st_mode):  # a pipe, a device, a socket: named
        check_input_file(path)
        raise InputError(f"{path}: not a regular file")  # pragma: no cover - named above
    if st.st_size > MAX_RESULT_BYTES:
        raise InputError(
            f"{path}: {st.st_size} bytes, more than a result can be ({MAX_RESULT_BYTES})"
        )
    try:  # no link followed, no wait on a file swapped in since
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
    except OSError as exc:
        raise InputError(f"{path}: cannot read: {exc.strerror}") from None
    with os.fdopen(fd, "rb") as fh:
        if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
            raise InputError(f"{path}: not a regular file")
        raw = fh.read(MAX_RESULT_BYTES + 1)
    if not raw:
        raise InputError(f"{path}: empty file")
    if len(raw) > MAX_RESULT_BYTES:
        raise InputError(f"{path}: more than a result can be ({MAX_RESULT_BYTES} bytes)")
    try:
        content = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError(f"{path}: not valid JSON: not UTF-8 text") from None
    return check_result(parse_json_text(content, path), path, key)


class ResultStore:
    """The results folder of a suite: ``DIR/results/<task hash>.json`` and ``DIR/suite.json``.

    Parameters
    ----------
    directory : str
        Created if missing.
    """

    def __init__(self, directory: str):
        self.directory = directory
        self.results = os.path.join(directory, "results")
        try:
            os.makedirs(self.results, exist_ok=True)
        except OSError as exc:
            raise InputError(f"--out {directory}: cannot create: {exc.strerror}") from None

    def path(self, key: str) -> str:
        return os.path.join(self.results, f"{key}.json")

    def _names(self) -> list[str]:
        try:
            names = os.listdir(self.results)
        except OSError as exc:
            raise InputError(f"{self.results}: cannot list: {exc.strerror}") from None
        return sorted(n for n in names if n.endswith(".json"))

    def done(self) -> set[str]:
        """Hashes of the tasks with a result that reads back whole (:func:`read_result`)."""
        out = set()
        for name in self._names():
            try:
                read_result(os.path.join(self.results, name), name[:-5])
            except InputError:
                continue
            out.add(name[:-5])
        return out

    def resume(self, tasks, warn: Callable[[str], None] | None = None) -> list:
        """The tasks of ``tasks`` still to run: those without a result, and those whose
        result is damaged or belongs to another spec.  A damaged result is moved aside
        (``<hash>.json.damaged``, nothing is deleted) and ``warn`` is told, one line per
        task."""
        pending = []
        for task in tasks:
            path = self.path(task.key)
            if not os.path.lexists(path):
                pending.append(task)
                continue
            try:
                data = read_result(path, task.key)
                if data["spec"] != json.loads(json.dumps(task.spec)):
                    raise InputError(f"{path}: spec: not this task's")
            except InputError as exc:
                aside = self._move_aside(path)
                if warn is not None:
                    warn(f"{exc}; moved to {os.path.basename(aside)}, the task runs again")
                pending.append(task)
        return pending

    def _move_aside(self, path: str) -> str:
        aside = path + ".damaged"
        n = 1
        while os.path.lexists(aside):
            aside = f"{path}.damaged.{n}"
            n += 1
        try:
            os.rename(path, aside)  # a link moves as a link: nothing written through it
        except OSError as exc:
            raise InputError(
                f"{path}: damaged, and cannot be moved aside: {exc.strerror}"
            ) from None
        return aside

    def put(self, key: str, spec: dict, result: dict) -> None:
        """Store a task's result (atomically)."""
        write_text(self.path(key), json_text({"task": key, "spec": spec, **result}), "--out")

    def write_suite(self, suite) -> None:
        """Record the suite's tasks (their specs and hashes) beside the results."""
        doc = {
            "suite": suite.name,
            "source": suite.source,
            "tasks": [{"task": t.key, **t.spec} for t in suite.tasks],
        }
        write_text(os.path.join(self.directory, "suite.json"), json_text(doc), "--out")

    def scan(self) -> tuple[list[dict], list[str]]:
        """Every stored result that reads back whole, by task hash, and one line per damaged
        one (``"<file>: <what is wrong>"``)."""
        rows, damaged = [], []
        for name in self._names():
            try:
                rows.append(read_result(os.path.join(self.results, name), name[:-5]))
            except InputError as exc:
                damaged.append(str(exc))
        return rows, damaged

    def rows(self) -> list[dict]:
        """Every stored result, by task hash.

        Raises
        ------
        InputError
            A damaged result (the first).
        """
        rows, damaged = self.scan()
        if damaged:
            raise InputError(damaged[0])
        return rows
