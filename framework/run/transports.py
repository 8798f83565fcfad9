"""Transports by kind, as the commands choose them: the registry's simulators and devices,
whether a scenario's transport is of the kind a command runs, and a device's command-line
flags as keys of its ``[transport]`` table.

``simulate``, ``compare``, ``tune --check``, ``sweep`` and ``gait check`` run a simulator;
``hil`` and ``bench --transport`` a device (core/transport.py). A transport of the other
kind is one line naming both, never a run.
"""

from __future__ import annotations

import dataclasses
import typing

from ..core import registry
from ..core.errors import ConfigError, UserError
from ..core.transport import DEVICE, SIMULATOR

#: Where the other kind runs, for the message that refuses it.
COMMAND_OF = {SIMULATOR: "simulate", DEVICE: "hil"}


def names_of(kind: str) -> list[str]:
    """The installed transports of ``kind``, by name (one that fails to load is left out:
    naming it gives its own error, a missing extra's included)."""
    out = []
    for name in registry.names("transport"):
        try:
            if registry.load("transport", name).kind == kind:
                out.append(name)
        except UserError:
            continue
    return out


def check_kind(name: str, kind: str, command: str, where: str):
    """The transport class registered as ``name``, if it is of ``kind``; else a one-line
    ConfigError at ``where`` saying what ``command`` runs and where the other kind runs."""
    if registry.entry("transport", name) is None:
        raise ConfigError(f"unknown transport '{name}'; {command} runs a {kind}: {_listed(kind)}", where)
    cls = registry.load("transport", name, where)
    if cls.kind != kind:
        raise ConfigError(f"'{name}' is a {cls.kind}; {command} runs a {kind} ({_listed(kind)}); "
                          f"a {cls.kind} runs with 'biped-adrc {COMMAND_OF[cls.kind]}'", where)
    return cls


def _listed(kind: str) -> str:
    return ", ".join(names_of(kind)) or "none installed"


def require(scenario, kind: str, command: str) -> None:
    """``check_kind`` for the scenario's own transport, at its ``[transport] name``."""
    name, _, where = scenario.plugin_table("transport")
    check_kind(name, kind, command, f"{where} name")


def flag_overrides(name: str, command: str, flags) -> dict:
    """The given ``flags`` ((flag, key, value) triples; value None: not given) of the device
    ``name`` as scenario overrides ``transport.KEY``. A flag whose key the device's Params
    lacks is a one-line error; a bare flag (value True) sets a bool key to true and a key of
    named choices to the first one other than its default (an emulator's name, say)."""
    params = check_kind(name, DEVICE, command, "--transport").Params
    fields = {f.name: f for f in dataclasses.fields(params)}
    hints = typing.get_type_hints(params)
    out = {}
    for flag, key, value in flags:
        if value is None:
            continue
        if key not in fields:
            raise ConfigError(f"transport '{name}' has no key '{key}'; its keys: {', '.join(fields)}", flag)
        out[f"transport.{key}"] = _bare(flag, hints[key], fields[key].default) if value is True else value
    return out


def _bare(flag: str, hint, default):
    """The value a flag given without one stands for, by its key's type."""
    if hint is bool:
        return True
    choices = [c for c in typing.get_args(hint) if c != default] if typing.get_origin(hint) is typing.Literal else []
    if not choices:
        raise ConfigError("needs a value", flag)
    return choices[0]
