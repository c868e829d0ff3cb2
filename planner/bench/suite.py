"""Benchmark suites as data: a TOML file of objects, hands, seeds and settings, expanded into
tasks (one per object x hand x seed).

::

    name = "mine"
    seeds = [0, 1]            # default [0]
    samples = 20              # placements that pass the checks, per task (default 20)
    top = 5                   # grasps kept per task (default 5)
    time_limit = 600          # s per task (default 600): past it the task is a failure

    [settings]                # every task's plan options (defaults as below)
    friction = 0.5
    table = true
    pose = "stable"
    directions = "paper"
    escape = false            # the escape search of each task's top grasps
    escape_runs = 1
    escape_time = 0.5
    simulate = false          # or "lift", "tug", "shake": simulate every kept grasp (the
                              # gripper's and URDF hands'; MuJoCo, the 'physics' extra); with
                              # top = samples the report compares the measure, epsilon and
                              # random choice on every evaluated candidate
    simulate_trials = 0       # or N: with simulate, each grasp also executed N times (lift)
                              # with the object displaced by the uncertainty model
                              # (simulate --trials N); the report compares the rankings by
                              # their success under that error
    uncertainty = 0           # or N: plan --uncertainty N (the parallel gripper and URDF
                              # hands), and the report compares the robust ranking too
    normals = "facet"         # or "surface": plan --normals surface (the parallel gripper)
    clearance = 0.002         # m: plan --clearance (every hand; default plan's, 0: none)

    [[objects]]               # one of: names (built-in), path, glob
    names = ["box", "cup"]
    [[objects]]
    path = "parts/gear.stl"   # relative to the suite file; "pkg:PACKAGE/..." inside a package
    units = "mm"              # and the intake options: scale, mass, density, repair, remesh, body
    [[objects]]
    glob = "scans/*.obj"

    [[hands]]
    names = ["parallel", "three"]   # presets, or hand files (paths)

Suites shipped with cagegrasp are named without ``.toml``: ``builtin``, ``pybullet`` and
``execution`` (the gripper's grasps executed in MuJoCo, ``simulate = "tug"``).
"""

from __future__ import annotations

import glob as globlib
import hashlib
import itertools
import json
import os
import stat
import tomllib
from dataclasses import dataclass, field
from importlib import resources

from cagegrasp import __version__
from cagegrasp.checks import is_finite_number, is_integer, short_repr
from cagegrasp.errors import InputError
from cagegrasp.fileio import check_input_file, read_input_bytes
from cagegrasp.limits import MAX_GLOB_FILES, MAX_SUITE_BYTES, MAX_TASKS
from cagegrasp.objects.meshes import check_mesh_path, file_sha256
from cagegrasp.planner.collision import MAX_SAFETY_MARGIN_M, SAFETY_MARGIN_M
from cagegrasp.validate import check_keys, fail, integer

__all__ = ["SHIPPED", "Suite", "Task", "load_suite"]

SHIPPED = ("builtin", "pybullet", "execution")

#: Longest ``time_limit`` of a task, s: a week.  Beyond it the number is a typo (and past
#: about 9e15 s no clock can wait for it).
MAX_TASK_TIME_S = 7 * 24 * 3600

#: Largest seed: TOML's integers are 64-bit (the task's spec is hashed and stored as JSON).
MAX_SEED = 2**63 - 1

#: Most placements or kept grasps per task (``samples``, ``top``): what ``plan`` accepts
#: (:data:`cagegrasp.planner.planning.MAX_SAMPLES`; over ten minutes of LPs per task).
MAX_SAMPLES = 100_000

