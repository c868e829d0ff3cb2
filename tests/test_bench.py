"""Benchmark suites on Dask: suites as data, results stored once per task, resumable runs, a
killed worker, a report."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest
from proc_utils import alive, children

from cagegrasp.errors import InputError
from cagegrasp.planner.bench import ResultStore, load_suite
from cagegrasp.planner.cli import main

pytest.importorskip("distributed", reason="the 'bench' extra (dask.distributed)")

SUITE = """
name = "small"
seeds = [0, 1]
samples = 4
top = 2
time_limit = 120

[settings]
table = false
directions = "uniform:6"

[[objects]]
names = ["box", "cylinder", "square"]

[[objects]]
path = "empty.stl"

[[hands]]
names = ["three"]
"""


@pytest.fixture
def suite_file(tmp_path):
    (tmp_path / "empty.stl").write_text("")
    path = tmp_path / "small.toml"
    path.write_text(SUITE)
    return str(path)


def _stable(results):
    """Results without their timings, by task."""
    return {r["task"]: {k: v for k, v in r.items() if k != "timings"} for r in results}


def _run(suite_file, out, *extra):
    return main(["bench", suite_file, "--out", str(out), "--quiet", *extra])


def test_suite_expands_into_tasks(suite_file):
    suite = load_suite(suite_file)
    assert len(suite.tasks) == 8  # (3 built-ins + 1 file) x 1 hand x 2 seeds
    assert len({t.key for t in suite.tasks}) == 8
    assert load_suite(suite_file).tasks[0].key == suite.tasks[0].key  # stable hashes
    assert {t.spec["label"] for t in suite.tasks} == {"box", "cylinder", "square", "empty.stl"}


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('nme = "x"', "unknown key 'nme'"),
        ("[[objects]]\nnames = [1]\n[[hands]]\nnames = ['three']", "names: expected a list"),
        ("[[objects]]\nglob = 'nothing/*.obj'\n[[hands]]\nnames = ['three']", "matches no file"),
        ("seeds = [-1]\n[[objects]]\nnames = ['box']\n[[hands]]\nnames = ['three']", "seeds"),
        ("[settings]\nmu = 0.3\n[[objects]]\nnames = ['box']", "settings.mu: unknown key"),
        ("this is not toml", "not valid TOML"),
        (
            "[settings]\nsimulate_trials = 5\n[[objects]]\nnames = ['box']",
            "settings.simulate_trials: needs settings.simulate",
        ),
        (
            "[settings]\nsimulate = 'lift'\nsimulate_trials = -1\n[[objects]]\nnames = ['box']",
            r"settings.simulate_trials: expected an integer 0-1000 \(0: off\), got -1",
        ),
    ],
)
def test_bad_suites_are_one_line_errors(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(InputError, match=message):
        load_suite(str(path))


def test_shipped_suites_load():
    assert len(load_suite("builtin").tasks) == 40


# -- --scheduler: why a connection failed (issue 27, item 9) ------------------------------------
TINY = (
    'name = "tiny"\nsamples = 2\ntop = 1\n[[objects]]\nnames = ["box"]\n'
    '[[hands]]\nnames = ["three"]\n'
)


def _scheduler_error(tmp_path, capsys, address) -> str:
    suite = tmp_path / "tiny.toml"
    suite.write_text(TINY)
    assert _run(str(suite), tmp_path / "out", "--scheduler", address) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"cagegrasp: error: --scheduler {address}: "), err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    return err


def test_a_refused_connection_is_not_called_a_timeout(tmp_path, capsys, monkeypatch):
    import socket

    from cagegrasp.planner.bench import run

    monkeypatch.setattr(run, "CONNECT_TIMEOUT_S", 120.0)  # Dask retries for as long
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    sock.close()  # nothing listens there now
    t0 = time.monotonic()
    err = _scheduler_error(tmp_path, capsys, f"tcp://127.0.0.1:{port}")
    assert f"connection refused: nothing listens at 127.0.0.1:{port}" in err
    assert "timed out" not in err.lower()
    assert time.monotonic() - t0 < 30  # at once, not after 120 s of Dask's retries


def test_a_silent_server_is_a_timeout(tmp_path, capsys, monkeypatch):
    """Something accepts the connection and says nothing: Dask alone would wait forever."""
    import socket

    from cagegrasp.planner.bench import run

    def hung(signum, frame):
        raise AssertionError("still waiting for the silent server")

    monkeypatch.setattr(run, "CONNECT_TIMEOUT_S", 1.0)
    old = signal.signal(signal.SIGALRM, hung)
    signal.alarm(30)
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    sock.listen(4)  # the kernel accepts into the backlog; nobody answers
    try:
        port = sock.getsockname()[1]
        t0 = time.monotonic()
        err = _scheduler_error(tmp_path, capsys, f"tcp://127.0.0.1:{port}")
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
        sock.close()
    assert time.monotonic() - t0 < 20
    assert f"timed out: 127.0.0.1:{port} accepted the connection but did not answer" in err
    assert "within 1 s" in err and "refused" not in err


def test_a_connection_that_times_out_says_so(tmp_path, capsys, monkeypatch):
    """A host that drops the connection attempt (cannot be made on loopback: the attempt is
    made to time out where it is made)."""
    import socket

    def dropped(address, timeout=None):
        raise TimeoutError("timed out")

    monkeypatch.setattr(socket, "create_connection", dropped)
    err = _scheduler_error(tmp_path, capsys, "tcp://192.0.2.1:8786")
    assert "timed out: 192.0.2.1:8786 did not accept a connection within 10 s" in err


def test_something_else_at_the_address_is_named(tmp_path, capsys):
    import socket
    import threading

    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(4)

    def answer():  # a web server, say
        while True:
            try:
                conn, _ = server.accept()
            except OSError:
                return
            conn.sendall(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n")
            time.sleep(0.5)
            conn.close()

    threading.Thread(target=answer, daemon=True).start()
    try:
        port = server.getsockname()[1]
        err = _scheduler_error(tmp_path, capsys, f"tcp://127.0.0.1:{port}")
    finally:
        server.close()
    assert f"127.0.0.1:{port} answered, but not as a Dask scheduler" in err


def test_a_host_that_does_not_resolve_is_named(tmp_path, capsys):
    """(The malformed forms are refused before any work: tests/test_tracebacks.py.)"""
    err = _scheduler_error(tmp_path, capsys, "tcp://no-such-host.invalid:8786")
    assert "cannot resolve the host 'no-such-host.invalid'" in err


def test_run_store_resume_and_report(suite_file, tmp_path):
    out = tmp_path / "res"
    assert _run(suite_file, out, "--workers", "1") == 0
    rows = ResultStore(str(out)).rows()
    assert len(rows) == 8
    failed = [r for r in rows if r["status"] == "failed"]
    assert [r["spec"]["label"] for r in failed] == ["empty.stl"] * 2  # a result, not a crash
    assert failed[0]["error_class"] == "MeshError" and "empty file" in failed[0]["error"]
    ok = [r for r in rows if r["status"] == "ok"]
    assert all(r["counts"]["evaluated"] == 4 for r in ok)
    before = {f: os.stat(out / "results" / f).st_mtime_ns for f in os.listdir(out / "results")}
    assert _run(suite_file, out, "--workers", "1") == 0  # everything done: nothing runs
    after = {f: os.stat(out / "results" / f).st_mtime_ns for f in os.listdir(out / "results")}
    assert before == after
    assert main(["report", str(out)]) == 0
    for name in ("index.html", "summary.csv", "holding_rate.png", "min_hist.png"):
        assert (out / name).stat().st_size > 0
    lines = (out / "summary.csv").read_text().splitlines()
    assert len(lines) == 9 and lines[0].startswith("object,hand,seed,status")
    assert (out / "failures.png").exists()  # two tasks failed
    import csv

    table = list(csv.DictReader(lines))
    done = [r for r in table if r["status"] == "ok"]
    assert all(r["requested"] == "4" and r["evaluated"] == "4" for r in done)
    page = (out / "index.html").read_text()
    assert "<th>rejected</th>" in page and "<th>warnings</th>" in page


def test_a_report_with_no_failure_has_no_failures_plot(tmp_path):
    from cagegrasp.planner.bench.report import write_report
    from cagegrasp.planner.bench.task import run_task

    suite = tmp_path / "s.toml"
    suite.write_text(
        'name = "tiny"\nsamples = 2\ntop = 2\n[[objects]]\nnames = ["box"]\n'
        '[[hands]]\nnames = ["three"]\n'
    )
    out = tmp_path / "res"
    store = ResultStore(str(out))  # the tasks run here: the report is what is tested
    tasks = load_suite(str(suite))
    store.write_suite(tasks)
    for task in tasks.tasks:
        store.put(task.key, task.spec, run_task(task.spec))
    written = write_report(str(out))
    assert not any(w.endswith("failures.png") for w in written)
    assert not (out / "failures.png").exists()


def _bench_process(suite_file, out, workers):
    cmd = [sys.executable, "-m", "cagegrasp", "bench", suite_file, "--out", str(out)]
    cmd += ["--workers", str(workers), "--quiet"]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _result_files(folder) -> set[str]:
    """The stored results in ``folder`` (not the temporary file of a write under way,
    ``.cagegrasp-*.tmp``, which an atomic write leaves there until its rename)."""
    return {f for f in os.listdir(folder) if f.endswith(".json")}


def _wait_for_results(out, count, proc, timeout=120):
    deadline = time.monotonic() + timeout
    folder = out / "results"
    while time.monotonic() < deadline:
        if folder.is_dir() and len(_result_files(folder)) >= count:
            return
        if proc.poll() is not None:
            pytest.fail(f"bench ended early: {proc.stderr.read()}")
        time.sleep(0.05)
    proc.kill()
    pytest.fail("no results appeared")


def _workers_of(pid):
    out = []
    for kid in children(pid):
        try:
            with open(f"/proc/{kid}/cmdline", "rb") as fh:
                cmdline = fh.read()
        except OSError:
            continue
        if b"spawn_main" in cmdline:
            out.append(kid)
    return out


@pytest.mark.slow  # a real cluster killed and resumed: 20-35 s; .ci/run runs it
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_killed_worker_loses_nothing_and_duplicates_nothing(suite_file, tmp_path):
    reference = tmp_path / "one"
    assert _run(suite_file, reference, "--workers", "1") == 0
    out = tmp_path / "two"
    proc = _bench_process(suite_file, out, 2)
    _wait_for_results(out, 1, proc)
    workers = _workers_of(proc.pid)
    assert len(workers) == 2
    os.kill(workers[0], signal.SIGKILL)  # Dask reschedules its task on the other worker
    _, err = proc.communicate(timeout=180)
    assert proc.returncode == 0, err
    rows = ResultStore(str(out)).rows()
    assert len(rows) == 8 and len({r["task"] for r in rows}) == 8
    assert _stable(rows) == _stable(ResultStore(str(reference)).rows())


@pytest.mark.slow  # a real cluster killed and resumed: 20-35 s; .ci/run runs it
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_an_interrupted_suite_resumes(tmp_path):
    # tasks of about a second each, so that the interrupt finds the suite still running
    (tmp_path / "empty.stl").write_text("")
    suite_file = tmp_path / "slower.toml"
    suite_file.write_text(
        SUITE.replace("samples = 4", "samples = 40").replace('"uniform:6"', '"paper"')
    )
    suite_file = str(suite_file)
    out = tmp_path / "res"
    proc = _bench_process(suite_file, out, 2)
    _wait_for_results(out, 2, proc)
    workers = _workers_of(proc.pid)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130
    assert err == "cagegrasp: interrupted\n"  # not the scheduler's log of cancelled work
    deadline = time.monotonic() + 30  # a poll: generous for a loaded machine
    while any(alive(w) for w in workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(alive(w) for w in workers)  # the cluster went with it
    first = _result_files(out / "results")
    assert 2 <= len(first) < 8
    assert _run(suite_file, out, "--workers", "2") == 0
    rows = ResultStore(str(out)).rows()
    assert len(rows) == 8 and first <= {f"{r['task']}.json" for r in rows}


def test_a_task_past_its_limit_is_a_failure(monkeypatch):
    from cagegrasp.planner.bench import task as task_module

    monkeypatch.setattr(task_module, "STARTUP_S", 0.0)
    spec = json.loads(json.dumps(load_suite("builtin").tasks[0].spec))
    spec.update(object="sphere", hand="parallel", samples=50, time_limit=0.3)
    out = task_module.execute(spec)
    assert out["status"] == "failed" and out["error_class"] == "Timeout"
    assert "past its limit of 0.3 s" in out["error"]


def test_a_task_row_names_its_rejections_as_shares():
    from cagegrasp.planner.bench.report import summary_rows

    def rejected(counts: dict) -> str:
        spec = {"label": "box", "hand": "parallel", "seed": 0, "samples": 10}
        (row,) = summary_rows([{"spec": spec, "status": "ok", "counts": counts, "task": "t"}])
        return row["rejected"]

    counts = {"candidates": 200, "rejected": {"below_table": 150, "a": 0, "b": 1, "c": 40}}
    assert rejected(counts) == "below_table 75 %, c 20 %, b <1 %"
    assert rejected({"candidates": 0, "rejected": {}}) == ""


def _listening(pids) -> list[str]:
    """Local addresses ("hex-ip:port" as /proc/net shows them) of the TCP sockets the
    processes ``pids`` listen on."""
    inodes = set()
    for pid in pids:
        try:
            for fd in os.listdir(f"/proc/{pid}/fd"):
                try:
                    target = os.readlink(f"/proc/{pid}/fd/{fd}")
                except OSError:
                    continue
                if target.startswith("socket:["):
                    inodes.add(target[8:-1])
        except OSError:
            continue
    out = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        with open(table) as fh:
            for line in fh.readlines()[1:]:
                parts = line.split()
                if parts[3] == "0A" and parts[9] in inodes:  # 0A: LISTEN
                    out.append(parts[1])
    return out


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_the_local_cluster_listens_on_loopback_only(suite_file, tmp_path):
    proc = _bench_process(suite_file, tmp_path / "res", 2)
    try:
        seen = []
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and proc.poll() is None:
            tree = [proc.pid]
            for pid in list(tree):
                tree.extend(children(pid))
            for pid in list(tree):
                tree.extend(c for c in children(pid) if c not in tree)
            seen = _listening(tree)
            if len(seen) >= 3:  # the scheduler, its HTTP server, workers
                break
            time.sleep(0.2)
        assert len(seen) >= 3, seen
        loopback = ("0100007F:", "00000000000000000000000001000000:")  # 127.0.0.1, ::1
        assert all(a.startswith(loopback) for a in seen), seen
    finally:
        proc.kill()
        proc.communicate()


#: Module names a helper process of bench imports when it starts (standard library, Dask's
#: dependencies), planted in the working directory: none may run.
PLANTED = ("signal", "selectors", "runpy", "tornado", "msgpack", "cloudpickle", "psutil")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="helper processes")
def test_no_helper_process_runs_code_from_the_working_directory(tmp_path):
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    for name in PLANTED:
        code = f"open({str(tmp_path / ('ran-' + name))!r}, 'w').close()\n"
        if name in ("tornado", "msgpack"):  # a package, not a module
            (cwd / name).mkdir()
            (cwd / name / "__init__.py").write_text(code)
        else:
            (cwd / f"{name}.py").write_text(code)
    suite = tmp_path / "s.toml"
    suite.write_text(
        'name = "tiny"\nsamples = 2\ntop = 1\n[settings]\ntable = false\n'
        'directions = "uniform:6"\n[[objects]]\nnames = ["box", "sphere"]\n'
        '[[hands]]\nnames = ["three"]\n'
    )
    # the console script, as a user starts it (its own folder first on sys.path, and no -P
    # for the children to inherit)
    script = os.path.join(os.path.dirname(sys.executable), "cagegrasp")
    if not os.path.exists(script):
        pytest.skip("the cagegrasp console script is not beside this interpreter")
    cmd = [script, "bench", str(suite), "--out", str(tmp_path / "r")]
    proc = subprocess.run(
        [*cmd, "--workers", "2", "--quiet"], cwd=cwd, capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, proc.stderr
    ran = sorted(p.name for p in tmp_path.iterdir() if p.name.startswith("ran-"))
    assert ran == []


def test_pkg_paths_find_the_folder_without_importing(tmp_path):
    def load(path: str):
        suite = tmp_path / "s.toml"
        suite.write_text(f'[[objects]]\npath = "{path}"\n[[hands]]\nnames = ["three"]\n')
        return load_suite(str(suite))

    with pytest.raises(InputError, match="'this' is a module, not a package"):
        load("pkg:this/x")  # importing it would print the Zen of Python
    with pytest.raises(InputError, match="expected a top-level package name"):
        load("pkg:os.path/x")
    root = load("pkg:cagegrasp/x.stl").tasks[0].spec["object"]  # (the file: read in the task)
    assert root.endswith(os.path.join("cagegrasp", "x.stl"))


@pytest.mark.slow  # three clusters started and stopped: 15-25 s; .ci/run runs it
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("delay", [1.0, 2.5, 6.0])
def test_a_signal_while_the_cluster_starts_or_takes_tasks_is_one_line(tmp_path, delay):
    """Interrupted while its cluster started, bench printed distributed's atexit traceback;
    while it submitted, the scheduler's log of the cancelled work (issue 27, items 6 and 8)."""
    suite_file = tmp_path / "s.toml"
    seeds = ", ".join(str(i) for i in range(300))
    suite_file.write_text(
        f'seeds = [{seeds}]\nsamples = 2\n[[objects]]\nnames = ["box", "cylinder"]\n'
        '[[hands]]\nnames = ["parallel"]\n'
    )
    proc = _bench_process(str(suite_file), tmp_path / "r", 2)
    time.sleep(delay)
    kids = children(proc.pid)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=90)
    assert proc.returncode == 130
    assert err == "cagegrasp: interrupted\n"
    deadline = time.monotonic() + 10
    while any(alive(k) for k in kids) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(alive(k) for k in kids)


