"""Files in and out: inputs checked before they are opened, JSON objects read with one-line
errors, and output written safely.

Every file a command reads (a mesh, a hand file, a URDF and its meshes, a document, a spec, a
suite) goes through :func:`check_input_file` before it is opened (README, "Files read"): it must
be a regular file.  A named pipe is refused, not opened (opening one blocks until something
writes to it), and so is a device (``/dev/zero`` never ends), a socket or a directory, each
named for what it is.  :func:`read_input_bytes` reads such a file without ever blocking.

Writing follows three rules (README, "Files written"):

* a regular file (or a new path) is written atomically: a temporary file beside it, flushed
  to disk, then renamed onto the path, so the path holds either the old content or the whole
  new one; a symbolic link is written through (its target is replaced, the link stays), and
  the existing file's permission bits are kept;
* anything else that exists (``/dev/null``, ``/dev/stdout``, a named pipe) is opened and
  written directly: renaming onto it would replace a device node or a pipe with a file; a
  named pipe must get a reader, and the reader must take the output, each within
  :data:`~cagegrasp.limits.FIFO_WAIT_S`;
* a path that is one of the command's inputs, a directory, a read-only file, an empty path or
  a path in a missing directory is refused before anything is written
  (:class:`~cagegrasp.errors.InputError`); a write that fails half-way (disk full) is a
  :class:`~cagegrasp.errors.WriteError` and leaves no temporary file behind.
"""

from __future__ import annotations

import errno
import json
import math
import os
import select
import stat
import sys
import tempfile
import time
from collections.abc import Iterable

from cagegrasp import interrupts
from cagegrasp.errors import InputError, WriteError
from cagegrasp.limits import FIFO_WAIT_S

__all__ = [
    "check_input_file",
    "check_output_path",
    "check_system_folder",
    "json_text",
    "parse_json_text",
    "read_input_bytes",
    "read_json_object",
    "write_bytes",
    "write_json",
    "write_stdout",
    "write_text",
]


def _not_regular(mode: int) -> str:
    """What a file that is not a regular file is, for messages."""
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISFIFO(mode):
        return "a named pipe"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def _refusal(path: str, where: str, mode: int, hint: str) -> str:
    kind = _not_regular(mode)
    if kind == "a directory":
        return f"{where}: is a directory{hint}"
    through = ""
    real = os.path.realpath(path)
    if os.path.islink(path) or real != os.path.abspath(path):
        through = f" ({real})"  # a link to /dev/zero says where it leads
    if kind == "not a regular file":
        return f"{where}: not a regular file{through}{hint}"
    return f"{where}: is {kind}{through}, not a regular file{hint}"


#: Folders whose files are not data: their reads may block or never end (``/proc/kmsg``,
#: ``/dev/zero``), and a glob such as ``/proc/*/status`` lists hundreds of them.
SYSTEM_FOLDERS = ("/proc", "/sys", "/dev")


def check_system_folder(path: str, label: str | None = None, error=InputError) -> None:
    """Refuse a path in (or leading by links into) one of :data:`SYSTEM_FOLDERS`.

    Raises
    ------
    InputError
    """
    real = os.path.realpath(path)
    for top in SYSTEM_FOLDERS:
        if real == top or real.startswith(top + "/"):
            via = "" if os.path.abspath(path) == real else f" (through a link: {real})"
            raise error(
                f"{label or path}: in {top}{via}, a system folder: its files are not data and "
                "may never end"
            )


