"""A scenario in layers: the built-in paper scenario, a file over it, then each ``--set``
over both. A later layer's key replaces an earlier one's; a table's selector (a plugin
table's ``name``, [contact]'s ``model``, run/schema.py) naming another plugin or model starts
the table afresh, since its other keys were the earlier one's.
"""

from __future__ import annotations

import copy

from ..core import toml
from ..core.errors import ConfigError
from . import schema


def _selector(key: str) -> str:
    table = schema.BY_KEY.get(key)
    return table.selector if table else ""


def merge(base: dict, over: dict) -> dict:
    """``over`` on a copy of ``base``, table by table."""
    out = copy.deepcopy(base)
    for key, value in over.items():
        sel = _selector(key)
        if sel and isinstance(value, dict) and value.get(sel, out.get(key, {}).get(sel)) != out.get(key, {}).get(sel):
            out[key] = copy.deepcopy(value)          # another plugin or model: its own defaults
        elif isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def set_key(config: dict, dotted: str, value) -> None:
    """Apply a command-line override such as ``observer.bandwidth=60``."""
    keys = dotted.split(".")
    node = config
    for k in keys[:-1]:
        node = node.setdefault(k, {})
        if not isinstance(node, dict):
            raise ConfigError(f"'{k}' is not a table", f"--set {dotted}")
    if len(keys) == 2 and _selector(keys[0]) == keys[1] and node.get(keys[1]) != value:
        node.clear()
    node[keys[-1]] = value


def parse_value(text: str, key: str = ""):
    """A command-line value in TOML syntax (numbers, true/false, [lists], {tables}, "strings");
    bare words are strings. What starts as a list, a table or a quoted string must parse."""
    try:
        return toml.value(text)
    except toml.DecodeError as exc:
        if text[:1] in "[{\"'":
            raise ConfigError(f"TOML syntax error in the value {text!r}: {exc}", f"--set {key}" if key else "--set") from None
        return text
