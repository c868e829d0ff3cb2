"""Progress of long steps on stderr: a live line on a terminal, a plain line every few seconds
otherwise (a log, a pipe, a CI job), nothing with ``--quiet``.

The library never prints: it calls a ``progress(stage, done, total, detail)`` callback
(:data:`ProgressCallback`), and the command line passes a :class:`Progress`.  A step with no
counts of its own (reading a mesh, the table's stable pose, drawing a picture) is wrapped in
:meth:`Progress.step`; a heartbeat thread keeps saying it is alive, so no step longer than
:data:`QUIET_BELOW_S` passes in silence.

* **Terminal** (``live``): one line per step, redrawn in place at most every
  :data:`LIVE_EVERY_S`: ``  sampling 12/100 passed, 345 drawn ... 3.2 s``.
* **Otherwise**: nothing for a step shorter than :data:`QUIET_BELOW_S`; then a line every
  :data:`PLAIN_EVERY_S` (``cagegrasp: sampling: 12/100 passed, 345 drawn (6 s)``), and a last
  one when the step ends (``... done in 14 s``).
"""

from __future__ import annotations

import contextlib
import sys
import threading
import time
from collections.abc import Callable, Iterator

from cagegrasp import interrupts

__all__ = [
    "LIVE_EVERY_S",
    "PLAIN_EVERY_S",
    "QUIET_BELOW_S",
    "Progress",
    "ProgressCallback",
    "progress_for",
]

#: ``progress(stage, done, total, detail)``: ``total`` may be ``None`` (no known end).
ProgressCallback = Callable[[str, int, "int | None", str], None]

#: A step shorter than this says nothing (off a terminal), s: most steps are, and a log of
#: "done in 0.1 s" lines says nothing either.
QUIET_BELOW_S = 2.0

#: Seconds between two plain lines of one step: often enough to see it move, rare enough to
#: keep a log readable (a 10-minute plan: 120 lines).
PLAIN_EVERY_S = 5.0

#: Seconds between two redraws of a live line (10 per second is smooth and costs nothing).
LIVE_EVERY_S = 0.1


class Progress:
    """The command line's progress reporter (see the module docstring).

    Parameters
    ----------
    stream : text stream
        Where to write (stderr).
    live : bool
        Redraw one line in place (a terminal) instead of plain lines.
    prefix : str
        Of plain lines (the program's name).
    clock : callable, optional
        Monotonic seconds (tests give their own).
    heartbeat : bool
        Start a thread that reports a step with no news (off in tests that drive the clock).
    enabled : bool
        ``False``: report nothing (``--quiet``), so that callers need no special case.
    """

    def __init__(
        self,
        stream,
        live: bool,
        prefix: str = "cagegrasp",
        clock: Callable[[], float] = time.monotonic,
        heartbeat: bool = True,
        enabled: bool = True,
    ):
        self.enabled = enabled
        self.stream = stream
        self.live = live
        self.prefix = prefix
        self.clock = clock
        self._lock = threading.Lock()
        self._stage: str | None = None
        self._text = ""
        self._start = 0.0
        self._last = -1e9
        self._printed = False
        self._stop = threading.Event()
        self._thread = None
        if heartbeat and enabled:
            self._thread = threading.Thread(target=self._beat, name="cagegrasp-progress")
            self._thread.daemon = True
            self._thread.start()

    # -- the callback -------------------------------------------------------------------------
    def __call__(self, stage: str, done: int, total: int | None = None, detail: str = "") -> None:
        """Report ``done`` of ``total`` for ``stage`` (a new stage ends the previous one)."""
        interrupts.check()  # a checkpoint: an interruption a library swallowed ends here
        if not self.enabled:
            return
        count = f"{done}" if total is None else f"{done}/{total}"
        text = f"{count} {detail}".strip()
        with self._lock:
            if stage != self._stage:
                self._end_locked()
                self._begin_locked(stage)
            self._text = text
            self._report_locked(force=False)

    @contextlib.contextmanager
    def step(self, stage: str) -> Iterator[None]:
        """A step with no counts: reported while it runs, ended when the block is left."""
        interrupts.check()
        if not self.enabled:
            yield
            return
        with self._lock:
            self._end_locked()
            self._begin_locked(stage)
        try:
            yield
        except BaseException:
            with self._lock:  # it did not get done: no "done" line
                self._end_locked(done=False)
            raise
        self.end()

    def end(self) -> None:
        """End the current step (its last line, if it said anything)."""
        with self._lock:
            self._end_locked()

    def close(self) -> None:
        """End the current step and stop the heartbeat."""
        self.end()
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- inside -------------------------------------------------------------------------------
    def _begin_locked(self, stage: str) -> None:
        self._stage = stage
        self._text = ""
        self._start = self.clock()
        self._last = self._start
        self._printed = False

    def _end_locked(self, done: bool = True) -> None:
        if self._stage is None:
            return
        elapsed = self.clock() - self._start
        if not done:
            if self.live and self._printed:
                self._write("\n")  # the error's line below the step's, not over it
        elif self.live and self._printed:
            self._write(f"\r\033[K  {self._line(elapsed)}\n")
        elif not self.live and self._printed:
            said = f"{self._text}, " if self._text else ""
            self._write(f"{self.prefix}: {self._stage}: {said}done in {elapsed:.0f} s\n")
        self._stage = None

    def _line(self, elapsed: float) -> str:
        text = f" {self._text}" if self._text else ""
        return f"{self._stage}{text} ... {elapsed:.1f} s"

    def _report_locked(self, force: bool) -> None:
        if self._stage is None:
            return
        now = self.clock()
        elapsed = now - self._start
        if self.live:
            if force or now - self._last >= LIVE_EVERY_S or not self._printed:
                self._write(f"\r\033[K  {self._line(elapsed)}")
                self._last, self._printed = now, True
            return
        if elapsed < QUIET_BELOW_S:
            return
        if not self._printed or now - self._last >= PLAIN_EVERY_S:
            text = f"{self._text} " if self._text else ""
            self._write(f"{self.prefix}: {self._stage}: {text}({elapsed:.0f} s)\n")
            self._last, self._printed = now, True

    def _beat(self) -> None:
        while not self._stop.wait(LIVE_EVERY_S if self.live else min(0.5, PLAIN_EVERY_S / 3)):
            with self._lock:
                self._report_locked(force=False)

    def _write(self, text: str) -> None:
        try:
            self.stream.write(text)
            self.stream.flush()
        except (OSError, ValueError):  # stderr closed: progress is not worth an error
            pass


def progress_for(quiet: bool, stream=None) -> Progress:
    """The reporter a command uses (a context manager): silent with ``--quiet``, live on a
    terminal, plain lines otherwise."""
    stream = stream or sys.stderr
    try:
        live = bool(stream.isatty())
    except (AttributeError, ValueError):
        live = False
    return Progress(stream, live, enabled=not quiet)
