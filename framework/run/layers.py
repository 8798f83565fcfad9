"""A scenario in layers: the built-in paper scenario, a file over it, then each ``--set``
over both. A later layer's key replaces an earlier one's; a table's selector (a plugin
table's ``name``, [contact]'s ``model``, run/schema.py) naming another plugin or model starts
the table afresh, since its other keys were the earlier one's.

A plugin's parameters have one place. The main observer's and controller's are in
[observer] and [controller]; [observers.NAME] and [controllers.NAME] hold those of the
others (the runs of ``compare``). So a layer that makes NAME the main one moves its
[observers.NAME] table into [observer], the layer's own [observer] keys over it; a layer
that writes [observers.NAME] of the main observer writes [observer], over the earlier
layers; and a file that gives one key in both places with two values is an error.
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


def stacked(base: dict, layer: dict, source: str) -> dict:
    """The file ``layer`` (read from ``source``) over ``base``, each plugin's parameters in one place."""
    return _moved_in(merge(base, _in_main_tables(layer, base, source)), layer_wins=False)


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
    _moved_in(config, layer_wins=keys[0] in {t.key for t in schema.OTHERS.values()})


def parse_value(text: str, key: str = ""):
    """A command-line value in TOML syntax (numbers, true/false, [lists], {tables}, "strings");
    bare words are strings. What starts as a list, a table or a quoted string must parse."""
    try:
        return toml.value(text)
    except toml.DecodeError as exc:
        if text[:1] in "[{\"'":
            raise ConfigError(f"TOML syntax error in the value {text!r}: {exc}", f"--set {key}" if key else "--set") from None
        return text


def _tables(kind: str) -> tuple[str, str]:
    """The keys of the main table of ``kind`` and of its others' tables: 'observer', 'observers'."""
    return schema.MAIN[kind].key, schema.OTHERS[kind].key


def _in_main_tables(layer: dict, base: dict, source: str) -> dict:
    """``layer`` with the keys it gives in [observers.NAME] for the main observer NAME (the
    one it names, else ``base``'s) in its [observer] instead; a key given in both with two
    values is an error."""
    out = dict(layer)
    for kind in schema.OTHERS:
        main_key, others_key = _tables(kind)
        main, others = out.get(main_key, {}), out.get(others_key)
        if not (isinstance(main, dict) and isinstance(others, dict)):
            continue
        name = main.get("name", base.get(main_key, {}).get("name"))
        own = others.get(name) if isinstance(name, str) else None
        if not isinstance(own, dict):
            continue
        for key, value in own.items():
            if key in main and main[key] != value:
                raise ConfigError(f"{value!r} here and {main[key]!r} in [{main_key}], both for the main {kind} "
                                  f"'{name}': give it once, in [{main_key}]", f"{source}: [{others_key}.{name}] {key}")
        out[main_key] = {**own, **main}
        out[others_key] = {n: t for n, t in others.items() if n != name}
    return out


def _moved_in(config: dict, layer_wins: bool) -> dict:
    """``config`` with each main plugin's [observers.NAME] table moved into [observer]:
    under its keys, or over them when that table is what the last layer wrote."""
    for kind in schema.OTHERS:
        main_key, others_key = _tables(kind)
        main, others = config.get(main_key), config.get(others_key)
        name = main.get("name") if isinstance(main, dict) else None
        if not (isinstance(name, str) and isinstance(others, dict) and isinstance(others.get(name), dict)):
            continue
        own = others.pop(name)
        config[main_key] = {**main, **own} if layer_wins else {**own, **main}
    return config
