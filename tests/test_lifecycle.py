"""Worker processes of ``plan --jobs``: they end with their parent, and an interrupted plan
leaves the old output and no temporary file behind."""

import signal
import subprocess
import sys
import time

import pytest
from proc_utils import alive, children

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")


def _start_plan(tmp_path, out):
    cmd = [sys.executable, "-m", "cagegrasp", "plan", "torus", "--hand", "three"]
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


def _gone(pids, within=5.0):
    deadline = time.monotonic() + within
    while any(alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    return not any(alive(p) for p in pids)


def test_killing_plan_leaves_no_worker(tmp_path):
    proc, workers = _start_plan(tmp_path, tmp_path / "g.json")
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert _gone(workers)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT, signal.SIGHUP])
def test_a_stopped_plan_is_quiet_and_keeps_the_old_file(tmp_path, sig):
    out = tmp_path / "g.json"
    out.write_text('{"old": true}\n')
    proc, workers = _start_plan(tmp_path, out)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 128 + sig
    assert len(err.strip().splitlines()) == 1, err  # one line, no worker tracebacks
    assert err.startswith("cagegrasp: ")
    assert _gone(workers)
    assert out.read_text() == '{"old": true}\n'
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.json"]