_TOP = {"name", "description", "seeds", "samples", "top", "time_limit", "settings", "objects"}
_TOP |= {"hands"}
_SETTINGS = {
    "friction": 0.5,
    "table": True,
    "pose": "stable",
    "directions": "paper",
    "escape": False,
    "escape_runs": 1,
    "escape_time": 0.5,
    "simulate": False,
    "simulate_trials": 0,
    "uncertainty": 0,
    "normals": "facet",
    "clearance": SAFETY_MARGIN_M,
}
#: Settings that came after the first results were stored: a task's spec holds them only
#: when they are on, so that the tasks of a suite that leaves them off keep their hashes (and
#: a results folder of before resumes).  A task reads them with their defaults.
_OFF_BY_DEFAULT = ("simulate", "simulate_trials", "uncertainty", "normals")
#: Settings that came later with a default that is on, and their value in the tasks planned
#: before them: a task's spec holds one unless it has that value (``clearance = 0`` plans as
#: before it and keeps the hashes; the default, a margin, plans otherwise, so its tasks get
#: new hashes and results stored before are not taken for theirs).
_LEGACY_VALUES = {"clearance": 0.0}
_OBJECT_KEYS = {"names", "path", "glob", "units", "scale", "mass", "density", "repair"}
_OBJECT_KEYS |= {"remesh", "body"}
_INTAKE_KEYS = ("units", "scale", "mass", "density", "repair", "remesh", "body")

#: The protocols of ``settings.simulate`` (those of
#: :data:`cagegrasp.planner.physics.simulate.PROTOCOLS`; named here so that reading a suite
#: needs no MuJoCo).
SIMULATION_PROTOCOLS = ("lift", "tug", "shake")

#: Most pieces of a mesh ``body`` may pick among.
MAX_BODY = 10**6


def _setting_checks() -> dict:
    """Per setting: ``(check(value) -> bool, what it expects)``; the escape search's limits
    are its own (:func:`cagegrasp.planner.escape.search.check_settings`)."""
    from cagegrasp.planner.escape.search import MAX_RUNS, MAX_TIME_S

    def number(low, high, low_open=False):
        return lambda v: is_finite_number(v) and (v > low if low_open else v >= low) and v <= high

    return {
        "friction": (number(0.0, 10.0), "a number 0-10 (Coulomb mu)"),
        "table": (lambda v: isinstance(v, bool), "true or false"),
        "pose": (lambda v: isinstance(v, str), "a string"),
        "directions": (lambda v: isinstance(v, str), "a string"),
        "escape": (lambda v: isinstance(v, bool), "true or false"),
        "escape_runs": (lambda v: is_integer(v, 1, MAX_RUNS), f"an integer 1-{MAX_RUNS}"),
        "escape_time": (number(0.0, MAX_TIME_S, True), f"a number of s > 0, <= {MAX_TIME_S:g}"),
        "simulate": (
            lambda v: v is False or (isinstance(v, str) and v in SIMULATION_PROTOCOLS),
            f"false or one of {', '.join(SIMULATION_PROTOCOLS)}",
        ),
        "simulate_trials": (lambda v: is_integer(v, 0, 1000), "an integer 0-1000 (0: off)"),
        "uncertainty": (lambda v: is_integer(v, 0, 1000), "an integer 0-1000 (0: off)"),
        "normals": (lambda v: v in ("facet", "surface"), "facet or surface"),
        "clearance": (
            number(0.0, MAX_SAFETY_MARGIN_M),
            f"a distance in m 0-{MAX_SAFETY_MARGIN_M:g} (plan --clearance; 0: none)",
        ),
    }


def _check_intake(intake: dict, where: str) -> None:
    """The intake options of an object entry: their kinds, finite and positive numbers (the
    ranges are the intake's, checked in each task)."""
    from cagegrasp.objects.units import UNITS

    def positive(v) -> bool:
        return is_finite_number(v) and v > 0

    for key, value in intake.items():
        if key == "units":
            ok = isinstance(value, str) and (value == "auto" or value in UNITS)
            want = f"one of auto, {', '.join(UNITS)}"
        elif key == "scale":
            ok = positive(value) or (
                isinstance(value, list) and len(value) == 3 and all(map(positive, value))
            )
            want = "a number > 0 or 3 of them"
        elif key in ("mass", "density"):
            ok, want = positive(value), f"a number > 0 ({'kg' if key == 'mass' else 'kg/m^3'})"
        elif key in ("repair", "remesh"):
            ok, want = isinstance(value, bool), "true or false"
        else:  # body
            ok, want = is_integer(value, 0, MAX_BODY), f"an integer 0-{MAX_BODY}"
        if not ok:
            fail(where, f"{key}: expected {want}, got {short_repr(value)}")