def check_input_file(
    path: str, label: str | None = None, error: type[InputError] = InputError, hint: str = ""
) -> str:
    """Refuse an input that is not a regular file, from :func:`os.stat` alone (nothing is
    opened, so a named pipe cannot block).

    Parameters
    ----------
    path : str
    label : str, optional
        How messages name the file (default ``path``), e.g. ``"--hand h.json"``.
    error : type
        The :class:`InputError` subclass to raise (a mesh's :class:`MeshError`).
    hint : str
        Added to the message (e.g. ``" (pipe specs into '-')"``).

    Returns
    -------
    str
        ``path``.

    Raises
    ------
    InputError
        ``"no such file"``, ``"a broken symbolic link"``, ``"is a directory"``, ``"is a named
        pipe, not a regular file"``, ``"is a device (/dev/zero), not a regular file"``,
        ``"is a socket, ..."``, or ``"cannot read: <reason>"``.
    """
    where = path if label is None else label
    if not isinstance(path, str) or not path:
        raise error(f"{where or 'input'}: empty path")
    try:
        st = os.stat(path)
    except (FileNotFoundError, NotADirectoryError):
        if os.path.lexists(path):
            raise error(f"{where}: a broken symbolic link (to {os.readlink(path)}){hint}") from None
        raise error(f"{where}: no such file{hint}") from None
    except OSError as exc:  # a permission denied on the way, a name too long, a loop of links
        raise error(f"{where}: cannot read: {exc.strerror or exc}") from None
    if not stat.S_ISREG(st.st_mode):
        raise error(_refusal(path, where, st.st_mode, hint))
    check_system_folder(path, where, error)  # /proc's files say they are regular
    return path


def read_input_bytes(
    path: str, label: str | None = None, error: type[InputError] = InputError, hint: str = ""
) -> bytes:
    """The bytes of an input file, checked by :func:`check_input_file` and opened without
    blocking (a path turned into a named pipe between the check and the open is refused too).

    Raises
    ------
    InputError
    """
    where = path if label is None else label
    check_input_file(path, label, error, hint)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags)
    except OSError as exc:
        raise error(f"{where}: cannot read: {exc.strerror or exc}") from None
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            raise error(_refusal(path, where, mode, hint))
        with os.fdopen(fd, "rb") as fh:
            fd = -1
            return fh.read()
    except OSError as exc:
        raise error(f"{where}: cannot read: {exc.strerror or exc}") from None
    finally:
        if fd >= 0:
            os.close(fd)


def read_json_object(path: str, what: str | None = None) -> dict:
    """The JSON object in ``path``.

    Parameters
    ----------
    path : str
    what : str, optional
        What the file should hold, for messages (e.g. ``"grasps document"``).

    Raises
    ------
    InputError
        When the file is not a regular file (:func:`check_input_file`), cannot be read, is not
        UTF-8 JSON, nests too deeply, or does not hold an object.
    """
    data = read_input_bytes(path)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError(f"{path}: not valid JSON: not UTF-8 text") from None
    data = parse_json_text(text, path)
    if not isinstance(data, dict):
        kind = f" ({what})" if what else ""
        raise InputError(f"{path}: expected a JSON object{kind}, got {type(data).__name__}")
    return data


class _Refused:
    """A number JSON cannot hold, found while decoding (what :func:`parse_json_text` names)."""

    __slots__ = ("what",)

    def __init__(self, what: str):
        self.what = what


def _refused_at(data) -> tuple[str, _Refused] | None:
    """The first :class:`_Refused` in ``data`` (document order) and its path, as the spec's
    messages write it (``grasps[0].pose.matrix[1][3]``)."""
    stack = [(data, "")]
    while stack:
        node, path = stack.pop()
        if isinstance(node, _Refused):
            return path, node
        if isinstance(node, dict):
            items = [(v, f"{path}.{k}" if path else str(k)) for k, v in node.items()]
        elif isinstance(node, list):
            items = [(v, f"{path}[{i}]") for i, v in enumerate(node)]
        else:
            continue
        stack.extend(reversed(items))
    return None


