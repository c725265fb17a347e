"""The types a model file's values must have, read off the spec dataclasses' fields.

TOML has booleans, integers, floats and strings; Python takes ``True`` for 1
and a string into ``float()`` gives an error that names no key. So each value
of a table built into a spec dataclass is checked against the field's
annotation first, and a wrong one is an error naming the key, the value and
what is expected.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from hexapod.errors import ConfigError

__all__ = ["check_field_types"]

_NUMBERS = {"float": "a number", "int": "an integer", "bool": "true or false"}


def _expected(annotation: object) -> str | None:
    """``"float"``, ``"int"`` or ``"bool"`` for a plain field (``X | None`` too), else None."""
    text = annotation if isinstance(annotation, str) else getattr(annotation, "__name__", "")
    parts = {part.strip() for part in str(text).split("|")} - {"None"}
    return next(iter(parts)) if len(parts) == 1 and next(iter(parts)) in _NUMBERS else None


def check_field_types(cls: type, values: Mapping[str, Any], where: str) -> None:
    """Raise ``ConfigError`` naming ``where.key`` for a value of the wrong type for ``cls``'s field."""
    kinds = {f.name: _expected(f.type) for f in dataclasses.fields(cls)}
    for key, value in values.items():
        kind = kinds.get(key)
        if kind is None or value is None:
            continue
        if kind == "bool":
            ok = isinstance(value, bool)
        elif kind == "int":
            ok = isinstance(value, int) and not isinstance(value, bool)
        else:
            ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        if not ok:
            raise ConfigError(f"{where}.{key}: {value!r}; expected {_NUMBERS[kind]}")