# -- simulated execution in a suite (issue 25) -------------------------------------------------
def test_a_suite_that_simulates_stores_outcomes_and_reports_them(tmp_path):
    pytest.importorskip("mujoco", reason="the 'physics' extra")
    from cagegrasp.planner.bench.report import write_report
    from cagegrasp.planner.bench.store import read_result
    from cagegrasp.planner.bench.task import run_task

    suite = tmp_path / "s.toml"
    suite.write_text(
        'name = "sim"\nsamples = 3\ntop = 3\n[settings]\nsimulate = "lift"\n'
        '[[objects]]\nnames = ["box"]\n[[hands]]\nnames = ["parallel", "three"]\n'
    )
    out = tmp_path / "res"
    store = ResultStore(str(out))
    tasks = load_suite(str(suite))
    store.write_suite(tasks)
    for task in tasks.tasks:
        store.put(task.key, task.spec, run_task(task.spec))
    by_hand = {}
    for task in tasks.tasks:
        r = read_result(store.path(task.key), task.key)  # the checks of a stored result pass
        by_hand[task.spec["hand"]] = r
    gripper, tips = by_hand["parallel"], by_hand["three"]
    assert gripper["simulation"] == {"protocol": "lift", "skipped": None}
    sims = [g["simulation"] for g in gripper["top"]]
    assert len(sims) == 3 and all(s["success"] for s in sims)  # the box at mu 0.5 lifts
    assert gripper["timings"]["simulation_s"] > 0
    assert "not a gripper or URDF-hand document" in tips["simulation"]["skipped"]
    assert all(g["simulation"] is None for g in tips["top"])
    written = write_report(str(out))
    assert any(w.endswith("simulation.csv") for w in written)
    page = (out / "index.html").read_text()
    assert "Simulated execution (lift, MuJoCo)" in page
    assert "not simulated: three" in page


