"""Hostile input, class by class, against the command line as a user runs it: counts of the
outcomes.

Each attempt runs ``python -m cagegrasp ...`` in a fresh process (a time limit of 180 s) on
an input made here from a seed: mesh files damaged, truncated or built to explode, grasps
documents and hand descriptions with fields replaced by hostile values, suites with hostile
numbers, paths and sizes, damaged bench results, malformed and silent scheduler addresses,
and signals at random moments.  An outcome is *good* when the command ran (exit 0) or
refused in one line (exit 1 or 2, ``cagegrasp: error: ...``) or, after a signal, stopped in
one line (128 + signum); *bad* when it printed a traceback, several lines for one error,
gave another exit code, or hung.

Usage: ``python benchmarks/hostile_inputs.py [--seed S] [--per-class N] [--out FILE]``
(about 5 minutes on 2 cores with the default 12 attempts per class).
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import random
import shutil
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor

from _common import RESULTS, machine, write_results

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
HANDS = os.path.join(ROOT, "tests", "data", "hands")
TIMEOUT_S = 180.0

HOSTILE_VALUES = [
    "NaN",
    "Infinity",
    "-Infinity",
    "1e999",
    "1" + "0" * 400,
    "-5",
    "0",
    "1e308",
    '"yes"',
    "null",
    "[]",
    "{}",
    "[" * 50 + "]" * 50,
    '"' + "x" * 5000 + '"',
    "true",
    "-1e-320",
]


def _cmd(*args: str) -> list[str]:
    return [sys.executable, "-m", "cagegrasp", *args]


def classify(rc: int | None, err: str, sent: int | None = None) -> str:
    """One word for an outcome (see the module docstring)."""
    if rc is None:
        return "hang"
    if "Traceback" in err:
        return "traceback"
    lines = [x for x in err.strip().splitlines() if x]
    errors = [x for x in lines if not x.startswith("cagegrasp: warning:")]
    if sent is not None and rc == 128 + sent:
        return "stopped in one line" if len(lines) == 1 else "stopped, noisy"
    if rc == 0:
        return "ran"
    if rc in (1, 2) and len(errors) == 1 and errors[0].startswith("cagegrasp: error: "):
        return f"refused in one line (exit {rc})"
    if rc in (1, 2):
        return "refused, noisy"
    return f"exit {rc}"


GOOD = (
    "ran",
    "stopped in one line",
    "refused in one line (exit 1)",
    "refused in one line (exit 2)",
)


def run(argv: list[str], cwd: str, signal_after: float | None = None, sig: int = signal.SIGINT):
    proc = subprocess.Popen(
        argv, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, errors="replace"
    )
    sent = None
    if signal_after is not None:
        time.sleep(signal_after)
        if proc.poll() is None:
            proc.send_signal(sig)
            sent = sig
    try:
        _, err = proc.communicate(timeout=TIMEOUT_S)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        return None, "", sent
    return proc.returncode, err, sent


# -- the inputs --------------------------------------------------------------------------------
def _box_files(work: str) -> dict[str, bytes]:
    import trimesh

    box = trimesh.creation.box((0.04, 0.05, 0.06))
    out = {
        "stl": box.export(file_type="stl"),
        "ascii.stl": box.export(file_type="stl_ascii").encode(),
        "obj": box.export(file_type="obj").encode(),
        "ply": box.export(file_type="ply"),
        "off": box.export(file_type="off").encode(),
        "glb": box.export(file_type="glb"),
    }
    return out


def mesh_attempts(work: str, rng: random.Random, n: int):
    files = _box_files(work)
    kinds = sorted(files)
    for i in range(n):
        kind = kinds[i % len(kinds)]
        data = bytearray(files[kind])
        how = rng.choice(["truncate", "flip", "garbage", "count"])
        if how == "truncate":
            data = data[: rng.randrange(1, len(data))]
        elif how == "flip":
            for _ in range(rng.randint(1, 40)):
                data[rng.randrange(len(data))] = rng.randrange(256)
        elif how == "garbage":
            data = bytearray(rng.randbytes(rng.randint(1, 5000)))
        elif kind == "stl":
            data[80:84] = struct.pack("<I", rng.choice([0, 1, 2**31, 2**32 - 1]))
        else:
            data += b"\nf 1 2 3 4 5 6 7 8 9\n" * rng.randint(1, 100)
        ext = kind.split(".")[-1]
        path = os.path.join(work, f"mesh{i}.{ext}")
        with open(path, "wb") as fh:
            fh.write(data)
        yield f"{kind} {how}", _cmd("plan", path, "--samples", "2", "--quiet", "-o", path + ".json")
    # built to explode or to block
    bomb = os.path.join(work, "bomb.gltf")
    _instanced_gltf(bomb, 18, 2)
    yield "glTF of instanced meshes", _cmd("plan", bomb, "--quiet", "-o", bomb + ".json")
    deep = os.path.join(work, "deep.gltf")
    _instanced_gltf(deep, 200, 1)
    yield "glTF nested 200 deep", _cmd("plan", deep, "--quiet", "-o", deep + ".json")
    big = os.path.join(work, "big.stl")
    with open(big, "wb") as fh:
        fh.write(b"\0" * 80 + struct.pack("<I", 5_000_000))
        fh.truncate(84 + 50 * 5_000_000)
    yield "binary STL of 5e6 faces", _cmd("plan", big, "--quiet", "-o", big + ".json")
    fifo = os.path.join(work, "pipe.stl")
    os.mkfifo(fifo)
    yield "named pipe as mesh", _cmd("plan", fifo, "--quiet")
    link = os.path.join(work, "zero.stl")
    os.symlink("/dev/zero", link)
    yield "link to /dev/zero as mesh", _cmd("plan", link, "--quiet")


def _instanced_gltf(path: str, depth: int, fanout: int) -> None:
    import base64

    tri = struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0)
    nodes = [{"children": [i + 1] * fanout} for i in range(depth)] + [{"mesh": 0}]
    gltf = {
        "asset": {"version": "2.0"},
        "scenes": [{"nodes": [0]}],
        "nodes": nodes,
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"}],
        "bufferViews": [{"buffer": 0, "byteLength": len(tri)}],
        "buffers": [
            {
                "byteLength": len(tri),
                "uri": "data:application/octet-stream;base64," + base64.b64encode(tri).decode(),
            }
        ],
    }
    with open(path, "w") as fh:
        json.dump(gltf, fh)


def _paths(obj, prefix=()):
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield (*prefix, k)
            yield from _paths(v, (*prefix, k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj[:3]):
            yield (*prefix, i)
            yield from _paths(v, (*prefix, i))


def _replace(text: str, path, value: str) -> str:
    """``text`` (JSON) with the value at ``path`` replaced by the raw JSON ``value``."""
    marker = "__HOSTILE__"
    data = json.loads(text)
    node = data
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = marker
    return json.dumps(data).replace(f'"{marker}"', value)


def document_attempts(work: str, rng: random.Random, n: int):
    doc = os.path.join(work, "g.json")
    subprocess.run(
        _cmd("plan", "box", "--samples", "6", "--top", "3", "--quiet", "-o", doc),
        check=True,
        capture_output=True,
    )
    with open(doc) as fh:
        text = fh.read()
    paths = [p for p in _paths(json.loads(text)) if p[0] != "schema"]
    for i in range(n):
        path = rng.choice(paths)
        value = rng.choice(HOSTILE_VALUES)
        bad = os.path.join(work, f"doc{i}.json")
        with open(bad, "w") as fh:
            fh.write(_replace(text, path, value))
        command = rng.choice(["export", "show", "escape"])
        label = f"{command}: {'.'.join(map(str, path))} = {value[:12]}"
        if command == "export":
            yield label, _cmd("export", bad, "--format", "acronym", "-o", bad + ".h5")
        elif command == "show":
            yield label, _cmd("show", bad, "--png", bad + ".png", "--quiet")
        else:
            yield label, _cmd("escape", bad, "--runs", "1", "--time", "0.2", "--quiet")


def hand_attempts(work: str, rng: random.Random, n: int):
    for name in ("three_finger", "prismatic_jaw"):
        shutil.copy(os.path.join(HANDS, f"{name}.urdf"), work)
    sources = {}
    for name in ("three_finger", "prismatic_jaw"):
        with open(os.path.join(HANDS, f"{name}.hand.json")) as fh:
            sources[name] = fh.read()
    for i in range(n):
        name = rng.choice(sorted(sources))
        paths = list(_paths(json.loads(sources[name])))
        path = rng.choice(paths)
        value = rng.choice(HOSTILE_VALUES)
        bad = os.path.join(work, f"hand{i}.hand.json")
        with open(bad, "w") as fh:
            fh.write(_replace(sources[name], path, value))
        label = f"{name} {'.'.join(map(str, path))} = {value[:12]}"
        yield label, _cmd("plan", "box", "--hand", bad, "--samples", "2", "--quiet")


SUITE = """samples = 1
top = 1
time_limit = 60
seeds = [0]
[settings]
friction = 0.5
directions = "uniform:4"
[[objects]]
names = ["box"]
[[hands]]
names = ["parallel"]
"""


def suite_attempts(work: str, rng: random.Random, n: int):
    keys = [
        ("samples = 1", "samples = {}"),
        ("top = 1", "top = {}"),
        ("time_limit = 60", "time_limit = {}"),
        ("seeds = [0]", "seeds = [{}]"),
        ("friction = 0.5", "friction = {}"),
        ('directions = "uniform:4"', "directions = {}"),
        ('names = ["box"]', 'path = "{}"'),
        ('names = ["box"]', 'glob = "{}"'),
    ]
    toml_values = ["nan", "inf", "-inf", "1" + "0" * 30, "-3", "0", "1e308", '"x"', "[[1]]", "{}"]
    paths = ["/proc/self/status", "/proc/*/status", "/dev/zero", "pkg:os/x", "pkg:../x", "pkg:"]
    for i in range(n):
        old, new = rng.choice(keys)
        if new.startswith(("path", "glob")):
            value = rng.choice(paths)
        else:
            value = rng.choice(toml_values)
        path = os.path.join(work, f"suite{i}.toml")
        with open(path, "w") as fh:
            fh.write(SUITE.replace(old, new.format(value)))
        yield (
            f"{new.format(value)[:40]}",
            _cmd(
                "bench", path, "--out", os.path.join(work, f"out{i}"), "--workers", "1", "--quiet"
            ),
        )
    many = os.path.join(work, "million.toml")
    with open(many, "w") as fh:
        fh.write(SUITE.replace("seeds = [0]", f"seeds = [{', '.join(map(str, range(100_000)))}]"))
    yield "a suite of 100,000 tasks", _cmd("bench", many, "--out", os.path.join(work, "m"))


def result_attempts(work: str, rng: random.Random, n: int):
    out = os.path.join(work, "res")
    suite = os.path.join(work, "ok.toml")
    with open(suite, "w") as fh:
        fh.write(SUITE.replace("seeds = [0]", "seeds = [0, 1, 2]"))
    subprocess.run(
        _cmd("bench", suite, "--out", out, "--workers", "1", "--quiet"),
        check=True,
        capture_output=True,
    )
    results = sorted(os.listdir(os.path.join(out, "results")))
    with open(os.path.join(out, "results", results[0])) as fh:
        good = fh.read()
    damages = [
        ("truncated", lambda: good[: len(good) // 2]),
        ("empty", lambda: ""),
        ("an array", lambda: "[1, 2]"),
        ("not UTF-8", lambda: "\udcff"),
        ("deep", lambda: "[" * 100_000),
        ("huge integer", lambda: good.replace('"samples": 1', '"samples": 1' + "0" * 5000)),
    ]
    paths = list(_paths(json.loads(good)))
    for i in range(n):
        copy = os.path.join(work, f"res{i}")
        shutil.copytree(out, copy)
        target = os.path.join(copy, "results", results[0])
        if i < len(damages):
            label, make = damages[i]
            with open(target, "w", errors="surrogateescape") as fh:
                fh.write(make())
        else:
            path = rng.choice(paths)
            value = rng.choice(HOSTILE_VALUES)
            label = f"{'.'.join(map(str, path))} = {value[:12]}"
            with open(target, "w") as fh:
                fh.write(_replace(good, path, value))
        yield label, _cmd("report", copy, "-o", os.path.join(copy, "report"))
        yield f"resume, {label}", _cmd("bench", suite, "--out", copy, "--workers", "1", "--quiet")


def scheduler_attempts(work: str, rng: random.Random, n: int, silent_port: int):
    forms = [
        "tcp://",
        "tcp://host:notaport",
        "tcp://host:99999",
        "::::",
        "http://x:1",
        "",
        "tcp://[::1",
        "tcp://127.0.0.1:-1",
        "inproc://x",
        "tcp://" + "a" * 300 + ":1",
    ]
    suite = os.path.join(work, "s.toml")
    with open(suite, "w") as fh:
        fh.write(SUITE)
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    refused = s.getsockname()[1]
    s.close()
    forms += [f"tcp://127.0.0.1:{silent_port}", f"tcp://127.0.0.1:{refused}"]
    for form in forms[:n] + forms[-2:]:
        yield (
            repr(form)[:40],
            _cmd("bench", suite, "--out", os.path.join(work, "o"), "--scheduler", form, "--quiet"),
        )


def signal_attempts(work: str, rng: random.Random, n: int):
    case = os.path.join(ROOT, "benchmarks", "cases", "square_fig2e.grasps.json")
    suite = os.path.join(work, "s.toml")
    with open(suite, "w") as fh:
        fh.write(SUITE.replace("seeds = [0]", f"seeds = [{', '.join(map(str, range(50)))}]"))
    commands = [
        (
            "plan",
            _cmd("plan", "torus", "--samples", "60", "--quiet", "-o", os.path.join(work, "p.json")),
        ),
        ("escape", _cmd("escape", case, "--runs", "3", "--time", "2", "--quiet")),
        ("bench", _cmd("bench", suite, "--out", os.path.join(work, "sig"), "--quiet")),
        ("validate", _cmd("validate", "paper:fig1a", "--quiet")),
    ]
    for i in range(n):
        name, argv = commands[i % len(commands)]
        delay = rng.uniform(0.05, 6.0)
        sig = rng.choice([signal.SIGINT, signal.SIGTERM])
        yield f"{name} {signal.Signals(sig).name} at {delay:.2f} s", argv, delay, sig


# -- the run -----------------------------------------------------------------------------------
def _silent_server():
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(16)
    held = []

    def accept():
        while True:
            try:
                held.append(server.accept()[0])
            except OSError:
                return

    threading.Thread(target=accept, daemon=True).start()
    return server


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--per-class", type=int, default=12)
    parser.add_argument("--out", default=os.path.join(RESULTS, "hostile_inputs.json"))
    args = parser.parse_args()
    rng = random.Random(args.seed)
    server = _silent_server()
    work = tempfile.mkdtemp(prefix="cagegrasp-hostile-")
    n = args.per_class
    classes = {
        "mesh files": lambda d: mesh_attempts(d, rng, n),
        "grasps documents": lambda d: document_attempts(d, rng, n),
        "hand descriptions": lambda d: hand_attempts(d, rng, n),
        "suites": lambda d: suite_attempts(d, rng, n),
        "bench results": lambda d: result_attempts(d, rng, max(n // 2, 6)),
        "scheduler addresses": lambda d: scheduler_attempts(d, rng, n, server.getsockname()[1]),
        "signals": lambda d: signal_attempts(d, rng, n),
    }
    report: dict = {}
    t_start = time.perf_counter()
    try:
        for name, make in classes.items():
            folder = os.path.join(work, name.replace(" ", "_"))
            os.makedirs(folder)
            attempts = list(make(folder))
            parallel = 1 if name == "signals" else 2  # a signal's moment needs a quiet machine

            def one(att, folder=folder):
                label, argv, *rest = att
                t0 = time.perf_counter()
                rc, err, sent = run(argv, folder, *rest)
                tail = err.strip().splitlines()[-1][:200] if err.strip() else ""
                return {
                    "input": label,
                    "outcome": classify(rc, err, sent),
                    "exit": rc,
                    "said": tail,
                    "wall_s": round(time.perf_counter() - t0, 2),
                }

            with ThreadPoolExecutor(parallel) as pool:
                rows = list(pool.map(one, attempts))
            counts = collections.Counter(r["outcome"] for r in rows)
            report[name] = {"attempts": len(rows), "outcomes": dict(counts), "rows": rows}
            bad = [r for r in rows if r["outcome"] not in GOOD]
            summary = ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
            print(f"{name:20s} {len(rows):3d} attempts: {summary}", flush=True)
            for r in bad:
                print(f"    BAD {r['outcome']}: {r['input']}: {r['said']}", flush=True)
    finally:
        server.close()
        shutil.rmtree(work, ignore_errors=True)
    total = sum(c["attempts"] for c in report.values())
    bad = sum(v for c in report.values() for k, v in c["outcomes"].items() if k not in GOOD)
    print(f"{total} attempts, {bad} bad, in {time.perf_counter() - t_start:.0f} s")
    write_results(
        args.out, {"seed": args.seed, "classes": report, "bad": bad, "machine_at_start": machine()}
    )
    print(f"wrote {args.out}")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
