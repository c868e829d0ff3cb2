"""Results of a suite on disk: one JSON file per task, named by the task's hash.

Each file is written atomically (:mod:`cagegrasp.fileio`) when its task ends, so an
interrupted suite loses nothing that finished, a task's result is there exactly once whatever
retried it, and running the suite again skips what is done.
"""

from __future__ import annotations

import os

from cagegrasp.errors import InputError
from cagegrasp.fileio import json_text, read_json_object, write_text

__all__ = ["ResultStore"]


class ResultStore:
    """The results folder of a suite: ``DIR/results/<task hash>.json`` and ``DIR/suite.json``.

    Parameters
    ----------
    directory : str
        Created if missing.
    """

    def __init__(self, directory: str):
        self.directory = directory
        self.results = os.path.join(directory, "results")
        try:
            os.makedirs(self.results, exist_ok=True)
        except OSError as exc:
            raise InputError(f"--out {directory}: cannot create: {exc.strerror}") from None

    def path(self, key: str) -> str:
        return os.path.join(self.results, f"{key}.json")

    def done(self) -> set[str]:
        """Hashes of the tasks with a result."""
        return {f[:-5] for f in os.listdir(self.results) if f.endswith(".json")}

    def put(self, key: str, spec: dict, result: dict) -> None:
        """Store a task's result (atomically)."""
        write_text(self.path(key), json_text({"task": key, "spec": spec, **result}), "--out")

    def write_suite(self, suite) -> None:
        """Record the suite's tasks (their specs and hashes) beside the results."""
        doc = {
            "suite": suite.name,
            "source": suite.source,
            "tasks": [{"task": t.key, **t.spec} for t in suite.tasks],
        }
        write_text(os.path.join(self.directory, "suite.json"), json_text(doc), "--out")

    def rows(self) -> list[dict]:
        """Every stored result, by task hash."""
        out = []
        for name in sorted(os.listdir(self.results)):
            if not name.endswith(".json"):
                continue
            out.append(read_json_object(os.path.join(self.results, name), "task result"))
        return out