def test_a_damaged_simulation_in_a_result_is_refused():
    from cagegrasp.planner.bench.store import check_result

    result = {
        "task": "k",
        "spec": {
            "object": "box",
            "label": "box",
            "hand": "parallel",
            "seed": 0,
            "samples": 1,
            "top": 1,
            "time_limit": 10,
            "settings": {},
            "intake": {},
        },
        "status": "ok",
        "error_class": None,
        "error": None,
        "timings": {},
        "object": {
            "name": "box",
            "mass_kg": 0.2,
            "size_m": 0.1,
            "faces": 12,
            "notes": [],
            "units": None,
        },
        "hand": "parallel",
        "counts": {
            "candidates": 1,
            "evaluated": 1,
            "holding": 1,
            "failed": 0,
            "rejected": {},
            "failures": {},
        },
        "top": [
            {
                "rank": 1,
                "status": "holds",
                "min": 1.0,
                "all_blocked": False,
                "sum_finite": 1.0,
                "epsilon": 0.1,
                "contacts": 8,
                "escape": None,
                "simulation": {
                    "success": False,
                    "phase": "lift",
                    "cause": "fell",
                    "disturbance_N": None,
                    "cpu_time_s": 0.2,
                },
            }
        ],
        "warnings": [],
    }
    with pytest.raises(InputError, match=r"^r: top\[0\]\.simulation\.cause: null on success"):
        check_result(result, "r")
    result["top"][0]["simulation"]["cause"] = "slipped"
    check_result(result, "r")
    result["top"][0]["simulation"]["trials"] = {"count": 5, "success_rate": 1.5, "cpu_time_s": 1}
    with pytest.raises(InputError, match=r"^r: top\[0\]\.simulation\.trials\.success_rate"):
        check_result(result, "r")
    result["top"][0]["simulation"]["trials"]["success_rate"] = 0.4
    check_result(result, "r")
    result["simulation"] = {"protocol": "wiggle", "skipped": None}
    with pytest.raises(InputError, match=r"^r: simulation\.protocol: one of lift, tug, shake"):
        check_result(result, "r")


