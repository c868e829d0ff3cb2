"""The command line: evaluate (table, JSON, JSON Lines on stdin, errors), paper, start-up."""

import io
import json
import os
import subprocess
import sys

import pytest
from test_spec import GOOD

from cagegrasp.planner.cli import main

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXAMPLE = os.path.join(ROOT, "examples", "square_fig1a.json")


def test_evaluate_table(capsys):
    assert main(["evaluate", EXAMPLE]) == 0
    out = capsys.readouterr().out
    assert "min z = 24.227 N" in out
    assert "(-++)/sqrt3" in out


def test_evaluate_json(capsys):
    assert main(["evaluate", EXAMPLE, "--json"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 1
    doc = json.loads(lines[0])
    assert doc["holds"] is True
    assert doc["min"] == pytest.approx(24.23, abs=0.01)
    assert len(doc["profile"]) == 14
    assert {"direction", "value", "blocked"} <= set(doc["profile"][0])
    assert doc["weakest"]["value"] == pytest.approx(doc["min"])
    assert doc["timings"]["total_s"] > 0


def test_evaluate_stdin_lines_with_a_bad_one(monkeypatch, capsys):
    bad = dict(GOOD, mass=-1)
    blocked = json.loads(json.dumps(GOOD))
    for f in blocked["fingers"]:
        f["tau_max"] = None  # position control: a horizontal push is blocked outright
    text = "\n".join(json.dumps(s) for s in (GOOD, bad, blocked)) + "\n"
    monkeypatch.setattr(sys, "stdin", io.StringIO(text))
    assert main(["evaluate", "-", "--json"]) == 2
    cap = capsys.readouterr()
    docs = [json.loads(line) for line in cap.out.splitlines()]
    assert len(docs) == 3  # one line per spec, errors included, so nothing is lost
    assert docs[0]["holds"] and docs[2]["holds"]
    assert "error" in docs[1] and "mass: must be > 0" in docs[1]["error"]
    assert cap.err.strip() == "cagegrasp: error: stdin line 2: mass: must be > 0, got -1"
    assert docs[2]["num_blocked"] > 0
    blocked_entry = next(p for p in docs[2]["profile"] if p["blocked"])
    assert blocked_entry["value"] is None


def test_evaluate_missing_file(capsys):
    assert main(["evaluate", "/nonexistent/spec.json"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("cagegrasp: error: /nonexistent/spec.json: no such file")
    assert len(err.strip().splitlines()) == 1


def _big(spec: dict) -> dict:
    """``spec`` at the largest accepted mass and finger force: z_i of about 1e9 N."""
    big = json.loads(json.dumps(spec))
    big.update(mass=1e5, inertia=1e5 * spec["inertia"], tau_max=1e9)
    big["known_wrench"] = [1e5 * w for w in spec["known_wrench"]]
    return big


def test_evaluate_columns_never_run_together(tmp_path, capsys):
    """Values of 1e9 N and labels of 21 characters (custom directions): every cell stays
    apart, and the columns line up."""
    p = tmp_path / "big.json"
    p.write_text(json.dumps(_big(GOOD)))
    assert main(["evaluate", str(p), "--directions", "uniform:3:1", "--json"]) == 0
    profile = json.loads(capsys.readouterr().out)["profile"]
    assert main(["evaluate", str(p), "--directions", "uniform:3:1"]) == 0
    lines = capsys.readouterr().out.splitlines()
    head = next(i for i, line in enumerate(lines) if line.lstrip().startswith("direction"))
    rows = lines[head + 1 : head + 1 + len(profile)]
    for line, entry in zip(rows, profile, strict=True):
        label, rest = line[2 : 2 + len(entry["label"])], line[2 + len(entry["label"]) :]
        assert label == entry["label"] and rest.startswith(" "), line
        value, *mode, covered = rest.split()
        assert float(value) == pytest.approx(entry["value"], rel=1e-9), line
        assert entry["value"] > 1e8 and " ".join(mode) == entry["mode"], line
        assert float(covered) == pytest.approx(entry["covered_to"], rel=1e-9), line
    ends = {len(line) for line in rows}  # right-aligned last column: one end for every row
    assert len(ends) == 1 and len(lines[head]) == ends.pop()


def test_evaluate_not_json(tmp_path, capsys):
    p = tmp_path / "x.json"
    p.write_text("{not json")
    assert main(["evaluate", str(p)]) == 2
    assert "not valid JSON" in capsys.readouterr().err


def test_evaluate_does_not_hold(tmp_path, capsys):
    spec = json.loads(json.dumps(GOOD))
    spec["fingers"] = spec["fingers"][1:]  # left and right, frictionless: falls
    spec["friction"] = 0.0
    p = tmp_path / "fall.json"
    p.write_text(json.dumps(spec))
    assert main(["evaluate", str(p), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["holds"] is False and doc["min"] is None
    assert all(e["value"] is None for e in doc["profile"])


def test_paper_command(tmp_path, capsys):
    assert main(["paper", "--plots", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "24.227" in out and "52.610" in out and "52.16" in out
    for name in ("table1.png", "fig4.png", "fig6.png"):
        data = (tmp_path / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000


def test_console_script_and_exit_code():
    proc = subprocess.run(
        [sys.executable, "-m", "cagegrasp", "evaluate", "/nonexistent.json"],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert proc.stderr.startswith("cagegrasp: error:")
    assert "Traceback" not in proc.stderr


def test_evaluate_imports_stay_light():
    """evaluate must not pull in trimesh, FCL, OMPL, pinocchio or matplotlib (nor
    importlib.metadata: the version is read for --version and the documents only)."""
    code = (
        "import sys; from cagegrasp.planner.cli import main; "
        f"main(['evaluate', {EXAMPLE!r}, '--json']); "
        "heavy = [m for m in ('trimesh', 'fcl', 'ompl', 'pinocchio', 'matplotlib', 'scipy', "
        "'importlib.metadata') if m in sys.modules]; print(heavy, file=sys.stderr)"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.strip() == "[]"


@pytest.mark.parametrize("method", ["fast", "enumerate"])
def test_evaluate_json_stdout_is_json_lines(method):
    """Nothing but one JSON object per line reaches stdout (no solver banner, no numpy
    types), from a fresh process, on both solution paths."""
    spec = json.dumps(GOOD)
    proc = subprocess.run(
        [sys.executable, "-m", "cagegrasp", "evaluate", "-", EXAMPLE, "--json", "--method", method],
        input=spec + "\n" + spec + "\n",
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert len(lines) == 3
    docs = [json.loads(line) for line in lines]
    assert [d["spec"] for d in docs] == ["stdin line 1", "stdin line 2", EXAMPLE]
    assert docs[2]["min"] == pytest.approx(24.23, abs=0.01)
    assert proc.stderr == ""


@pytest.mark.slow  # the literal path on every paper case: test_paper checks it per case
def test_paper_json_with_enumerate(capsys):
    assert main(["paper", "--json", "--method", "enumerate"]) == 0
    docs = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert len(docs) == 11 and docs[0]["case"] == "fig1a" and docs[0]["method"] == "enumerate"


def test_evaluate_answers_a_pipe_spec_by_spec():
    """A client that waits for each answer before it sends the next spec gets it: the specs
    are batched by what has arrived, never held back for a fuller batch."""
    import select

    spec = json.dumps(json.load(open(EXAMPLE))) + "\n"
    proc = subprocess.Popen(
        [sys.executable, "-m", "cagegrasp", "evaluate", "--json", "-", "--jobs", "2"],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        answers = []
        for _ in range(3):
            proc.stdin.write(spec)
            proc.stdin.flush()
            ready, _, _ = select.select([proc.stdout], [], [], 60)
            assert ready, "no answer to a spec while the pipe stays open"
            answers.append(json.loads(proc.stdout.readline()))
        proc.stdin.close()
        assert proc.wait(timeout=60) == 0
    finally:
        proc.kill()
    assert [a["spec"] for a in answers] == ["stdin line 1", "stdin line 2", "stdin line 3"]
    assert len({a["min"] for a in answers}) == 1


def test_evaluate_keeps_the_order_of_a_batch_with_errors(tmp_path):
    """Good and bad specs in one batch: one line each, in the input's order, the same values
    for every --jobs."""
    good = json.dumps(json.load(open(EXAMPLE)))
    lines = [good, "{not json", good, json.dumps({"fingers": []}), good]
    outs = {}
    for jobs in ("1", "2"):
        proc = subprocess.run(
            [sys.executable, "-m", "cagegrasp", "evaluate", "--json", "-", "--jobs", jobs],
            input="\n".join(lines) + "\n",
            capture_output=True,
            text=True,
            check=False,
        )
        assert proc.returncode == 2, proc.stderr
        got = [json.loads(x) for x in proc.stdout.splitlines()]
        assert [g["spec"] for g in got] == [f"stdin line {i}" for i in range(1, 6)]
        assert ["error" in g for g in got] == [False, True, False, True, False]
        for g in got:
            g.pop("timings", None)
        outs[jobs] = got
    assert outs["1"] == outs["2"]


def test_the_version_has_one_source(capsys):
    """The package's version is pyproject.toml's, through the installed metadata: no copy of
    it in the code."""
    import importlib.metadata
    import tomllib

    import cagegrasp

    with open(os.path.join(ROOT, "pyproject.toml"), "rb") as fh:
        written = tomllib.load(fh)["project"]["version"]
    assert cagegrasp.__version__ == importlib.metadata.version("cagegrasp") == written
    assert main(["--version"]) == 0
    assert capsys.readouterr().out == f"cagegrasp {written}\n"
