"""Limits on every stage (issue 27, item 6): each checked before the expensive work, each a
one-line answer."""

from __future__ import annotations

import os
import socket
import threading
import time

import pytest

from cagegrasp import fileio
from cagegrasp.errors import InputError
from cagegrasp.planner.cli import main


# -- outputs: a named pipe ------------------------------------------------------------------
def test_a_named_pipe_without_a_reader_is_refused_in_time(tmp_path, monkeypatch):
    """``plan -o FIFO`` with no reader hung after all its work (issue 27, item 6)."""
    monkeypatch.setattr(fileio, "FIFO_WAIT_S", 0.3)
    fifo = tmp_path / "out.json"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match="named pipe that no process opened for reading"):
        fileio.write_text(str(fifo), "{}\n")


def test_a_named_pipe_whose_reader_stops_is_refused_in_time(tmp_path, monkeypatch):
    monkeypatch.setattr(fileio, "FIFO_WAIT_S", 0.3)
    fifo = tmp_path / "out.json"
    os.mkfifo(fifo)
    fd = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)  # a reader that never reads
    try:
        with pytest.raises(InputError, match=r"reader took nothing for 0\.3 s"):
            fileio.write_bytes(str(fifo), b"x" * (1 << 22))  # more than the pipe buffer
    finally:
        os.close(fd)


def test_a_named_pipe_with_a_reader_gets_everything(tmp_path):
    fifo = tmp_path / "out.json"
    os.mkfifo(fifo)
    data = os.urandom(1 << 20)
    got = []

    def read():
        with open(fifo, "rb") as fh:
            got.append(fh.read())

    reader = threading.Thread(target=read)
    reader.start()
    fileio.write_bytes(str(fifo), data)
    reader.join(10)
    assert got == [data]
    assert fifo.is_fifo()  # written through, not replaced by a file


# -- bench: a scheduler that says nothing ----------------------------------------------------
@pytest.fixture
def silent_port():
    """A port that accepts connections and never says a word."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(8)
    accepted = []

    def accept():
        while True:
            try:
                accepted.append(server.accept()[0])
            except OSError:
                return

    threading.Thread(target=accept, daemon=True).start()
    yield server.getsockname()[1]
    server.close()
    for c in accepted:
        c.close()


def test_a_scheduler_that_says_nothing_is_refused_in_time(
    tmp_path, monkeypatch, capsys, silent_port
):
    """Only the connect had a timeout: a port that accepts and says nothing hung ``bench``
    (issue 27, item 6)."""
    pytest.importorskip("distributed")
    from cagegrasp.planner.bench import run

    monkeypatch.setattr(run, "SCHEDULER_TIMEOUT_S", 1.0)
    t0 = time.monotonic()
    rc = main(
        [
            "bench",
            "builtin",
            "--out",
            str(tmp_path / "r"),
            "--quiet",
            "--scheduler",
            f"tcp://127.0.0.1:{silent_port}",
        ]
    )
    assert rc == 2
    assert time.monotonic() - t0 < 30
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "no answer from a Dask scheduler within 1 s" in err


def test_a_refused_connection_is_not_called_a_timeout():
    distributed = pytest.importorskip("distributed")
    from cagegrasp.planner.bench.run import probe_scheduler

    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()  # nothing listens there now
    with pytest.raises(InputError, match="connection refused: nothing listens there"):
        probe_scheduler(distributed, f"tcp://127.0.0.1:{port}", 1.0)


# -- processes -------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "argv", [["plan", "--jobs", "1000"], ["bench", "builtin", "--out", "r", "--workers", "500"]]
)
def test_more_processes_than_the_machine_runs_are_refused(argv, capsys, tmp_path, monkeypatch):
    """``--jobs`` was not capped by the CPU count (issue 27, item 6)."""
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "processes this machine runs at once" in err
    assert not (tmp_path / "r").exists()


def test_the_pool_refuses_too_many_processes():
    from cagegrasp.planner.workers import OrderedPool, max_jobs

    with pytest.raises(InputError, match="processes this machine runs at once"):
        OrderedPool(abs, max_jobs() + 1)


# -- suites ----------------------------------------------------------------------------------
def _suite(tmp_path, body: str):
    path = tmp_path / "s.toml"
    path.write_text(body)
    return str(path)


def test_a_suite_of_a_million_tasks_is_refused_before_expanding(tmp_path, capsys):
    """A suite of 10^6 tasks took 54 s and 530 MB to load, then a 372 MB suite.json
    (issue 27, item 6): the count is checked before any task is made."""
    seeds = ", ".join(str(i) for i in range(1000))
    names = ", ".join(['"box"'] * 1000)
    path = _suite(
        tmp_path,
        f'seeds = [{seeds}]\n[[objects]]\nnames = [{names}]\n[[hands]]\nnames = ["parallel"]\n',
    )
    t0 = time.monotonic()
    assert main(["bench", path, "--out", str(tmp_path / "r"), "--quiet"]) == 2
    assert time.monotonic() - t0 < 20
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "1000 objects x 1 hands x 1000 seeds = 1000000 tasks, more than 10000" in err
    assert not (tmp_path / "r").exists()


def test_a_suite_file_too_large_or_not_a_file_is_refused_before_reading(tmp_path):
    from cagegrasp.planner.bench.suite import load_suite

    big = tmp_path / "big.toml"
    big.write_text("# " + "x" * (1 << 20) + "\n")
    with pytest.raises(InputError, match="1048579 bytes, more than the 1048576 a suite may have"):
        load_suite(str(big))
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match=r"pipe\.toml: not a regular file"):
        load_suite(str(fifo))  # opening it would block


def test_a_glob_of_too_many_files_is_refused(tmp_path, monkeypatch):
    from cagegrasp.planner.bench import suite

    monkeypatch.setattr(suite, "MAX_GLOB_FILES", 3)
    for i in range(5):
        (tmp_path / f"m{i}.stl").write_text("solid x\nendsolid x\n")
    path = _suite(tmp_path, '[[objects]]\nglob = "*.stl"\n[[hands]]\nnames = ["parallel"]\n')
    with pytest.raises(InputError, match=r"glob '\*\.stl' matches more than 3 files"):
        suite.load_suite(path)


def test_each_object_file_is_hashed_once(tmp_path, monkeypatch):
    from cagegrasp.planner.bench import suite

    (tmp_path / "m.stl").write_text("solid x\nendsolid x\n")
    calls = []
    real = suite.file_sha256
    monkeypatch.setattr(suite, "file_sha256", lambda p: calls.append(p) or real(p))
    path = _suite(
        tmp_path,
        'seeds = [0, 1, 2]\n[[objects]]\npath = "m.stl"\n'
        '[[hands]]\nnames = ["parallel", "three"]\n',
    )
    assert len(suite.load_suite(path).tasks) == 6
    assert calls == [str(tmp_path / "m.stl")]
