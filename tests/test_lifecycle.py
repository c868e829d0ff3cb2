"""Worker processes of ``plan --jobs``: they end with their parent, and an interrupted plan
leaves the old output and no temporary file behind."""

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from proc_utils import alive, children

from cagegrasp.planner.cli import main

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")


URDF_HAND = str(Path(__file__).parent / "data" / "hands" / "three_finger.hand.json")

#: (object, hand): free fingertips (workers evaluate), a URDF hand (workers close poses too)
PLANS = [("torus", "three"), ("box", URDF_HAND)]


def _start_plan(tmp_path, out, obj="torus", hand="three"):
    cmd = [sys.executable, "-m", "cagegrasp", "plan", obj, "--hand", hand]
    cmd += ["--samples", "3000", "--no-table"]
    cmd += ["--jobs", "2", "-o", str(out), "--quiet"]
    proc = subprocess.Popen(
        cmd, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        kids = children(proc.pid)
        if len(kids) >= 2:
            time.sleep(0.5)
            return proc, kids
        if proc.poll() is not None:
            pytest.fail(f"plan ended early: {proc.stderr.read()}")
        time.sleep(0.05)
    proc.kill()
    pytest.fail("the plan workers did not start")


def _gone(pids, within=30.0):
    """The processes end within ``within`` s (a poll: a generous bound costs nothing when
    they end at once, and spares a loaded machine)."""
    deadline = time.monotonic() + within
    while any(alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    return not any(alive(p) for p in pids)


@pytest.mark.parametrize(
    ("obj", "hand"), [PLANS[0], *(pytest.param(*p, marks=pytest.mark.slow) for p in PLANS[1:])]
)
def test_killing_plan_leaves_no_worker(tmp_path, obj, hand):
    proc, workers = _start_plan(tmp_path, tmp_path / "g.json", obj, hand)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert _gone(workers)


@pytest.mark.parametrize(
    ("sig", "obj", "hand"),
    [
        (signal.SIGTERM, *PLANS[0]),
        pytest.param(signal.SIGINT, *PLANS[1], marks=pytest.mark.slow),
        pytest.param(signal.SIGINT, *PLANS[0], marks=pytest.mark.slow),
        pytest.param(signal.SIGHUP, *PLANS[0], marks=pytest.mark.slow),
    ],
)
def test_a_stopped_plan_is_quiet_and_keeps_the_old_file(tmp_path, sig, obj, hand):
    out = tmp_path / "g.json"
    out.write_text('{"old": true}\n')
    proc, workers = _start_plan(tmp_path, out, obj, hand)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 128 + sig
    assert len(err.strip().splitlines()) == 1, err  # one line, no worker tracebacks
    assert err.startswith("cagegrasp: ")
    assert _gone(workers)
    assert out.read_text() == '{"old": true}\n'
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.json"]


@pytest.mark.parametrize(
    ("sig", "delay"),
    [
        (signal.SIGINT, 0.9),
        (signal.SIGTERM, 0.5),
        pytest.param(signal.SIGINT, 0.15, marks=pytest.mark.slow),
    ],
)
def test_a_signal_at_any_stage_ends_the_command(tmp_path, sig, delay):
    """During the imports, a library's ``except BaseException`` (trimesh's optional imports)
    swallowed Ctrl-C and escape ended with exit 0 (issue 27, item 8): every stage now ends
    with 128 + signum and one line."""
    doc = Path(__file__).parent.parent / "benchmarks" / "cases" / "square_fig2e.grasps.json"
    cmd = [sys.executable, "-m", "cagegrasp", "escape", str(doc), "--runs", "3", "--time", "20"]
    # the interpreter's own start (site, .pth files) comes first: a signal then is Python's
    # to report, before any code of ours runs; the delays count from the end of it
    t0 = time.monotonic()
    subprocess.run([sys.executable, "-c", "import cagegrasp"], check=True)
    start = time.monotonic() - t0
    proc = subprocess.Popen(
        [*cmd, "--quiet"], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    time.sleep(start + delay)
    proc.send_signal(sig)
    sent = time.monotonic()
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + sig, err
    assert len(err.strip().splitlines()) == 1, err
    # stopped, not run to its end (3 runs of 20 s) and then reported; the margin is for a
    # loaded machine
    assert time.monotonic() - sent < 30.0


def test_a_signal_during_shutdown_is_128_plus_signum(tmp_path):
    """``bench`` under SIGTERM at shutdown (a Dask cluster's ``atexit`` callback) ended with
    -15 (issue 27, item 8): after the command, a signal still ends the process with 128 +
    signum and one line."""
    script = tmp_path / "late.py"
    script.write_text(
        "import atexit, sys, time\n"
        "from cagegrasp import interrupts\n"
        "atexit.register(time.sleep, 30)\n"
        "interrupts.until_exit('cagegrasp')\n"
        "print('done', flush=True)\n"
    )
    proc = subprocess.Popen(
        [sys.executable, str(script)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    assert proc.stdout.readline() == "done\n"
    time.sleep(0.3)  # in the atexit callback by now
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=20)
    assert proc.returncode == 143
    assert err == "cagegrasp: stopped by SIGTERM\n"


def test_an_interruption_raised_where_python_cannot_raise_is_not_printed(capsys):
    """A signal that lands in a gc callback (distributed's) was printed as "Exception ignored
    in ..." with a traceback, and swallowed (issue 27, item 8): it is remembered, silent."""
    import gc

    from cagegrasp import interrupts

    def callback(phase, info):
        if phase == "start":
            signal.raise_signal(signal.SIGTERM)

    with pytest.raises(interrupts.Interrupted), interrupts.handled():
        gc.callbacks.append(callback)
        try:
            gc.collect()
        finally:
            gc.callbacks.remove(callback)
        assert interrupts.received() == signal.SIGTERM
        interrupts.check()
    assert "Exception ignored" not in capsys.readouterr().err


def test_an_error_the_interruption_caused_reads_as_stopped(monkeypatch, capsys):
    """SIGTERM inside ``import mujoco`` (swallowed on the way) left the module half made, and
    validate said "needs MuJoCo" with exit 2 (issue 27, item 8): after a signal, an error is
    the signal's."""
    from cagegrasp.errors import ExtraMissingError
    from cagegrasp.planner.cli import commands

    def broken(args):
        try:
            signal.raise_signal(signal.SIGTERM)
        except BaseException:  # an optional import's guard
            pass
        raise ExtraMissingError("the physics check needs MuJoCo")

    monkeypatch.setitem(commands.COMMANDS, "objects", broken)
    assert main(["objects"]) == 128 + signal.SIGTERM
    assert capsys.readouterr().err == "cagegrasp: stopped by SIGTERM\n"


def test_a_signal_a_command_received_is_not_raised_again_after_it(monkeypatch, capsys, tmp_path):
    """A command that ended on a signal left it remembered, and a later file write in the
    same process (the next in-process test) raised it again as a KeyboardInterrupt: the
    memory of a block is the block's."""
    from cagegrasp import fileio, interrupts
    from cagegrasp.planner.cli import commands

    def swallowed(args):
        try:
            signal.raise_signal(signal.SIGTERM)
        except BaseException:  # an optional import's guard
            pass
        return 0

    monkeypatch.setitem(commands.COMMANDS, "objects", swallowed)
    assert main(["objects"]) == 128 + signal.SIGTERM
    assert interrupts.received() is None
    interrupts.check()  # does not raise
    fileio.write_text(str(tmp_path / "out.txt"), "after\n")
    assert (tmp_path / "out.txt").read_text() == "after\n"