@dataclass(frozen=True)
class Task:
    """One plan of a suite.

    Attributes
    ----------
    spec : dict
        JSON-ready: ``object`` (a built-in name or an absolute path), ``label``, ``intake``,
        ``hand``, ``seed``, ``samples``, ``top``, ``settings``, ``time_limit``.
    key : str
        The task's hash (SHA-256 of the spec, the object file's SHA-256 and the cagegrasp
        version): its result's name in the store.
    """

    spec: dict
    key: str


@dataclass
class Suite:
    """A suite: its name, where it came from, and its tasks in a fixed order."""

    name: str
    source: str
    description: str = ""
    tasks: list[Task] = field(default_factory=list)


def task_key(spec: dict, hashes: dict | None = None) -> str:
    """The hash of a task: its spec, the object file's contents, the cagegrasp version, and
    for a task planned under uncertainty the robust rule's version
    (:data:`~cagegrasp.planner.uncertainty.ROBUST_RULE`) (``hashes``: the files' SHA-256 known
    so far, by path, filled on the way)."""
    content = None
    obj = spec["object"]
    if os.path.isabs(obj) and os.path.isfile(obj):
        hashes = {} if hashes is None else hashes
        if obj not in hashes:
            hashes[obj] = file_sha256(obj)
        content = hashes[obj]
    key = {"spec": spec, "file": content, "version": __version__}
    if (spec.get("settings") or {}).get("uncertainty"):
        from cagegrasp.planner.uncertainty import ROBUST_RULE

        key["robust_rule"] = ROBUST_RULE  # a result ranked by another rule is not this task's
    blob = json.dumps(key, sort_keys=True).encode()
    return hashlib.sha256(blob).hexdigest()[:24]


def _resolve(path: str, base: str, where: str = "suite") -> str:
    """A suite's path: ``pkg:PACKAGE/PATH`` inside an installed package, else relative to
    the suite's folder (``base``).

    Raises
    ------
    InputError
        A ``pkg:`` path without a top-level package name, or without a path that stays
        inside the package.
    """
    if not path.startswith("pkg:"):
        return path if os.path.isabs(path) else os.path.join(base, path)
    package, _, rest = path[4:].partition("/")
    folder = _package_folder(package, f"{where}: {path}")
    parts = [p for p in rest.split("/") if p not in ("", ".")]
    if not parts:
        raise InputError(f"{where}: {path}: no file named inside the package (pkg:{package}/PATH)")
    if ".." in parts or rest.startswith("/"):
        raise InputError(f"{where}: {path}: must stay inside the package (relative, no '..')")
    return os.path.join(folder, *parts)


def _package_folder(package: str, where: str = "suite") -> str:
    """The folder of an installed package, found without importing it (a suite names files,
    it does not run code: ``pkg:this/x`` once printed the Zen of Python).

    Raises
    ------
    InputError
        Not a top-level package name, not installed, or a module rather than a package.
    """
    from importlib.util import find_spec

    if not package.isidentifier():
        raise InputError(
            f"{where}: expected a top-level package name, got {package!r} (pkg:PACKAGE/PATH)"
        )
    try:
        spec = find_spec(package)  # a top-level name: the finders look, nothing is imported
    except (ImportError, ValueError):
        spec = None
    if spec is None:
        extra = " (the 'meshes' extra)" if package == "pybullet_data" else ""
        raise InputError(f"{where}: package {package!r} is not installed{extra}")
    folders = list(spec.submodule_search_locations or [])
    if not folders:
        raise InputError(f"{where}: {package!r} is a module, not a package")
    return folders[0]


