"""Reading JSON files with errors that say what is wrong (one line, no traceback)."""

from __future__ import annotations

import json

from cagegrasp.errors import InputError

__all__ = ["read_json_object"]


def read_json_object(path: str) -> dict:
    """The JSON object in ``path``.

    Raises
    ------
    InputError
        When the file cannot be read, is not JSON, or does not hold an object.
    """
    try:
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh)
    except OSError as exc:
        raise InputError(f"{path}: cannot read: {exc.strerror}") from None
    except json.JSONDecodeError as exc:
        raise InputError(f"{path}: not valid JSON: {exc.msg} (line {exc.lineno})") from None
    except UnicodeDecodeError:
        raise InputError(f"{path}: not valid JSON: not UTF-8 text") from None
    if not isinstance(data, dict):
        raise InputError(f"{path}: expected a JSON object")
    return data
