#!/usr/bin/env python3
"""Capture the golden numbers: run the cases of cases.toml through the command line and write
every number they produce to one JSON file per case.

Only the command line is used (``biped-adrc ... --json PATH`` and, for a sweep, its
``DIR/results.parquet``), never the package's modules, so that the capture works unchanged
whatever the package's internal layout is. Each case's file holds

    {"case": name, "pages": [...], "commands": [...], "seconds": wall time (not compared),
     "values": {path: value}}

with one entry per numeric leaf of the JSON outputs (and of every results row of a sweep,
keyed by sample and run), bools, nulls, and the ``status``/``verdict`` strings the tables
show. Floats are written by ``json`` as their repr, which reads back bit for bit; a
non-finite float (a results row can hold one) is written as ``{"$float": "nan" | "inf" |
"-inf"}``. Timings of this machine (``wall_s``, ``solve_time``, ...) are left out.

    python tests/golden/capture.py --out DIR [--only NAME ...] [--fast] [--biped-adrc PATH] [--list]

(`--out tests/data/golden` rewrites the stored values that tests/test_golden.py compares with.)

Exit status 0 when every selected case ran as expected, 1 otherwise (each failure is named).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:           # Python 3.10
    import tomli as tomllib

HERE = Path(__file__).resolve().parent
CASES = HERE / "cases.toml"
DEFAULT_OUT = HERE.parent / "data" / "golden"

# Keys never captured, at any depth: timings of this machine, paths and digests, messages.
DROP_KEYS = {"wall_s", "solve_time", "solve_time_s", "elapsed_s", "digest", "results", "error", "sweep"}
# String leaves kept (compared exactly): what the tables show as a word.
KEEP_STRINGS = {"status", "verdict"}
RUN_TIMEOUT = 3600.0                  # seconds a command may take


class CaseError(Exception):
    pass


# --- the cases ---------------------------------------------------------------------------------

def load_cases(path: Path = CASES) -> dict:
    with open(path, "rb") as f:
        cfg = tomllib.load(f)
    names = [c["name"] for c in cfg["case"]]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise SystemExit(f"{path}: duplicate case names {sorted(dup)}")
    return cfg


def select(cfg: dict, only: list[str] | None = None, fast: bool = False) -> list[dict]:
    cases = cfg["case"]
    if only:
        known = {c["name"] for c in cases}
        unknown = [n for n in only if n not in known]
        if unknown:
            raise SystemExit(f"unknown case(s) {unknown}; known: {sorted(known)}")
        cases = [c for c in cases if c["name"] in only]
    if fast:
        cases = [c for c in cases if c.get("fast")]
    return cases


def write_files(cfg: dict, folder: Path) -> None:
    fragments = cfg.get("fragments", {})
    for name, spec in cfg.get("files", {}).items():
        text = spec["text"].lstrip("\n")
        if spec.get("append"):
            text += fragments[spec["append"]].lstrip("\n")
        (folder / name).write_text(text)


def command_line(exe: str, argv: list[str]) -> str:
    return " ".join(shlex.quote(a) for a in [Path(exe).name, *argv])


# --- the values --------------------------------------------------------------------------------

def encode(v):
    """A leaf as stored: finite floats as themselves (json writes their repr), non-finite tagged."""
    if isinstance(v, float) and not math.isfinite(v):
        return {"$float": "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")}
    return v


def flatten(obj, prefix: str, out: dict, key: str | None = None) -> None:
    """Every kept leaf of ``obj`` into ``out`` under a '/'-joined path (list items as [i])."""
    if isinstance(obj, dict):
        for k, v in obj.items():
            if k in DROP_KEYS:
                continue
            flatten(v, f"{prefix}/{k}", out, k)
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            flatten(v, f"{prefix}[{i}]", out, key)
    elif obj is None or isinstance(obj, (bool, int, float)):
        out[prefix] = encode(obj)
    elif isinstance(obj, str):
        if key in KEEP_STRINGS:
            out[prefix] = obj
    else:
        raise CaseError(f"{prefix}: unexpected {type(obj).__name__} in the output")


def parquet_rows(path: Path) -> list[dict]:
    import pyarrow.parquet as pq  # a dependency of biped-adrc: there wherever it is installed
    return pq.read_table(path).to_pylist()


def flatten_rows(rows: list[dict], prefix: str, out: dict) -> None:
    """A sweep's results, one entry per (sample, run, column), whatever the rows' order."""
    seen = set()
    for row in rows:
        ident = (row.get("sample"), row.get("run"))
        if ident in seen:
            raise CaseError(f"{prefix}: two rows for sample {ident[0]}, run {ident[1]}")
        seen.add(ident)
        for col, v in row.items():
            if col in ("sample", "run"):
                continue
            flatten({col: v}, f"{prefix}/{ident[0]}/{ident[1]}", out)
    out[f"{prefix}/rows"] = len(rows)


# --- running -----------------------------------------------------------------------------------

def run_case(case: dict, cfg: dict, exe: str, keep: Path | None = None, log=print) -> dict:
    """Run one case's commands; its record (see the module docstring). Raises CaseError."""
    values: dict = {}
    commands = []
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix=f"golden-{case['name']}-") as tmp:
        tmp = Path(tmp)
        for run in case["run"]:
            label = run["label"]
            folder = tmp / label
            folder.mkdir()
            write_files(cfg, folder)
            json_path, out_dir = folder / "out.json", folder / "sweep"
            argv = [a.replace("{json}", str(json_path)).replace("{out}", str(out_dir)) for a in run["argv"]]
            shown = [a.replace("{json}", "OUT.json").replace("{out}", "DIR") for a in run["argv"]]
            commands.append(command_line(exe, shown))
            try:
                res = subprocess.run([exe, *argv], cwd=folder, capture_output=True, text=True, timeout=RUN_TIMEOUT)
            except subprocess.TimeoutExpired:
                raise CaseError(f"{label}: `{commands[-1]}` took more than {RUN_TIMEOUT:.0f} s") from None
            expected = run.get("exit", 0)
            if res.returncode != expected:
                raise CaseError(f"{label}: `{commands[-1]}` exited with {res.returncode} (expected {expected}): "
                                f"{res.stderr.strip()[-1500:]}")
            values[f"{label}/exit"] = res.returncode
            if expected == 0:
                if not json_path.exists():
                    raise CaseError(f"{label}: `{commands[-1]}` wrote no JSON")
                flatten(json.loads(json_path.read_text()), f"{label}/json", values)
                if "{out}" in " ".join(run["argv"]):
                    results = out_dir / "results.parquet"
                    if not results.exists():
                        raise CaseError(f"{label}: no {results.name} in the sweep's folder")
                    flatten_rows(parquet_rows(results), f"{label}/results", values)
            for prefix in run.get("drop", []):
                gone = f"{label}/{prefix}"
                for key in [k for k in values if k == gone or k.startswith(gone + "/")]:
                    del values[key]
            if keep is not None:
                shutil.copytree(folder, keep / case["name"] / label, dirs_exist_ok=True)
    return {"case": case["name"], "pages": case.get("pages", []), "commands": commands,
            "seconds": round(time.perf_counter() - start, 1), "values": values}