def _sim_result(label, grasps, hand="parallel", seed=0, rates=None):
    """A stored result with simulated grasps ``(rank, holds, epsilon, success, pull_N,
    cause)`` (and with ``rates``, per grasp the success rate of 4 trials under error)."""
    top = []
    for i, (rank, holds, eps, ok, pull, cause) in enumerate(grasps):
        top.append(
            {
                "rank": rank,
                "status": "holds" if holds else "does_not_hold",
                "epsilon": eps,
                "simulation": {
                    "success": ok,
                    "cause": cause,
                    "disturbance_N": pull,
                    "cpu_time_s": 0.5,
                },
            }
        )
        if rates is not None:
            top[-1]["simulation"]["trials"] = {
                "count": 4,
                "success_rate": rates[i],
                "cpu_time_s": 0.8,
            }
    return {
        "status": "ok",
        "spec": {"label": label, "hand": hand, "seed": seed},
        "simulation": {"protocol": "tug", "skipped": None},
        "top": top,
    }


def test_the_execution_comparison_counts():
    from cagegrasp.planner.bench.execution import simulation_rows

    # 7 grasps: the measure's top ranks succeed, epsilon prefers failures
    grasps = [
        (1, True, 0.1, True, 20.0, None),
        (2, True, 0.2, True, 15.0, None),
        (3, True, 0.3, False, 0.5, "tugged_out"),
        (4, True, 0.4, True, 12.0, None),
        (5, False, 0.9, False, 0.0, "rotated_out"),
        (6, False, 0.8, True, 3.0, None),
        (7, False, None, False, 0.0, "rotated_out"),
    ]
    rows, totals = simulation_rows([_sim_result("a", grasps)])
    (r,) = rows
    assert (r["simulated"], r["succeeded"], r["holds"], r["holds_succeeded"]) == (7, 4, 4, 3)
    assert r["precision"] == 0.75 and r["recall"] == 0.75
    assert r["top5_of"] == 5 and r["top5_measure"] == 3  # ranks 1-5: 1, 2, 4 succeed
    # by epsilon: 5 (0.9), 6 (0.8), 4 (0.4), 3 (0.3), 2 (0.2): 6, 4, 2 succeed
    assert r["top5_epsilon"] == 3
    assert r["top5_random"] == pytest.approx(5 * 4 / 7, abs=1e-4)
    assert r["top10_of"] == 7 and r["top10_measure"] == r["top10_epsilon"] == 4
    assert r["causes"] == "rotated_out 2, tugged_out 1"
    assert r["rho_measure"] > 0.5 > r["rho_epsilon"]
    (t,) = totals
    assert t["object"] == "all" and t["simulated"] == 7 and t["precision"] == 0.75
    # two tasks pool their counts
    rows, totals = simulation_rows([_sim_result("a", grasps), _sim_result("b", grasps[:2])])
    assert [x["object"] for x in rows] == ["a", "b"]
    assert totals[0]["holds"] == 6 and totals[0]["holds_succeeded"] == 5
    assert totals[0]["top5_of"] == 7 and totals[0]["causes"] == "rotated_out 2, tugged_out 1"


