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
  written directly: renaming onto it would replace a device node or a pipe with a file;
* a path that is one of the command's inputs, a directory, a read-only file, an empty path or
  a path in a missing directory is refused before anything is written
  (:class:`~cagegrasp.errors.InputError`); a write that fails half-way (disk full) is a
  :class:`~cagegrasp.errors.WriteError` and leaves no temporary file behind.
"""

from __future__ import annotations

import json
import os
import stat
import sys
import tempfile
from collections.abc import Iterable

from cagegrasp import interrupts
from cagegrasp.errors import InputError, WriteError

__all__ = [
    "check_input_file",
    "check_output_path",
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


def parse_json_text(text: str, where: str):
    """Decode JSON text; every problem is an :class:`InputError` naming ``where``."""
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"{where}: not valid JSON: {exc.msg} (line {exc.lineno})") from None
    except RecursionError:
        raise InputError(f"{where}: not valid JSON: nested too deeply") from None
    except ValueError as exc:  # e.g. an integer literal with too many digits
        raise InputError(f"{where}: not valid JSON: {exc}") from None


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
    if os.path.exists(path) and not stat.S_ISREG(os.stat(path).st_mode):
        try:
            with open(path, "wb") as fh:  # a device or a pipe: write through, no rename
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
