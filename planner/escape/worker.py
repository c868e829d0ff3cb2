"""``python -P -m cagegrasp.planner.escape.worker --parent PID``: one escape search.

Reads a pickled job from stdin (written by :func:`cagegrasp.planner.escape.escape_search`, its
own parent: the pipe is trusted), writes the result as JSON on stdout.  Exit codes: 0 done;
2 bad input (the message is the last line on stderr); anything else is a crash, and
``SIGALRM`` means a planner call overran its hard limit.
"""

from __future__ import annotations

import argparse
import json
import pickle
import signal
import sys

from cagegrasp.errors import InputError
from cagegrasp.planner.workers import die_with_parent, quiet_worker_signals


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="cagegrasp-escape-worker")
    parser.add_argument("--parent", type=int, required=True, help="the parent's pid")
    args = parser.parse_args(argv)
    die_with_parent(args.parent)
    quiet_worker_signals()
    signal.signal(signal.SIGALRM, signal.SIG_DFL)  # the per-run limit ends the process
    job = pickle.loads(sys.stdin.buffer.read())

    from cagegrasp.planner.escape.ompl_search import run_search

    try:
        out = run_search(**job)
    except InputError as exc:
        print(str(exc), file=sys.stderr)
        return 2
    sys.stdout.write(json.dumps(out, allow_nan=False))
    sys.stdout.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
