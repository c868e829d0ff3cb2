"""What every hand model shares: overrides, its JSON form, reading it back (with presets),
and the check of a force limit."""

from __future__ import annotations

from dataclasses import MISSING, asdict, fields, replace
from typing import TYPE_CHECKING, Any, ClassVar

from cagegrasp.checks import is_finite_number
from cagegrasp.errors import InputError
from cagegrasp.validate import check_keys

__all__ = ["HandSpec", "check_tau_max"]


def check_tau_max(name: str, tau) -> None:
    """A joint force limit: a number >= 0 N, or ``None`` (position control).

    Raises
    ------
    InputError
    """
    if tau is not None and not (is_finite_number(tau) and tau >= 0):
        raise InputError(f"hand {name}: tau_max must be a number >= 0 N or null")


class HandSpec:
    """Mixin of the hand dataclasses: ``with_overrides``, ``to_dict`` and ``from_dict``.

    A subclass names its presets' lookup in ``_preset`` (a static method taking the name).
    """

    if TYPE_CHECKING:  # every subclass is a dataclass (what asdict, fields, replace take)
        __dataclass_fields__: ClassVar[dict[str, Any]]

    @staticmethod
    def _preset(name: str):  # pragma: no cover - every subclass defines it
        raise NotImplementedError

    def with_overrides(self, **kw):
        """A copy with the given fields replaced (``None`` values are ignored, except for
        ``tau_max`` given as ``"position"``, which means position control)."""
        clean = {k: v for k, v in kw.items() if v is not None}
        if clean.get("tau_max") == "position":
            clean["tau_max"] = None
        return replace(self, **clean)

    def source_files(self) -> list[str]:
        """The files the hand is built from beyond its description: none."""
        return []

    def to_dict(self) -> dict:
        """JSON form (also the hand file format)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data, where: str = "hand"):
        """A hand from its JSON form: the class's fields, optionally starting from
        ``"preset": NAME`` and overriding some of them.

        Raises
        ------
        InputError
            Unknown keys, a missing field, a value of the wrong type, naming ``where``.
        """
        if not isinstance(data, dict):
            raise InputError(f"{where}: expected a JSON object")
        data = dict(data)
        check_keys(data, {f.name for f in fields(cls)} | {"preset"}, where)
        if "preset" in data:
            preset = data.pop("preset")
            if not isinstance(preset, str):
                raise InputError(f"{where}: preset must be a preset's name, got {preset!r}")
            return replace(cls._preset(preset), **data)
        missing = [f.name for f in fields(cls) if f.default is MISSING and f.name not in data]
        if missing:
            raise InputError(f"{where}: missing key {missing[0]!r} (or give a 'preset')")
        return cls(**data)
