"""Plugin parameters: a frozen dataclass per plugin, filled from a TOML table.

An unknown key or a value of the wrong type is a ConfigError that names the table, the
key and what is allowed, as every error about a scenario reads: ``FILE: [table] key: what``.
A ``validate()`` that raises ``ValueError("key 'name' ...")`` is reported the same way.
"""

from __future__ import annotations

import dataclasses
import math
import re
import typing
from typing import Any

from .errors import ConfigError

_ABOUT_KEY = re.compile(r"^keys? '([^']+)' (.*)$", re.S)


def key_error(message: str, where: str) -> ConfigError:
    """``message`` at ``where`` (``FILE: [table]``), moved to ``FILE: [table] key`` when it
    starts with "key 'key' ...": one way of naming a place for every error."""
    m = _ABOUT_KEY.match(message)
    if m and " and " not in m.group(1):
        rest = m.group(2)
        return ConfigError(rest[2:] if rest.startswith("= ") else rest, f"{where} {m.group(1)}")
    return ConfigError(message, where)


def _kind(tp) -> str:
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin is typing.Literal:
        return " | ".join(map(repr, args))
    if origin is typing.Union or str(origin) == "<class 'types.UnionType'>":
        return " | ".join(_kind(a) for a in args)
    if origin is not None:
        return str(tp).replace("typing.", "")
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
        raise ConfigError(f"{value!r} must be one of: {' | '.join(_kind(a) for a in args)}", f"{where} {key}")
    if origin is typing.Literal:
        if value not in args:
            raise ConfigError(f"{value!r} is not allowed; allowed: {', '.join(map(repr, args))}", f"{where} {key}")
        return value
    if origin in (tuple, list):
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"must be a list, got {value!r}", f"{where} {key}")
        inner = args[0] if args else float
        return tuple(_coerce(v, inner, where, key) for v in value)
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"must be a number, got {value!r}", f"{where} {key}")
        if math.isnan(value):
            raise ConfigError("is NaN", f"{where} {key}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"must be an integer, got {value!r}", f"{where} {key}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"must be true or false, got {value!r}", f"{where} {key}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"must be a string, got {value!r}", f"{where} {key}")
        return value
    return value


def build(cls, table: dict | None, where: str):
    """Instantiate the parameter dataclass ``cls`` from ``table`` (keys other than 'name')."""
    table = {k: v for k, v in (table or {}).items() if k != "name"}
    fields = {f.name: f for f in dataclasses.fields(cls)}
    hints = typing.get_type_hints(cls)
    unknown = sorted(set(table) - set(fields))
    if unknown:
        raise ConfigError(f"unknown key; allowed: {', '.join(sorted(fields)) or '(none)'}", f"{where} {unknown[0]}")
    values = {k: _coerce(v, hints[k], where, k) for k, v in table.items()}
    try:
        obj = cls(**values)
    except (TypeError, ValueError) as exc:
        raise key_error(str(exc), where) from None
    check = getattr(obj, "validate", None)
    if check is not None:
        try:
            check()
        except ValueError as exc:
            raise key_error(str(exc), where) from None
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
