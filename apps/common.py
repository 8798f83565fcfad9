"""Shared pieces of the command-line tools: scenario and transport arguments, progress, JSON output."""

from __future__ import annotations

import argparse
import importlib.resources as ir
import json
import math
import os
import sys
import time
from pathlib import Path

from biped_adrc import toml
from biped_adrc.errors import ConfigError, UserError
from biped_adrc.scenario import Scenario, parse_value

HIL_SCENARIO = "brat_hil.toml"


def hil_scenario() -> str:
    """The default scenario of hil, emulate and bench --transport: the Brat on a stand."""
    return str(ir.files("biped_adrc") / "scenarios" / HIL_SCENARIO)


def add_scenario_args(p: argparse.ArgumentParser, default: str = "the built-in paper scenario",
                      duration: str = "simulated time, s (overrides 'duration')") -> None:
    p.add_argument("scenario", nargs="?", help=f"scenario TOML file (default: {default})")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key, e.g. --set observer.bandwidth=60 (repeatable; TOML values)")
    p.add_argument("--duration", type=float, help=duration)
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
    table = toml.read(path, "gains file")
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


def add_realtime_arg(p) -> None:
    p.add_argument("--realtime", action="store_true",
                   help="run the loop (and the emulators it starts) under the SCHED_FIFO real-time policy, so "
                        "that other processes on the machine cannot delay a tick; the loop runs one priority "
                        "above its emulators (needs root or CAP_SYS_NICE)")


def transport_overrides(args) -> dict:
    """Scenario overrides from the transport flags of hil and bench --transport."""
    extra = {"transport.name": args.transport}
    for flag, key in (("port", "port"), ("baud", "baud"), ("interface", "interface"), ("channel", "channel"),
                      ("bitrate", "bitrate"), ("clock", "clock")):
        if getattr(args, flag, None) is not None:
            extra[f"transport.{key}"] = getattr(args, flag)
    if args.rate is not None:
        if not (args.rate > 0 and math.isfinite(args.rate)):
            raise ConfigError(f"--rate {args.rate}: must be a positive number of Hz")
        extra["transport.control_period"] = 1.0 / args.rate
    if args.emulate:
        if args.transport == "can":
            extra["transport.emulate"] = True
            extra.setdefault("transport.interface", "virtual")
        else:
            extra["transport.emulate"] = args.emulate
    elif getattr(args, "clock", None) == "lockstep":
        raise ConfigError("--clock lockstep needs --emulate: a real device runs on the wall clock")
    return extra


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


def serve(session, quiet: bool = False) -> int:
    """Keep a server started here (and so the page) alive until Ctrl-C; 0 at once otherwise."""
    if not session.owns_server:
        return 0
    if not quiet:
        print("serving the scene; press Ctrl-C to stop", file=sys.stderr)
    try:
        while session.process.poll() is None:
            time.sleep(0.5)
    except KeyboardInterrupt:
        return 0
    raise UserError("the meshcat server stopped")


# --- simulate --meshcat --------------------------------------------------------------------
def add_live_args(p) -> None:
    """The options of `simulate --meshcat`."""
    p.add_argument("--meshcat", action="store_true",
                   help="show the run live in meshcat (in real time), then keep it for playback; with a server "
                        "started here the run starts once a browser has opened the printed URL")
    p.add_argument("--zmq-url", help="with --meshcat: draw into a running meshcat server (tcp://...)")
    p.add_argument("--port", type=int, help="with --meshcat: port of the web page of the server started here")


def live_session(args, label: str):
    """The meshcat session of `simulate --meshcat` and the LiveView hook that draws into it;
    with a server started here, once a browser has opened its page."""
    from biped_adrc.visual import server
    from biped_adrc.visual.live import LiveView
    session = server.connect(args.zmq_url, args.port)
    quiet = getattr(args, "quiet", False)
    if not quiet:
        print(f"meshcat: {session.web_url}", flush=True)
    elif session.owns_server:          # the run waits for this page: say where it is
        print(f"meshcat: {session.web_url}", file=sys.stderr, flush=True)
    if session.owns_server:
        if not quiet:
            print("open it in a browser: the run starts when the page connects (Ctrl-C to stop)",
                  file=sys.stderr, flush=True)
        try:
            session.wait_for_browser()
        except BaseException:
            session.__exit__(*sys.exc_info())
            raise
    return session, (LiveView(session.viewer, label),)
