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

    [[objects]]               # one of: names (built-in), path, glob
    names = ["box", "cup"]
    [[objects]]
    path = "parts/gear.stl"   # relative to the suite file; "pkg:PACKAGE/..." inside a package
    units = "mm"              # and the intake options: scale, mass, density, repair, remesh, body
    [[objects]]
    glob = "scans/*.obj"

    [[hands]]
    names = ["parallel", "three"]   # presets, or hand files (paths)

Suites shipped with cagegrasp are named without ``.toml``: ``builtin`` and ``pybullet``.
"""

from __future__ import annotations

import glob as globlib
import hashlib
import json
import os
import tomllib
from dataclasses import dataclass, field
from importlib import resources

from cagegrasp import __version__
from cagegrasp.errors import InputError
from cagegrasp.fileio import read_input_bytes
from cagegrasp.objects.meshes import file_sha256

__all__ = ["SHIPPED", "Suite", "Task", "load_suite"]

SHIPPED = ("builtin", "pybullet")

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
}
_OBJECT_KEYS = {"names", "path", "glob", "units", "scale", "mass", "density", "repair"}
_OBJECT_KEYS |= {"remesh", "body"}
_INTAKE_KEYS = ("units", "scale", "mass", "density", "repair", "remesh", "body")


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


def task_key(spec: dict) -> str:
    """The hash of a task: its spec, the object file's contents, the cagegrasp version."""
    content = None
    obj = spec["object"]
    if os.path.isabs(obj) and os.path.isfile(obj):
        content = file_sha256(obj)
    blob = json.dumps(
        {"spec": spec, "file": content, "version": __version__}, sort_keys=True
    ).encode()
    return hashlib.sha256(blob).hexdigest()[:24]


def _resolve(path: str, base: str) -> str:
    if path.startswith("pkg:"):
        package, _, rest = path[4:].partition("/")
        return os.path.join(_package_folder(package), rest)
    return path if os.path.isabs(path) else os.path.join(base, path)


def _package_folder(package: str) -> str:
    """The folder of an installed package, found without importing it (a suite names files,
    it does not run code: ``pkg:this/x`` once printed the Zen of Python).

    Raises
    ------
    InputError
        Not a top-level package name, not installed, or a module rather than a package.
    """
    from importlib.util import find_spec

    if not package.isidentifier():
        raise InputError(f"suite: pkg:{package}: expected a top-level package name")
    try:
        spec = find_spec(package)  # a top-level name: the finders look, nothing is imported
    except (ImportError, ValueError):
        spec = None
    if spec is None:
        extra = " (the 'meshes' extra)" if package == "pybullet_data" else ""
        raise InputError(f"suite: package {package!r} is not installed{extra}")
    folders = list(spec.submodule_search_locations or [])
    if not folders:
        raise InputError(f"suite: pkg:{package}: {package!r} is a module, not a package")
    return folders[0]


def _fail(where: str, message: str):
    raise InputError(f"{where}: {message}")


def _objects(entries, base: str, where: str) -> list[tuple[str, str, dict]]:
    """``(object, label, intake)`` per object of the suite."""
    if not isinstance(entries, list) or not entries:
        _fail(where, "objects: expected a non-empty list of [[objects]] tables")
    out = []
    for i, e in enumerate(entries):
        w = f"{where}: objects[{i}]"
        if not isinstance(e, dict):
            _fail(w, "expected a table")
        unknown = sorted(set(e) - _OBJECT_KEYS)
        if unknown:
            _fail(w, f"unknown key {unknown[0]!r}")
        intake = {k: e[k] for k in _INTAKE_KEYS if k in e}
        kinds = [k for k in ("names", "path", "glob") if k in e]
        if len(kinds) != 1:
            _fail(w, "give exactly one of names, path, glob")
        if "names" in e:
            names = e["names"]
            if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
                _fail(w, "names: expected a list of built-in object names")
            out += [(n, n, intake) for n in names]
        elif "path" in e:
            path = _resolve(str(e["path"]), base)
            out.append((os.path.abspath(path), os.path.basename(path), intake))
        else:
            pattern = _resolve(str(e["glob"]), base)
            found = sorted(globlib.glob(pattern))
            if not found:
                _fail(w, f"glob {e['glob']!r} matches no file")
            cut = min((pattern.find(c) for c in "*?[" if c in pattern), default=len(pattern))
            root = os.path.dirname(pattern[:cut])
            out += [(os.path.abspath(f), os.path.relpath(f, root), intake) for f in found]
    return out


def _hands(entries, base: str, where: str) -> list[str]:
    if not isinstance(entries, list) or not entries:
        _fail(where, "hands: expected a non-empty list of [[hands]] tables")
    out = []
    for i, e in enumerate(entries):
        if not isinstance(e, dict) or set(e) != {"names"} or not isinstance(e["names"], list):
            _fail(f"{where}: hands[{i}]", "expected names = [...]")
        for n in e["names"]:
            if not isinstance(n, str):
                _fail(f"{where}: hands[{i}]", "names: expected strings")
            path = n if os.path.isabs(n) else os.path.join(base, n)
            is_file = os.path.lexists(path) and not os.path.isdir(path)  # a pipe: refused later
            out.append(os.path.abspath(path) if is_file else n)
    return out


def _positive_int(data: dict, key: str, default: int, where: str) -> int:
    v = data.get(key, default)
    if isinstance(v, bool) or not isinstance(v, int) or v < 1:
        _fail(where, f"{key}: expected an integer >= 1, got {v!r}")
    return v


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
            text = read_input_bytes(name_or_path, hint=hint).decode("utf-8")
        except UnicodeDecodeError:
            raise InputError(f"{name_or_path}: not UTF-8 text") from None
        where, base = name_or_path, os.path.dirname(os.path.abspath(name_or_path))
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{where}: not valid TOML: {exc}") from None
    unknown = sorted(set(data) - _TOP)
    if unknown:
        _fail(where, f"unknown key {unknown[0]!r}")
    seeds = data.get("seeds", [0])
    if (
        not isinstance(seeds, list)
        or not seeds
        or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds)
    ):
        _fail(where, "seeds: expected a list of integers >= 0")
    samples = _positive_int(data, "samples", 20, where)
    top = _positive_int(data, "top", 5, where)
    time_limit = _positive_int(data, "time_limit", 600, where)
    settings = dict(_SETTINGS)
    given = data.get("settings", {})
    if not isinstance(given, dict):
        _fail(where, "settings: expected a table")
    for key, value in given.items():
        if key not in _SETTINGS:
            _fail(where, f"settings.{key}: unknown key")
        if type(value) is not type(_SETTINGS[key]) and not (
            isinstance(_SETTINGS[key], float) and isinstance(value, int)
        ):
            _fail(where, f"settings.{key}: expected a {type(_SETTINGS[key]).__name__}")
        settings[key] = value
    objects = _objects(data.get("objects"), base, where)
    hands = _hands(data.get("hands"), base, where)
    suite = Suite(
        str(data.get("name", os.path.basename(where))), where, data.get("description", "")
    )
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
                suite.tasks.append(Task(spec, task_key(spec)))
    return suite
