"""`biped-adrc report`: the paper's Figs. 2-5 and the comparison table for recorded runs, or
the figures of a robustness study (a sweep's folder)."""

from __future__ import annotations

from pathlib import Path

from biped_adrc.analysis import metrics
from biped_adrc.core.errors import ConfigError
from biped_adrc.core.extras import optional_module, require
from biped_adrc.report import runs as report

from .common import Progress, check_outputs, format_table, write_json


def add_parser(sub) -> None:
    p = sub.add_parser("report", help="figures (PNG, SVG) and report.md/report.html of recorded runs",
                       description="Read recorded runs (MCAP or NPZ, e.g. from 'simulate --log') and write the "
                                   "paper's figure set to DIR: the left knee's velocity estimate (Fig. 2), its "
                                   "tracking and the error norms (Fig. 3), every coordinate (Fig. 4) and "
                                   "stick-figure postures (Fig. 5), as PNG and SVG, with report.md (the table "
                                   "of 'compare', PNG links) and report.html (self-contained, SVG inline). Given a "
                                   "sweep's folder instead (biped-adrc sweep --out), the study's figures: every "
                                   "metric against each axis, a band per run, the fraction completed, and a heat "
                                   "map for a two-axis grid.")
    p.add_argument("runs", nargs="+", metavar="RUN", help="a recorded run (.mcap or .npz), or one sweep's folder")
    p.add_argument("--out", metavar="DIR", help="folder for the figures and the report (required for runs; a "
                                                "sweep's: default DIR/report)")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.add_argument("--json", metavar="PATH", help="write the table and the files written as JSON ('-' for stdout)")
    p.set_defaults(func=main)


def main(args) -> int:
    if len(args.runs) == 1 and Path(args.runs[0]).is_dir():
        return study(args)
    if not args.out:
        raise ConfigError("--out DIR is required for recorded runs (the report's folder)")
    require("matplotlib", "report's figures")
    check_outputs({"--json": args.json}, {"--out": args.out})
    logs, sources = report.open_runs(args.runs)
    results = report.summaries(logs)
    bar = Progress("report", not args.quiet)
    try:
        written = report.write_report(logs, args.out, sources, progress=bar, results=results)
    finally:
        bar.close()
    if not args.quiet:
        print(format_table(results, metrics.COLUMNS))
        print(f"wrote {len(written)} files to {args.out}: report.md, report.html and "
              f"{(len(written) - 2) // 2} figures (PNG and SVG)")
    write_json(args.json, {"runs": results, "sources": sources, "files": [str(p) for p in written]})
    return 0


def study(args) -> int:
    """A sweep's folder: the robustness figures."""
    results = optional_module("biped_adrc.sweep.results", "a sweep's report")
    write_study_report = optional_module("biped_adrc.sweep.report", "a sweep's report").write_study_report
    folder = Path(args.runs[0])
    out = args.out or str(folder / "report")
    check_outputs({"--json": args.json}, {"--out": out})
    rows, record = results.read(folder)
    if not rows:
        raise ConfigError("has no results yet (results.parquet is empty or missing)", str(folder))
    bar = Progress("report", not args.quiet)
    try:
        written = write_study_report(rows, record, out, progress=bar)
    finally:
        bar.close()
    if not args.quiet:
        print(f"wrote {len(written)} files to {out}: report.md, report.html and {(len(written) - 2) // 2} figures (PNG and SVG) "
              f"of {len(rows)} rows")
    write_json(args.json, {"study": str(folder), "files": [str(Path(out) / name) for name in written]})
    return 0