def _check_suite_file(path: str) -> None:
    """Refuse what is not a regular file of at most :data:`MAX_SUITE_BYTES`, before reading
    it (a named pipe would block, a huge file take minutes to parse)."""
    st = os.stat(path)
    if not stat.S_ISREG(st.st_mode):
        raise InputError(f"{path}: not a regular file")
    if st.st_size > MAX_SUITE_BYTES:
        raise InputError(
            f"{path}: {st.st_size} bytes, more than the {MAX_SUITE_BYTES} a suite may have "
            "(a suite lists objects and hands; split it)"
        )


def _mesh_file(path: str, where: str) -> str:
    """``path`` (absolute), refused if it is in a system folder or not a regular file
    (:func:`~cagegrasp.objects.meshes.check_mesh_path`), before anything reads or hashes it."""
    try:
        check_mesh_path(path)
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None
    return os.path.abspath(path)


def _objects(entries, base: str, where: str) -> list[tuple[str, str, dict]]:
    """``(object, label, intake)`` per object of the suite."""
    if not isinstance(entries, list) or not entries:
        fail(where, "objects: expected a non-empty list of [[objects]] tables")
    out = []
    for i, e in enumerate(entries):
        w = f"{where}: objects[{i}]"
        if not isinstance(e, dict):
            fail(w, "expected a table")
        check_keys(e, _OBJECT_KEYS, w)
        intake = {k: e[k] for k in _INTAKE_KEYS if k in e}
        _check_intake(intake, w)
        kinds = [k for k in ("names", "path", "glob") if k in e]
        if len(kinds) != 1:
            fail(w, "give exactly one of names, path, glob")
        if "names" in e:
            names = e["names"]
            if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
                fail(w, "names: expected a list of built-in object names")
            out += [(n, n, intake) for n in names]
        elif "path" in e:
            if not isinstance(e["path"], str) or not e["path"]:
                fail(w, "path: expected a file name")
            path = _resolve(e["path"], base, w)
            out.append((_mesh_file(path, w), os.path.basename(path), intake))
        else:
            if not isinstance(e["glob"], str) or not e["glob"]:
                fail(w, "glob: expected a pattern")
            pattern = _resolve(e["glob"], base, w)
            _mesh_file(pattern, w)  # before the search: /proc/*/... is refused, not listed
            found = sorted(itertools.islice(globlib.iglob(pattern), MAX_GLOB_FILES + 1))
            if len(found) > MAX_GLOB_FILES:
                fail(w, f"glob {e['glob']!r} matches more than {MAX_GLOB_FILES} files")
            if not found:
                fail(w, f"glob {e['glob']!r} matches no file")
            cut = min((pattern.find(c) for c in "*?[" if c in pattern), default=len(pattern))
            root = os.path.dirname(pattern[:cut])
            out += [(_mesh_file(f, w), os.path.relpath(f, root), intake) for f in found]
    return out


def _hands(entries, base: str, where: str) -> list[str]:
    if not isinstance(entries, list) or not entries:
        fail(where, "hands: expected a non-empty list of [[hands]] tables")
    out = []
    for i, e in enumerate(entries):
        if not isinstance(e, dict) or set(e) != {"names"} or not isinstance(e["names"], list):
            fail(f"{where}: hands[{i}]", "expected names = [...]")
        for n in e["names"]:
            if not isinstance(n, str):
                fail(f"{where}: hands[{i}]", "names: expected strings")
            path = n if os.path.isabs(n) else os.path.join(base, n)
            is_file = os.path.lexists(path) and not os.path.isdir(path)  # a pipe: refused later
            out.append(os.path.abspath(path) if is_file else n)
    return out


