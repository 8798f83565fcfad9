"""`biped-adrc report`: the paper's Figs. 2-5 and the comparison table for recorded runs."""

from __future__ import annotations

from biped_adrc import metrics

from .common import Progress, check_outputs, format_table, write_json


def add_parser(sub) -> None:
    p = sub.add_parser("report", help="figures (PNG, SVG) and report.md/report.html of recorded runs",
                       description="Read recorded runs (MCAP or NPZ, e.g. from 'simulate --log') and write the "
                                   "paper's figure set to DIR: the left knee's velocity estimate (Fig. 2), its "
                                   "tracking and the error norms (Fig. 3), every coordinate (Fig. 4) and "
                                   "stick-figure postures (Fig. 5), as PNG and SVG, with report.md (the table "
                                   "of 'compare', PNG links) and report.html (self-contained, SVG inline).")
    p.add_argument("runs", nargs="+", metavar="RUN", help="a recorded run (.mcap or .npz)")
    p.add_argument("--out", required=True, metavar="DIR", help="folder for the figures and the report")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.add_argument("--json", metavar="PATH", help="write the table and the files written as JSON ('-' for stdout)")
    p.set_defaults(func=main)


def main(args) -> int:
    from biped_adrc import report     # matplotlib: only when a report is drawn
    check_outputs({"--json": args.json}, {"--out": args.out})
    logs, sources = report.open_runs(args.runs)
    bar = Progress("report", not args.quiet)
    try:
        written = report.write_report(logs, args.out, sources, progress=bar)
    finally:
        bar.close()
    results = {label: metrics.summarize(log) for label, log in logs.items()}
    if not args.quiet:
        print(format_table(results, metrics.COLUMNS))
        print(f"wrote {len(written)} files to {args.out}: report.md, report.html and "
              f"{len(written) - 2} figures (PNG and SVG)")
    write_json(args.json, {"runs": results, "sources": sources, "files": [str(p) for p in written]})
    return 0