def parse_json_text(text: str, where: str):
    """Decode JSON text; every problem is an :class:`InputError` naming ``where``.

    Strict about numbers (the project writes none of these): ``NaN``, ``Infinity`` and
    ``-Infinity`` (which Python's reader accepts), a number beyond the floating-point range
    (``1e999``) and an integer beyond it (``10**400`` written out) are refused, naming the
    field they are in, so that no reader meets a value it cannot compare or convert.
    """
    refused: list[_Refused] = []

    def constant(name: str) -> _Refused:
        refused.append(_Refused(f"not finite ({name}: not a number JSON allows)"))
        return refused[-1]

    def real(literal: str) -> float | _Refused:
        x = float(literal)
        if math.isinf(x):
            refused.append(_Refused(f"number out of range ({literal[:20]})"))
            return refused[-1]
        return x

    def integer(literal: str) -> int | _Refused:
        x = int(literal)
        if abs(x) > sys.float_info.max:
            digits = len(literal.lstrip("-"))
            refused.append(_Refused(f"number out of range (an integer of {digits} digits)"))
            return refused[-1]
        return x

    try:
        data = json.loads(text, parse_constant=constant, parse_float=real, parse_int=integer)
    except json.JSONDecodeError as exc:
        raise InputError(f"{where}: not valid JSON: {exc.msg} (line {exc.lineno})") from None
    except RecursionError:
        raise InputError(f"{where}: not valid JSON: nested too deeply") from None
    except ValueError as exc:  # e.g. an integer literal with too many digits
        raise InputError(f"{where}: not valid JSON: {exc}") from None
    if refused:
        found = _refused_at(data)
        if found is not None:  # (else a duplicate key replaced it)
            path, bad = found
            raise InputError(f"{where}: {path}: {bad.what}" if path else f"{where}: {bad.what}")
    return data


def _same_file(a: str, b: str) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)


def check_output_path(path: str, option: str = "-o", inputs: Iterable[str] = ()) -> str:
    """Refuse an output path that cannot or must not be written, before any work is done.

    Parameters
    ----------
    path : str
    option : str
        The option that named it, for messages.
    inputs : iterable of str
        Files the command reads: writing onto one of them is refused.

    Returns
    -------
    str
        ``path``.

    Raises
    ------
    InputError
    """
    if not isinstance(path, str) or not path:
        raise InputError(f"{option}: empty path")
    for src in inputs:
        if src and os.path.exists(src) and os.path.exists(path) and _same_file(src, path):
            raise InputError(f"{option} {path}: would overwrite the input {src}")
    if os.path.isdir(path):
        raise InputError(f"{option} {path}: is a directory")
    if os.path.lexists(path) and not os.path.exists(path):
        raise InputError(f"{option} {path}: a broken symbolic link")
    if os.path.exists(path):
        st = os.stat(path)
        if stat.S_ISREG(st.st_mode) and not (st.st_mode & 0o222):
            raise InputError(f"{option} {path}: the file is read-only")
        if not stat.S_ISREG(st.st_mode) and not os.access(path, os.W_OK):
            raise InputError(f"{option} {path}: not writable")
        return path
    directory = os.path.dirname(os.path.realpath(path)) or "."
    if not os.path.isdir(directory):
        raise InputError(f"{option} {path}: no such directory {directory}")
    if not os.access(directory, os.W_OK):
        raise InputError(f"{option} {path}: the directory {directory} is not writable")
    return path


