"""Shared pieces of the command-line tools: scenario and transport arguments, progress, JSON output."""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

from biped_adrc.analysis.metrics import cell
from biped_adrc.core import toml
from biped_adrc.core.errors import ConfigError, UserError
from biped_adrc.core.extras import optional_module, require
from biped_adrc.core.logs.formats import format_for_writing
from biped_adrc.run.layers import parse_value
from biped_adrc.run.scenario import Scenario
from biped_adrc.run.transports import flag_overrides

try:
    from tqdm import tqdm
except ModuleNotFoundError:              # the [sweep] extra: without it, long work draws no bar
    tqdm = None
else:
    # No tqdm monitor thread: a process with a thread of its own cannot fork safely, and a
    # sweep's local pool forks its workers (biped_adrc.sweep.executors).
    tqdm.monitor_interval = 0

HIL_SCENARIO = "brat-hil"
#: The exit status of a run by how it ended (apps/cli.py's EXIT_STATUSES).
RUN_EXIT = {"completed": 0, "diverged": 3, "safe_stop": 4, "fell": 5}


def hil_scenario() -> str:
    """The default scenario of hil, emulate and bench --transport: the Brat on a stand (a
    shipped scenario's name)."""
    return HIL_SCENARIO


def add_scenario_args(p: argparse.ArgumentParser, default: str = "the built-in paper scenario",
                      duration: str = "simulated time, s (overrides 'duration')") -> None:
    p.add_argument("scenario", nargs="?", help=f"scenario TOML file, or a shipped scenario's name (default: {default})")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key, e.g. --set observer.bandwidth=60 or --set actuation.mode='\"joints\"' "
                        "(repeatable; TOML values, a bare word is a string; setting a plugin's name, e.g. "
                        "observer.name=st, starts its table from [observers.st] or its defaults: give its other "
                        "keys after it)")
    p.add_argument("--duration", type=float, metavar="S", help=duration)
    p.add_argument("--seed", type=int, metavar="N", help="random seed, an integer >= 0 (overrides 'seed')")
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
    set_overrides(overrides, args.overrides)
    if args.duration is not None:
        if not (args.duration > 0 and math.isfinite(args.duration)):
            raise ConfigError(f"--duration {args.duration}: must be a positive number of seconds")
        overrides["duration"] = args.duration
    if args.seed is not None:
        if args.seed < 0:
            raise ConfigError(f"--seed {args.seed}: must be a non-negative integer")
        overrides["seed"] = args.seed
    return Scenario.load(args.scenario, overrides)


def set_overrides(overrides: dict, items: list[str]) -> dict:
    """``overrides`` with the --set KEY=VALUE ``items`` applied, each the last of its key."""
    for item in items:
        if "=" not in item:
            raise ConfigError(f"--set {item!r}: expected KEY=VALUE, e.g. observer.bandwidth=60")
        key, value = item.split("=", 1)
        overrides.pop(key.strip(), None)          # keep the user's key last
        overrides[key.strip()] = parse_value(value.strip(), key.strip())
    return overrides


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


#: The transport flags of hil and bench --transport, each the [transport] key of its name.
TRANSPORT_FLAGS = ("port", "baud", "interface", "channel", "bitrate", "sample", "emulate")


#: Flags of a device's [transport] keys: metavar, type, what the key is.
DEVICE_KEYS = {
    "port": ("PORT", str, "the device's serial port, e.g. /dev/ttyACM0"),
    "baud": ("B", int, "the serial line's rate, bit/s"),
    "interface": ("NAME", str, "the python-can interface, e.g. socketcan, pcan, virtual"),
    "channel": ("NAME", str, "the bus, e.g. can0"),
    "bitrate": ("BITS", int, "the bus's bit rate, bit/s"),
    "sample": ("HOW", str, "how a read samples the robot, e.g. poll or reply"),
}


def add_transport_arg(p, help: str, required: bool = False) -> None:
    p.add_argument("--transport", metavar="NAME", required=required,
                   help=f"{help}: a transport of kind 'device', by name (an unknown one's error lists the installed "
                        "ones, as 'biped-adrc plugins' does)")


def add_device_args(p, keys=("port", "baud", "interface", "channel", "bitrate")) -> None:
    """Flags that set the chosen device's [transport] key of their name (an error for a
    device without that key)."""
    for key in keys:
        metavar, kind, what = DEVICE_KEYS[key]
        p.add_argument(f"--{key}", metavar=metavar, type=kind, help=f"[transport] {key}: {what}")