def load_suite(name_or_path: str) -> Suite:
    """A shipped suite by name (:data:`SHIPPED`) or a suite file, expanded into tasks.

    Raises
    ------
    InputError
        Unreadable TOML, unknown keys, values of the wrong kind (naming the place).
    """
    if name_or_path in SHIPPED and not os.path.exists(name_or_path):
        text = (
            resources.files("cagegrasp.planner.bench.suites")
            .joinpath(f"{name_or_path}.toml")
            .read_text()
        )
        where, base = f"suite {name_or_path}", os.getcwd()
    else:
        hint = (
            "" if os.path.lexists(name_or_path) else f" (or a shipped suite: {', '.join(SHIPPED)})"
        )
        try:
            check_input_file(name_or_path, hint=hint)  # a pipe is never opened
            _check_suite_file(name_or_path)  # its size, before it is read
            text = read_input_bytes(name_or_path, hint=hint).decode("utf-8")
        except UnicodeDecodeError:
            raise InputError(f"{name_or_path}: not UTF-8 text") from None
        where, base = name_or_path, os.path.dirname(os.path.abspath(name_or_path))
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{where}: not valid TOML: {exc}") from None
    except RecursionError:
        raise InputError(f"{where}: not valid TOML: nested too deeply") from None
    except ValueError:  # Python reads no integer of more than 4300 digits
        raise InputError(f"{where}: not valid TOML: an integer of too many digits") from None
    check_keys(data, _TOP, where)
    seeds = data.get("seeds", [0])
    if (
        not isinstance(seeds, list)
        or not seeds
        or not all(is_integer(s, 0, MAX_SEED) for s in seeds)
    ):
        fail(where, f"seeds: expected a list of integers 0-{MAX_SEED}")
    samples = integer(data.get("samples", 20), f"{where}: samples", 1, MAX_SAMPLES)
    top = integer(data.get("top", 5), f"{where}: top", 1, MAX_SAMPLES)
    time_limit = integer(data.get("time_limit", 600), f"{where}: time_limit", 1, MAX_TASK_TIME_S)
    settings = dict(_SETTINGS)
    given = data.get("settings", {})
    if not isinstance(given, dict):
        fail(where, "settings: expected a table")
    check_keys(given, _SETTINGS.keys(), f"{where}: settings", name_key=True)
    checks = _setting_checks()
    for key, value in given.items():
        ok, want = checks[key]
        if not ok(value):
            fail(where, f"settings.{key}: expected {want}, got {short_repr(value)}")
        settings[key] = value
    if settings["simulate_trials"] and not settings["simulate"]:
        fail(where, "settings.simulate_trials: needs settings.simulate (a protocol)")
    for key in _OFF_BY_DEFAULT:  # off: not in the spec, so tasks keep their hashes
        if settings[key] == _SETTINGS[key]:
            del settings[key]
    for key, legacy in _LEGACY_VALUES.items():  # as before it: the hashes of before
        if settings[key] == legacy:
            del settings[key]
    objects = _objects(data.get("objects"), base, where)
    hands = _hands(data.get("hands"), base, where)
    count = len(objects) * len(hands) * len(seeds)
    if count > MAX_TASKS:
        fail(
            where,
            f"{len(objects)} objects x {len(hands)} hands x {len(seeds)} seeds = {count} "
            f"tasks, more than {MAX_TASKS}: split the suite",
        )
    suite = Suite(
        str(data.get("name", os.path.basename(where))), where, data.get("description", "")
    )
    hashes: dict[str, str] = {}
    for obj, label, intake in objects:
        for hand in hands:
            for seed in seeds:
                spec = {
                    "object": obj,
                    "label": label,
                    "intake": intake,
                    "hand": hand,
                    "seed": seed,
                    "samples": samples,
                    "top": top,
                    "settings": settings,
                    "time_limit": time_limit,
                }
                suite.tasks.append(Task(spec, task_key(spec, hashes)))
    return suite
