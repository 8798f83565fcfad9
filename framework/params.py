"""Plugin parameters: a frozen dataclass per plugin, filled from a TOML table.

An unknown key or a value of the wrong type is a ConfigError that names the table, the
key and what is allowed.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from typing import Any

from .errors import ConfigError


def _kind(tp) -> str:
    return getattr(tp, "__name__", str(tp)).replace("typing.", "")


def _coerce(value: Any, tp, where: str, key: str):
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin is typing.Union or str(origin) == "<class 'types.UnionType'>":
        if value is None and type(None) in args:
            return None
        errors = []
        for a in args:
            if a is type(None):
                continue
            try:
                return _coerce(value, a, where, key)
            except ConfigError as exc:
                errors.append(str(exc))
        raise ConfigError(f"key '{key}' = {value!r} must be one of: {' | '.join(_kind(a) for a in args)}", where)
    if origin is typing.Literal:
        if value not in args:
            raise ConfigError(f"key '{key}' = {value!r} is not allowed; allowed: {', '.join(map(repr, args))}", where)
        return value
    if origin in (tuple, list):
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"key '{key}' must be a list, got {value!r}", where)
        inner = args[0] if args else float
        return tuple(_coerce(v, inner, where, key) for v in value)
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"key '{key}' must be a number, got {value!r}", where)
        if math.isnan(value):
            raise ConfigError(f"key '{key}' is NaN", where)
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"key '{key}' must be an integer, got {value!r}", where)
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"key '{key}' must be true or false, got {value!r}", where)
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"key '{key}' must be a string, got {value!r}", where)
        return value
    return value


def build(cls, table: dict | None, where: str):
    """Instantiate the parameter dataclass ``cls`` from ``table`` (keys other than 'name')."""
    table = {k: v for k, v in (table or {}).items() if k != "name"}
    fields = {f.name: f for f in dataclasses.fields(cls)}
    hints = typing.get_type_hints(cls)
    unknown = sorted(set(table) - set(fields))
    if unknown:
        raise ConfigError(f"unknown key '{unknown[0]}'; allowed: {', '.join(sorted(fields)) or '(none)'}", where)
    values = {k: _coerce(v, hints[k], where, k) for k, v in table.items()}
    try:
        obj = cls(**values)
    except (TypeError, ValueError) as exc:
        raise ConfigError(str(exc), where) from None
    check = getattr(obj, "validate", None)
    if check is not None:
        try:
            check()
        except ValueError as exc:
            raise ConfigError(str(exc), where) from None
    return obj


def describe(cls) -> list[dict]:
    """Rows of (name, type, default, help) from a parameter dataclass; help and units come
    from the field's ``metadata`` ('help', 'unit')."""
    rows = []
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        default = f.default if f.default is not dataclasses.MISSING else (
            f.default_factory() if f.default_factory is not dataclasses.MISSING else None)
        rows.append({"name": f.name, "type": _kind(hints[f.name]), "default": default,
                     "unit": f.metadata.get("unit", ""), "help": f.metadata.get("help", "")})
    return rows
