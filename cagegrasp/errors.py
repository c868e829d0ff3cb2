"""The project's one exception hierarchy.

Every error raised on purpose by cagegrasp derives from :class:`CagegraspError`, so a caller can
catch the whole family at once.  Each class carries the exit code the command line gives it:
2 for bad input (the user can fix it), 1 for a failure inside (a solver, a worker process, the
disk).  The command line prints every one of them as one line, ``cagegrasp: error: ...``.
"""

import os
import traceback
from typing import Self

__all__ = [
    "CagegraspError",
    "ExtraMissingError",
    "InputError",
    "MeshError",
    "SolverError",
    "SpecError",
    "WorkerError",
    "WriteError",
    "error_class",
    "one_line_error",
]


class CagegraspError(Exception):
    """Base class of every error cagegrasp raises on purpose."""

    #: Exit code of the command line for this class of error.
    exit_code = 1


class InputError(CagegraspError, ValueError):
    """Input that cannot be used: wrong shape, non-finite number, non-physical value, a file
    that cannot be read or a path that cannot be written ..."""

    exit_code = 2

    @classmethod
    def at(cls, where: str | None, message: str) -> Self:
        """The error for ``message`` about the value at ``where``: ``"where: message"``.

        Parameters
        ----------
        where : str or None
            The value's place, a path such as ``grasps[2].contacts[0].normal`` (the readers
            of :mod:`cagegrasp.validate` write them); empty or ``None``: the input as a whole,
            and the message stands alone.
        message : str
        """
        return cls(f"{where}: {message}" if where else message)


class MeshError(InputError):
    """A mesh that cannot be used, with what is wrong."""


class SpecError(InputError):
    """A grasp spec (the JSON format of ``cagegrasp evaluate``) that is not valid.

    Parameters
    ----------
    message : str
        What is wrong.
    where : str, optional
        Where in the spec, as a path such as ``fingers[1].contacts[0].normal``.
    """

    def __init__(self, message: str, where: str | None = None):
        self.where = where
        self.message = message
        super().__init__(f"{where}: {message}" if where else message)

    @classmethod
    def at(cls, where: str | None, message: str) -> Self:
        """The error for ``message`` at ``where`` (kept as :attr:`where`)."""
        return cls(message, where or None)


class ExtraMissingError(CagegraspError, ImportError):
    """An optional dependency a feature needs is not installed (the message names the extra
    to install); exit code 2, the user can fix it."""

    exit_code = 2


class SolverError(CagegraspError, RuntimeError):
    """A linear program ended in a state the measure cannot interpret (numerical trouble), or a
    search went past the limit it was given."""


class WorkerError(CagegraspError, RuntimeError):
    """A worker process crashed, was killed, or overran its hard time limit."""


class WriteError(CagegraspError):
    """Output could not be written completely (disk full, I/O error, closed stream)."""


#: Longest one-line reason :func:`one_line_error` gives (a document and a table line stay
#: readable; the exception's class and first words say what happened).
MAX_REASON_CHARS = 300


def one_line_error(exc: BaseException) -> str:
    """The one-line reason a failed candidate, task or spec records.

    A :class:`CagegraspError` is ``"Class: message"``.  Anything else is a bug: the line says
    so and names where it was raised (``file:line`` of the innermost frame), so a report can
    be acted on without the traceback.

    Parameters
    ----------
    exc : BaseException

    Returns
    -------
    str
        One line (newlines folded to spaces), at most :data:`MAX_REASON_CHARS` characters.
    """
    text = " ".join(str(exc).split()) or repr(exc)
    if isinstance(exc, CagegraspError):
        out = f"{type(exc).__name__}: {text}"
    else:
        frames = traceback.extract_tb(exc.__traceback__)
        where = ""
        if frames:
            last = frames[-1]
            parts = os.path.normpath(last.filename).split(os.sep)
            where = f" at {'/'.join(parts[-2:])}:{last.lineno}"
        out = f"internal error {type(exc).__name__}: {text}{where} (please report it)"
    if len(out) > MAX_REASON_CHARS:
        out = out[: MAX_REASON_CHARS - 3] + "..."
    return out


def error_class(reason: str) -> str:
    """The class name in a reason of :func:`one_line_error` (``"KeyError"``,
    ``"SolverError"``): what failures are counted by."""
    head = reason.removeprefix("internal error ")
    return head.split(":", 1)[0].strip() or "Error"
