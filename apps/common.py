"""Shared pieces of the command-line tools: scenario arguments, progress, JSON output."""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

from biped_adrc.errors import ConfigError
from biped_adrc.scenario import Scenario, parse_value


def add_scenario_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", nargs="?", help="scenario TOML file (default: the built-in paper scenario)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key, e.g. --set observer.bandwidth=60 (repeatable; TOML values)")
    p.add_argument("--duration", type=float, help="simulated time, s (overrides 'duration')")
    p.add_argument("--seed", type=int, help="random seed (overrides 'seed')")
    p.add_argument("--json", metavar="PATH", help="write the results as JSON to PATH ('-' for stdout)")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.add_argument("--gains", metavar="PATH", help="observer/controller gains from a TOML file (biped-adrc tune --gains-out)")


def load_scenario(args, extra: dict | None = None) -> Scenario:
    """The scenario with, in this order: the command's own choices (``extra``, e.g. the
    plugin a flag names), the --gains file, the user's --set, then --duration and --seed.
    Naming a plugin clears its table, so the choices come first and --set refines them."""
    overrides = dict(extra or {})
    if getattr(args, "gains", None):
        overrides.update(_gains_overrides(args.gains))
    for item in args.overrides:
        if "=" not in item:
            raise ConfigError(f"--set {item!r}: expected KEY=VALUE, e.g. observer.bandwidth=60")
        key, value = item.split("=", 1)
        overrides.pop(key.strip(), None)          # keep the user's key last
        overrides[key.strip()] = parse_value(value.strip())
    if args.duration is not None:
        if not (args.duration > 0 and math.isfinite(args.duration)):
            raise ConfigError(f"--duration {args.duration}: must be a positive number of seconds")
        overrides["duration"] = args.duration
    if args.seed is not None:
        overrides["seed"] = args.seed
    return Scenario.load(args.scenario, overrides)


def _gains_overrides(path: str) -> dict:
    """[observer] and [controller] tables of a gains file, as scenario overrides."""
    import tomllib
    try:
        table = tomllib.loads(Path(path).read_text())
    except FileNotFoundError:
        raise ConfigError("gains file not found", path) from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"not a TOML gains file ({exc})", path) from None
    bad = sorted(set(table) - {"observer", "controller"})
    if bad:
        raise ConfigError(f"unknown table '{bad[0]}'; a gains file has [observer] and [controller]", path)
    out = {}
    for kind, keys in table.items():
        if not isinstance(keys, dict):
            raise ConfigError(f"'{kind}' must be a table", path)
        for key, value in keys.items():
            out[f"{kind}.{key}"] = value
    return out


class Progress:
    """A one-line progress bar on a terminal; silent when piped or --quiet."""

    def __init__(self, label: str, enabled: bool):
        self.label = label
        self.enabled = enabled and sys.stderr.isatty()

    def __call__(self, fraction: float) -> None:
        if self.enabled:
            width = 30
            done = int(width * fraction)
            sys.stderr.write(f"\r{self.label:<12} [{'#' * done}{'.' * (width - done)}] {100 * fraction:5.1f}%")
            if fraction >= 1.0:
                sys.stderr.write("\n")
            sys.stderr.flush()


def write_json(path: str | None, payload: dict) -> None:
    if not path:
        return
    text = json.dumps(_finite(payload), indent=2, default=_default, allow_nan=False)
    if path == "-":
        print(text)
        return
    try:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        Path(path).write_text(text + "\n")
    except OSError as exc:
        raise ConfigError(f"cannot write JSON ({exc.strerror})", path) from None


def _finite(o):
    """Strict JSON: non-finite numbers (a diverged run's bounds) become null."""
    if isinstance(o, float):
        return o if math.isfinite(o) else None
    if isinstance(o, dict):
        return {k: _finite(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_finite(v) for v in o]
    return o


def _default(o):
    import numpy as np
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    return str(o)


def load_average() -> list[float] | None:
    """The machine's 1-, 5- and 15-minute load averages, recorded with a timing measurement."""
    return list(os.getloadavg()) if hasattr(os, "getloadavg") else None


def format_table(rows: dict[str, dict], columns: list[tuple[str, str, str]]) -> str:
    """rows: name -> metrics; columns: (key, header, format)."""
    head = f"{'run':<11}" + "".join(f"{h:>{max(len(h), 10) + 2}}" for _, h, _ in columns)
    lines = [head, "-" * len(head)]
    for name, r in rows.items():
        cells = "".join(f"{'--' if r[k] is None else format(r[k], f):>{max(len(h), 10) + 2}}" for k, h, f in columns)
        note = "" if r.get("status", "completed") == "completed" else f"  {r['status']} at t={r['ended_at_s']:.3f} s"
        lines.append(f"{name:<11}{cells}{note}")
    return "\n".join(lines)
