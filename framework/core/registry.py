"""Plugins by name, through entry points (as python-can finds its interfaces).

Built-in plugins are registered in pyproject.toml exactly as a third-party package would
register its own, one entry-point group per kind.
"""

from __future__ import annotations

from functools import lru_cache
from importlib.metadata import entry_points

from . import params
from .errors import ConfigError
from .extras import missing

KINDS = {
    "observer": "biped_adrc.observers",
    "controller": "biped_adrc.controllers",
    "reference": "biped_adrc.references",
    "transport": "biped_adrc.transports",
    "tuner": "biped_adrc.tuners",
}


@lru_cache(maxsize=None)
def _group(kind: str) -> dict:
    return {ep.name: ep for ep in entry_points(group=KINDS[kind])}


def names(kind: str) -> list[str]:
    return sorted(_group(kind))


def load(kind: str, name: str, where: str | None = None):
    """The plugin class registered as ``name`` for ``kind``, with its ``Params`` dataclass
    (core/params.py checks it); unknown names list the installed ones."""
    group = _group(kind)
    where = where or f"[{kind}] name"
    if name not in group:
        raise ConfigError(f"unknown {kind} '{name}'; installed: {', '.join(sorted(group)) or '(none)'}", where)
    try:
        plugin = group[name].load()
    except ModuleNotFoundError as exc:
        extra = missing(exc, f"the {kind} '{name}'")
        if extra is not None:
            raise extra from None
        raise ConfigError(f"{kind} plugin '{name}' ({group[name].value}) failed to load: {exc}") from None
    except Exception as exc:
        raise ConfigError(f"{kind} plugin '{name}' ({group[name].value}) failed to load: {exc}") from None
    params.of(plugin, where)
    return plugin


def entry(kind: str, name: str):
    return _group(kind).get(name)
