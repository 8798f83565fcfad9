"""Plugin parameters: a frozen dataclass per plugin, filled from a TOML table.

An unknown key or a value of the wrong type is a ConfigError that names the table, the
key and what is allowed, as every error about a scenario reads: ``FILE: [table] key: what``.
A ``validate()`` that raises ``ValueError("key 'name' ...")`` is reported the same way, and
so is a parameter class that cannot be filled at all (not a dataclass, annotations that
cannot be read): never a traceback.
"""

from __future__ import annotations

import dataclasses
import math
import re
import types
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


def of(plugin, where: str | None = None) -> type:
    """The parameter dataclass a plugin class declares as ``Params``, checked as :func:`build`
    checks it; a plugin without one is a ConfigError naming it."""
    cls = getattr(plugin, "Params", None)
    if cls is None:
        raise ConfigError(f"plugin {_name(plugin)} declares no Params (the frozen dataclass of its parameters)", where)
    hints(cls, where)
    return cls


def hints(cls, where: str | None = None) -> dict:
    """The field annotations of the parameter dataclass ``cls``, resolved; a class that is not a
    dataclass, or annotations that name what cannot be found, are a ConfigError."""
    if not (isinstance(cls, type) and dataclasses.is_dataclass(cls)):
        raise ConfigError(f"{_name(cls)} is not a dataclass, so its parameters cannot be read", where)
    try:
        return typing.get_type_hints(cls)
    except (NameError, TypeError, AttributeError, SyntaxError) as exc:    # e.g. a name its module lacks
        raise ConfigError(f"the annotations of {_name(cls)} cannot be read ({exc})", where) from None


def _name(obj) -> str:
    return f"{getattr(obj, '__module__', '?')}.{getattr(obj, '__qualname__', repr(obj))}"


def _is_union(origin) -> bool:
    return origin is typing.Union or origin is types.UnionType


def _container(tp):
    """list for a list or tuple annotation (or value type), dict for a table's, else None."""
    origin = typing.get_origin(tp) or tp
    return list if origin in (list, tuple) else dict if origin is dict else None


def _kind(tp) -> str:
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin is typing.Literal:
        return " | ".join(map(repr, args))
    if _is_union(origin):
        return " | ".join(_kind(a) for a in args)
    if origin is not None:
        return str(tp).replace("typing.", "")
    return getattr(tp, "__name__", str(tp)).replace("typing.", "")


def _coerce(value: Any, tp, where: str, key: str):
    """``value`` as the annotation ``tp`` takes it (a TOML list as a tuple, an integer as a
    float), or a ConfigError at ``where key``."""
    at = f"{where} {key}"
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if _is_union(origin):
        if value is None and type(None) in args:
            return None
        errors = {}
        for a in args:
            if a is type(None):
                continue
            try:
                return _coerce(value, a, where, key)
            except ConfigError as exc:
                errors[a] = exc
        lists = [a for a in errors if _container(a) is _container(type(value)) is not None]
        if len(lists) == 1:                     # a list where one kind of list is allowed: what is wrong inside
            raise errors[lists[0]]
        raise ConfigError(f"{value!r} must be one of: {' | '.join(_kind(a) for a in args)}", at)
    if origin is typing.Literal:
        if value not in args:
            raise ConfigError(f"{value!r} is not allowed; allowed: {', '.join(map(repr, args))}", at)
        return value
    if origin in (tuple, list) or tp in (tuple, list):
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"must be a list, got {value!r}", at)
        if origin is list or len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(v, args[0], where, key) for v in value)
        if args and len(value) != len(args):
            raise ConfigError(f"needs a list of {len(args)} values ({', '.join(map(_kind, args))}), got {value!r}", at)
        return tuple(_coerce(v, a, where, key) for v, a in zip(value, args)) if args else tuple(value)
    if origin is dict or tp is dict:
        if not isinstance(value, dict):
            raise ConfigError(f"must be a table, got {value!r}", at)
        inner = args[1] if len(args) == 2 else Any
        return {k: _coerce(v, inner, where, f"{key}.{k}") for k, v in value.items()}
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"must be a number, got {value!r}", at)
        if math.isnan(value):
            raise ConfigError("is NaN", at)
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"must be an integer, got {value!r}", at)
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"must be true or false, got {value!r}", at)
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"must be a string, got {value!r}", at)
        return value
    return value


def _keys(cls) -> dict:
    """The fields a table may set (a field the class computes itself, ``init=False``, is not one)."""
    return {f.name: f for f in dataclasses.fields(cls) if f.init}


def _required(f) -> bool:
    return f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING


def build(cls, table: dict | None, where: str):
    """Instantiate the parameter dataclass ``cls`` from ``table`` (less its plugin's 'name',
    unless ``cls`` has a field of that name)."""
    types_ = hints(cls, where)
    fields = _keys(cls)
    table = {k: v for k, v in (table or {}).items() if k != "name" or k in fields}
    unknown = sorted(set(table) - set(fields))
    if unknown:
        raise ConfigError(f"unknown key; allowed: {', '.join(sorted(fields)) or '(none)'}", f"{where} {unknown[0]}")
    missing = [name for name, f in fields.items() if _required(f) and name not in table]
    if missing:
        raise ConfigError("needs a value (it has no default)", f"{where} {missing[0]}")
    values = {k: _coerce(v, types_[k], where, k) for k, v in table.items()}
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
    types_ = hints(cls)
    for f in _keys(cls).values():
        default = f.default if f.default is not dataclasses.MISSING else (
            f.default_factory() if f.default_factory is not dataclasses.MISSING else None)
        rows.append({"name": f.name, "type": _kind(types_[f.name]), "default": default,
                     "unit": f.metadata.get("unit", ""), "help": f.metadata.get("help", "")})
    return rows