def transport_overrides(args, command: str, more=()) -> dict:
    """Scenario overrides from the transport flags of hil and bench --transport (``more``:
    further (flag, key, value) triples), for the device ``args.transport``."""
    flags = [(f"--{key}", key, getattr(args, key, None)) for key in TRANSPORT_FLAGS]
    extra = {"transport.name": args.transport, **flag_overrides(args.transport, command, [*flags, *more])}
    if getattr(args, "clock", None) is not None:
        extra["transport.clock"] = args.clock
    if args.rate is not None:
        if not (args.rate > 0 and math.isfinite(args.rate)):
            raise ConfigError(f"--rate {args.rate}: must be a positive number of Hz")
        extra["transport.control_period"] = 1.0 / args.rate
    if not args.emulate and getattr(args, "clock", None) == "lockstep":
        raise ConfigError("--clock lockstep needs --emulate: a real device runs on the wall clock")
    return extra


class Progress:
    """A progress bar on stderr (tqdm), for a terminal only and not under --quiet: called with
    the fraction done; ``close()`` leaves it at the fraction reached (a run that stopped at
    3 % shows 3 %) on a line of its own."""

    def __init__(self, label: str, enabled: bool):
        self.bar = None
        if enabled and tqdm is not None and sys.stderr.isatty():
            self.bar = tqdm(total=100, desc=f"{label:<12}", file=sys.stderr, leave=True,
                            bar_format="{desc} {bar} {percentage:5.1f}% [{elapsed}<{remaining}]")

    def __call__(self, fraction: float) -> None:
        if self.bar is not None:
            self.bar.n = max(0.0, min(100.0, 100.0 * fraction))
            self.bar.refresh()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def check_outputs(files: dict | None = None, folders: dict | None = None) -> None:
    """Before any work: every output file (option -> path) and folder can be written where it
    is asked for. A path that is a folder where a file is wanted (or the reverse), under a
    file, or where nothing may be written, is a one-line error naming the option; so is a run
    log (``--log``) whose extension is not a log format, and an output whose extra is not
    installed (an MCAP log's, the figures' of --plots). Nothing is made here: each output
    makes its missing folders when it is written, the same way for every option."""
    for option, path in (files or {}).items():
        if not path or path == "-":
            continue
        p = Path(path)
        if option == "--log" and format_for_writing(p) == "mcap":
            require("mcap", f"an MCAP log ({option})")
        if p.is_dir() or str(path).endswith(("/", os.sep)):
            raise ConfigError(f"{option} {path}: is a folder; give a file name")
        _writable(p.parent if not p.exists() else p, option, path)
    for option, path in (folders or {}).items():
        if not path:
            continue
        if option == "--plots":
            require("matplotlib", f"figures ({option})")
        p = Path(path)
        if p.exists() and not p.is_dir():
            raise ConfigError(f"{option} {path}: is a file; give a folder")
        _writable(p, option, path)


def _writable(target: Path, option: str, path) -> None:
    """``target`` (or, when it does not exist yet, the nearest folder above it that does) can
    be written into."""
    existing = target
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir() and existing != target:
        raise ConfigError(f"{option} {path}: {existing} is a file, not a folder")
    if not os.access(existing, os.W_OK):
        raise ConfigError(f"{option} {path}: cannot be written ({existing}: permission denied)")


def make_parent(path) -> None:
    """The folders above the output file ``path``, made as every output makes them."""
    try:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"its folder cannot be made ({exc.strerror})", str(path)) from None


def write_json(path: str | None, payload: dict) -> None:
    if not path:
        return
    text = json.dumps(_finite(payload), indent=2, default=_default, allow_nan=False)
    if path == "-":
        print(text)
        return
    make_parent(path)
    try:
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


def run_exit(status: str) -> int:
    """The command's exit status for a run that ended with ``status``."""
    return RUN_EXIT.get(status, 1)


def print_events(events: list[dict]) -> None:
    """A run's events on stderr, one a line: 'at t=0.400 s: diverged: ...'."""
    for ev in events:
        print(f"at t={ev['t']:.3f} s: {ev['kind']}: {ev['detail']}", file=sys.stderr)


def format_table(rows: dict[str, dict], columns: list[tuple[str, str, str]]) -> str:
    """rows: name -> metrics; columns: (key, header, format). The first column is as wide as
    the longest name; a run that did not complete says how it ended; a missing value is —."""
    width = max([11, *(len(name) + 1 for name in rows)])
    head = f"{'run':<{width}}" + "".join(f"{h:>{max(len(h), 10) + 2}}" for _, h, _ in columns)
    lines = [head, "-" * len(head)]
    for name, r in rows.items():
        cells = "".join(f"{cell(r.get(k), f):>{max(len(h), 10) + 2}}" for k, h, f in columns)
        note = "" if r.get("status", "completed") == "completed" else f"  {r['status']} at t={r['ended_at_s']:.3f} s"
        lines.append(f"{name:<{width}}{cells}{note}")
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
    server = visual("server", "simulate --meshcat")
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
    return session, (visual("live", "simulate --meshcat").LiveView(session.viewer, label),)


def visual(module: str, what: str):
    """biped_adrc.visual.``module`` (meshcat's, the [view] extra), for the command ``what``."""
    return optional_module(f"biped_adrc.visual.{module}", what)
