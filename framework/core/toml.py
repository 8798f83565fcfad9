"""Every TOML file the project reads goes through here: Python 3.11's tomllib, or tomli on
3.10, with one-line errors that name the file."""

from __future__ import annotations

import sys
from pathlib import Path

from .errors import ConfigError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

DecodeError = tomllib.TOMLDecodeError


def loads(text: str, where: str) -> dict:
    """The table of ``text``; a syntax error is a ConfigError at ``where``."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"TOML syntax error: {exc}", where) from None


def read(path, what: str = "file") -> dict:
    """The table of the TOML file ``path``; a missing or unreadable file or a syntax error is
    a ConfigError naming it (``what``: how to call the file, e.g. 'calibration file')."""
    where = str(path)
    try:
        text = Path(path).read_text()
    except FileNotFoundError:
        raise ConfigError(f"{what} not found", where) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{what} cannot be read ({exc})", where) from None
    return loads(text, where)


def value(text: str):
    """One value in TOML syntax (a number, true/false, a [list], a "string"); raises DecodeError."""
    return tomllib.loads(f"v = {text}")["v"]


def dumps(tables: dict[str, dict], header: str = "") -> str:
    """TOML text of ``{table: {key: value}}`` with numbers, strings, booleans and (nested) lists
    of them; floats round-trip exactly (17 significant digits), a list of lists one row a line.
    ``header``: comment lines put first."""
    out = [f"# {line}" for line in header.splitlines()]
    for name, table in tables.items():
        out += ["", f"[{name}]"] if out else [f"[{name}]"]
        out += [f"{key} = {_value(value)}" for key, value in table.items()]
    return "\n".join(out) + "\n"


def _value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return f"{value:.17g}" if value == value and abs(value) != float("inf") else ("nan" if value != value else
                                                                                      ("inf" if value > 0 else "-inf"))
    items = list(value)
    if items and all(isinstance(v, (list, tuple)) for v in items):
        return "[\n    " + ",\n    ".join(_value(v) for v in items) + ",\n]"
    return "[" + ", ".join(_value(v) for v in items) + "]"