def registered_plugins(exe: str) -> set[str]:
    res = subprocess.run([exe, "plugins", "--json", "-"], capture_output=True, text=True, timeout=300)
    if res.returncode != 0:
        raise SystemExit(f"`{exe} plugins --json -` failed: {res.stderr.strip()}")
    return {name for kind in json.loads(res.stdout).values() for name in kind}


def missing_requirement(case: dict, exe: str, _cache: dict = {}) -> str | None:
    need = case.get("requires_plugin")
    if not need:
        return None
    if exe not in _cache:
        _cache[exe] = registered_plugins(exe)
    return None if need in _cache[exe] else f"needs the plugin {need!r}, which is not installed"


def write_record(record: dict, out: Path) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{record['case']}.json"
    path.write_text(json.dumps(record, indent=1, allow_nan=False) + "\n")
    return path


def find_executable(given: str | None) -> str:
    exe = given or shutil.which("biped-adrc")
    if not exe:
        raise SystemExit("no biped-adrc on PATH (give --biped-adrc PATH)")
    if not os.access(exe, os.X_OK):
        raise SystemExit(f"{exe}: not an executable")
    return str(Path(exe).absolute())


# --- comparing (used by tests/test_golden.py) --------------------------------------------------

def same(a, b, rtol: float = 1e-12, atol: float = 1e-300) -> bool:
    """Equal to the golden tolerance: numbers to rtol (atol for zeros), everything else exactly
    (None, bools, tagged non-finite floats, strings)."""
    if isinstance(a, bool) or isinstance(b, bool) or a is None or b is None:
        return type(a) is type(b) and a == b
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        if isinstance(a, int) and isinstance(b, int):
            return a == b
        return abs(a - b) <= max(rtol * max(abs(a), abs(b)), atol)
    return a == b


def differences(expected: dict, got: dict, rtol: float = 1e-12, atol: float = 1e-300) -> list[str]:
    """One line per key that differs, is missing or is new."""
    out = []
    for key in expected:
        if key not in got:
            out.append(f"{key}: missing (golden {expected[key]!r})")
        elif not same(expected[key], got[key], rtol, atol):
            e, g = expected[key], got[key]
            rel = ""
            if isinstance(e, (int, float)) and isinstance(g, (int, float)) and not isinstance(e, bool) \
                    and not isinstance(g, bool):
                rel = f", relative {abs(e - g) / max(abs(e), abs(g)):.3g}"
            out.append(f"{key}: golden {e!r}, got {g!r}{rel}")
    out += [f"{key}: new (got {got[key]!r})" for key in got if key not in expected]
    return out


# --- the command -------------------------------------------------------------------------------

def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, help=f"output folder (required but with --list; the stored goldens: {DEFAULT_OUT})")
    p.add_argument("--only", nargs="+", metavar="NAME", help="only these cases")
    p.add_argument("--fast", action="store_true", help="only the cases tagged fast")
    p.add_argument("--biped-adrc", dest="exe", metavar="PATH", help="the executable (default: the one on PATH)")
    p.add_argument("--cases", type=Path, default=CASES, help="the cases file (default: cases.toml beside this)")
    p.add_argument("--keep", type=Path, metavar="DIR", help="keep each run's folder (JSON, results) under DIR")
    p.add_argument("--list", action="store_true", help="list the selected cases and exit")
    args = p.parse_args(argv)
    cfg = load_cases(args.cases)
    cases = select(cfg, args.only, args.fast)
    if args.list:
        for c in cases:
            print(f"{c['name']:34s} {'fast' if c.get('fast') else 'full':4s} {c.get('seconds', 0):7.1f} s")
        return 0
    if args.out is None:
        p.error("--out DIR is required")
    exe = find_executable(args.exe)
    failed = []
    for case in cases:
        why = missing_requirement(case, exe)
        if why:
            print(f"{case['name']}: skipped, {why}", flush=True)
            failed.append(case["name"])
            continue
        try:
            record = run_case(case, cfg, exe, args.keep)
        except CaseError as exc:
            print(f"{case['name']}: FAILED: {exc}", flush=True)
            failed.append(case["name"])
            continue
        path = write_record(record, args.out)
        print(f"{case['name']}: {len(record['values'])} values in {record['seconds']:.1f} s -> {path}", flush=True)
    if failed:
        print(f"not captured: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
