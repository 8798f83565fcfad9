"""`biped-adrc sweep`: a robustness study -- many runs over ranges of scenario keys."""

from __future__ import annotations

import sys
import time

from biped_adrc.analysis.metrics import COLUMNS
from biped_adrc.core.errors import ConfigError
from biped_adrc.core.extras import optional_module
from biped_adrc.run.runner import physics_note
from biped_adrc.run.scenario import build
from biped_adrc.sweep import spec as sweep_spec
from biped_adrc.sweep.executors import EXECUTORS
from biped_adrc.sweep.summary import FRACTIONS, SPREAD, summarize

from .common import check_outputs, format_table, tqdm, write_json


def add_parser(sub) -> None:
    p = sub.add_parser("sweep", help="a robustness study: the runs of a sweep file over its axes, on a process "
                                     "pool, Dask or Ray",
                       description="Run a sweep file: its runs (as compare names them, e.g. gpi+adrc) on every "
                                   "sample of its axes -- any scenario key, over a grid, a list or a distribution "
                                   "-- and write one row per sample and run to DIR/results.parquet as samples "
                                   "finish. Each sample's seed comes from the sweep's seed and its index, so the "
                                   "results are the same on every executor and worker count.",
                       epilog="The sweep file (docs/robustness.md): base (a scenario file or shipped name; empty: the "
                              "built-in paper scenario), runs, samples, seed, [scenario] (keys for every sample), "
                              "[axes] (scenario key = {grid | list | uniform | normal | loguniform = [...]}). "
                              "DIR/sweep.toml keeps the sweep as run. A failing sample is a row with its status "
                              "(error, diverged, safe_stop) and message, never the end of the sweep. 'biped-adrc "
                              "report DIR' draws the study. JSON: the summary per run and per axis value (median, "
                              "quartiles, 95th percentile, fractions completed and fell).")
    p.add_argument("sweep", metavar="SWEEP.toml", help="the sweep file, or a shipped study's name: "
                                                       + ", ".join(sweep_spec.shipped()))
    p.add_argument("--out", required=True, metavar="DIR", help="the study's folder: results.parquet and sweep.toml")
    p.add_argument("--executor", choices=EXECUTORS, default="local",
                   help="local: a process pool on this machine (default); dask: dask.distributed (with --address a "
                        "running scheduler, else a LocalCluster); ray: ray.init (with --address a cluster)")
    p.add_argument("--address", metavar="ADDR", help="the scheduler or cluster to join, e.g. tcp://10.0.0.5:8786 "
                                                     "(dask) or 10.0.0.5:6379 (ray)")
    p.add_argument("--workers", type=int, metavar="N", help="worker processes (default: this machine's cores)")
    p.add_argument("--resume", action="store_true", help="continue the sweep in DIR: its finished samples are kept "
                                                         "and not run again")
    p.add_argument("--json", metavar="PATH", help="write the summary as JSON ('-' for stdout)")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.set_defaults(func=main)


def main(args) -> int:
    check_outputs({"--json": args.json}, {"--out": args.out})
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers {args.workers}: must be at least 1")
    spec = sweep_spec.load(args.sweep)
    bar = SweepProgress(spec, not args.quiet)
    try:
        results = optional_module("biped_adrc.sweep.drive", "sweep").run_sweep(spec, args.out, args.executor, args.workers, args.address, args.resume, progress=bar)
    finally:
        bar.close()
    summary = summarize(results.rows, [a.key for a in spec.axes])
    if not args.quiet:
        note = physics_note(build(spec.scenario_of(spec.sample(0)), *spec.runs[0])) or "no simulated robot"
        print(f"# {spec.source}: {spec.size} samples x {len(spec.runs)} runs, executor {args.executor}; "
              f"{results.path}; sample 0: {note}")
        rows = {run: {"status": "completed", **{k: s[k]["median"] for k in SPREAD if k in s},
                      **{f: s[f] for f in FRACTIONS}} for run, s in summary["runs"].items()}
        columns = [*[(f, f, ".2f") for f in FRACTIONS],
                   *[c for c in COLUMNS if c[0] in SPREAD and c[0] != "convergence_time_s"]]
        print("fractions of the samples, and medians over the samples that completed:")
        print(format_table(rows, columns))
    write_json(args.json, {"sweep": spec.as_dict(), "digest": spec.digest, "results": str(results.path),
                           "summary": summary})
    return 0


class SweepProgress:
    """A tqdm bar of samples with the failures so far and the ETA; silent off a terminal."""

    def __init__(self, spec, enabled: bool):
        self.bar = None
        if enabled and tqdm is not None and sys.stderr.isatty():
            self.bar = tqdm(total=spec.size, desc="sweep", unit="sample", file=sys.stderr, leave=True)
        self.start = time.perf_counter()

    def __call__(self, done: int, total: int, failed: int) -> None:
        if self.bar is not None:
            self.bar.n = done
            self.bar.set_postfix_str(f"{failed} runs failed", refresh=False)
            self.bar.refresh()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
