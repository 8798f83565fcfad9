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