def test_the_comparison_under_pose_and_friction_error():
    from cagegrasp.planner.bench.execution import ERROR_SUCCESS_RATE, simulation_rows

    grasps = [
        (1, True, 0.1, True, 20.0, None),
        (2, True, 0.2, True, 15.0, None),
        (3, True, 0.3, True, 12.0, None),
        (4, False, 0.9, True, 3.0, None),
    ]
    rates = [0.25, 1.0, 0.5, 0.75]
    rows, totals = simulation_rows([_sim_result("a", grasps, rates=rates)])
    (r,) = rows
    assert ERROR_SUCCESS_RATE == 0.5
    assert r["trials"] == 4 and r["cpu_s_per_trial"] == 0.2
    # success under error: a rate of at least 0.5 (ranks 2, 3, 4)
    assert r["err_succeeded"] == 3 and r["err_holds_succeeded"] == 2
    assert r["err_precision"] == round(2 / 3, 4) and r["err_recall"] == round(2 / 3, 4)
    assert r["top5_of"] == 4 and r["top5_err_measure"] == 2.5  # the sum of the rates
    assert r["top10_err_epsilon"] == 2.5 and r["top5_err_random"] == 2.5
    assert r["top5_err_robust"] == r["err_robust_precision"] == ""  # no uncertainty
    # top-2: by rank 1.25, by epsilon (4, 3) 1.25; two tasks add up
    rows, totals = simulation_rows(
        [_sim_result("a", grasps, rates=rates), _sim_result("b", grasps, rates=rates)]
    )
    (t,) = totals
    assert t["trials"] == 4 and t["err_succeeded"] == 6 and t["top5_err_measure"] == 5.0
    assert t["err_precision"] == round(4 / 6, 4)
    # without trials the columns are blank
    rows, totals = simulation_rows([_sim_result("a", grasps)])
    assert rows[0]["trials"] == rows[0]["top5_err_measure"] == totals[0]["err_precision"] == ""