def write_bytes(path: str, data: bytes, option: str = "-o", inputs: Iterable[str] = ()) -> str:
    """Write ``data`` to ``path`` by the rules of the module docstring; returns ``path``.

    Raises
    ------
    InputError
        The path is refused (see :func:`check_output_path`).
    WriteError
        The write failed (nothing is left behind but the old content).
    """
    check_output_path(path, option, inputs)
    interrupts.check()  # a command interrupted on the way writes nothing
    if os.path.exists(path) and stat.S_ISFIFO(os.stat(path).st_mode):
        _write_fifo(path, data, option)
        return path
    if os.path.exists(path) and not stat.S_ISREG(os.stat(path).st_mode):
        try:
            with open(path, "wb") as fh:  # a device: write through, no rename
                fh.write(data)
                fh.flush()
        except OSError as exc:
            raise WriteError(f"{option} {path}: cannot write: {exc.strerror}") from None
        return path
    target = os.path.realpath(path)  # a link is written through: its target is replaced
    directory = os.path.dirname(target) or "."
    mode = None
    if os.path.exists(target):
        mode = stat.S_IMODE(os.stat(target).st_mode)
    try:
        fd, tmp = tempfile.mkstemp(prefix=".cagegrasp-", suffix=".tmp", dir=directory)
    except OSError as exc:
        raise WriteError(f"{option} {path}: cannot write: {exc.strerror}") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        if mode is None:  # mkstemp makes 0600; give a new file the usual mode
            umask = os.umask(0)
            os.umask(umask)
            mode = 0o666 & ~umask
        os.chmod(tmp, mode)
        interrupts.check()
        os.replace(tmp, target)
    except OSError as exc:
        _unlink(tmp)
        raise WriteError(f"{option} {path}: cannot write: {exc.strerror}") from None
    except BaseException:
        _unlink(tmp)
        raise
    return path


def _write_fifo(path: str, data: bytes, option: str) -> None:
    """Write into a named pipe, waiting at most :data:`FIFO_WAIT_S` for a reader to open it
    and for each part of the data to be taken (a pipe nobody reads would hang the command).

    Raises
    ------
    InputError
        No reader, or a reader that stopped reading.
    WriteError
        The reader went away.
    """
    deadline = time.monotonic() + FIFO_WAIT_S
    while True:
        try:
            fd = os.open(path, os.O_WRONLY | os.O_NONBLOCK)
            break
        except OSError as exc:
            if exc.errno != errno.ENXIO:  # ENXIO: no reader has the pipe open
                raise WriteError(f"{option} {path}: cannot write: {exc.strerror}") from None
        if time.monotonic() > deadline:
            raise InputError(
                f"{option} {path}: a named pipe that no process opened for reading within "
                f"{FIFO_WAIT_S:g} s"
            )
        interrupts.check()
        time.sleep(0.05)
    try:
        view = memoryview(data)
        while view:
            _, ready, _ = select.select([], [fd], [], FIFO_WAIT_S)
            if not ready:
                raise InputError(
                    f"{option} {path}: the named pipe's reader took nothing for {FIFO_WAIT_S:g} s"
                )
            try:
                view = view[os.write(fd, view) :]
            except BlockingIOError:
                continue
    except OSError as exc:  # EPIPE: the reader went away
        raise WriteError(f"{option} {path}: cannot write: {exc.strerror}") from None
    finally:
        os.close(fd)


def _unlink(path: str) -> None:
    try:
        os.unlink(path)
    except OSError:
        pass


def write_text(path: str, text: str, option: str = "-o", inputs: Iterable[str] = ()) -> str:
    """:func:`write_bytes` of UTF-8 text."""
    return write_bytes(path, text.encode("utf-8"), option, inputs)


def json_text(document, indent: int | None = 1) -> str:
    """The JSON text the project writes: strict (no NaN), a final newline."""
    return json.dumps(document, indent=indent, allow_nan=False) + "\n"


def write_json(path: str, document, option: str = "-o", inputs: Iterable[str] = ()) -> str:
    """Write a JSON document (indented, strict) safely; returns ``path``."""
    return write_text(path, json_text(document), option, inputs)


def write_stdout(text: str) -> None:
    """Write to standard output and flush, so that a failed write is seen here.

    Raises
    ------
    WriteError
        Standard output is closed, full or broken (a broken pipe is re-raised as
        :class:`BrokenPipeError`: the reader has gone, which is not an error).
    """
    stream = sys.stdout
    if stream is None:
        raise WriteError("cannot write to standard output: it is closed")
    try:
        stream.write(text)
        stream.flush()
    except BrokenPipeError:
        raise
    except (OSError, ValueError) as exc:
        reason = getattr(exc, "strerror", None) or str(exc)
        raise WriteError(f"cannot write to standard output: {reason}") from None