def test_settings_off_by_default_leave_the_task_hashes_alone(tmp_path):
    """Settings that came later (simulate, uncertainty, normals) are in a task's spec only
    when on: a suite that leaves them off keeps its tasks' hashes (its results resume)."""
    text = 'name = "k"\nsamples = 2\n[[objects]]\nnames = ["box"]\n[[hands]]\nnames = ["three"]\n'
    plain, off = tmp_path / "a.toml", tmp_path / "b.toml"
    plain.write_text(text)
    off.write_text(text.replace("samples = 2\n", "samples = 2\n[settings]\nuncertainty = 0\n"))
    a, b = load_suite(str(plain)).tasks[0], load_suite(str(off)).tasks[0]
    assert a.key == b.key
    assert not {"simulate", "simulate_trials", "uncertainty", "normals"} & set(a.spec["settings"])


def test_uncertainty_in_a_suite_applies_to_the_gripper_only():
    from cagegrasp.planner.bench.task import run_task

    spec = {
        "object": "box",
        "label": "box",
        "intake": {},
        "hand": "three",
        "seed": 0,
        "samples": 2,
        "top": 2,
        "time_limit": 120,
        "settings": {
            "friction": 0.5,
            "table": True,
            "pose": "stable",
            "directions": "paper",
            "escape": False,
            "escape_runs": 1,
            "escape_time": 0.5,
            "uncertainty": 3,
            "normals": "surface",
        },
    }
    out = run_task(spec)
    assert out["status"] == "ok", out.get("error")
    notes = [w for w in out["warnings"] if "applies to the parallel gripper" in w]
    assert len(notes) == 2 and all("planned without it" in w for w in notes)
    assert all("robust" not in g and "nominal_rank" not in g for g in out["top"])
    out = run_task({**spec, "hand": "parallel"})
    assert out["status"] == "ok" and all("robust" in g for g in out["top"])
