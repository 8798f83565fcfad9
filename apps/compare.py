"""`biped-adrc compare`: the paper's comparison (section 8) on one scenario."""

from __future__ import annotations

from biped_adrc.analysis.metrics import COLUMNS, WALK_COLUMNS
from biped_adrc.core import registry
from biped_adrc.core.errors import ConfigError
from biped_adrc.core.transport import SIMULATOR
from biped_adrc.report import runs as report
from biped_adrc.run import transports
from biped_adrc.run.comparison import RUNS, compare

from .common import Progress, add_scenario_args, check_outputs, format_table, load_scenario, write_json


def add_parser(sub) -> None:
    p = sub.add_parser("compare", help="run gpi+adrc, st+adrc, st+pid and hosm+adrc and compare",
                       description="The paper's comparison: the GPI observer (eq. 12) with ADRC (eq. 13) against "
                                   "the super-twisting differentiator with the same controller and with a PID, and "
                                   "Levant's high-order sliding-mode differentiator with ADRC, all on one scenario. "
                                   "Plugin parameters for the non-default runs come from [observers.NAME] and "
                                   "[controllers.NAME] tables of the scenario.",
                       epilog="Each observer is also replayed on the gpi+adrc run's measurements (the same inputs "
                              "for every observer: the paper's Fig. 2 view). JSON: scenario, runs (label -> metrics), "
                              "shared_trajectory_estimation (observer -> estimation bound on the shared run). The "
                              "exit status is 0 when every run was made, even if some diverged: their status says so.")
    add_scenario_args(p)
    p.add_argument("--plots", metavar="DIR", help="write the paper's figure set (Figs. 2-5, PNG and SVG), report.md and report.html to DIR")
    p.add_argument("--log", metavar="DIR", help="save each run to DIR as it runs, one file per run named after "
                                                "it (DIR/gpi+adrc.mcap, ...); see docs/logs.md")
    p.add_argument("--log-format", choices=["mcap", "npz"], default="mcap",
                   help="format of the --log files: mcap (Foxglove, mcap; default) or npz (numpy)")
    p.add_argument("--observer", action="append", default=[], metavar="NAME",
                   help="also run observer NAME with ADRC (repeatable; params from [observers.NAME], else its defaults)")
    p.set_defaults(func=main)


def main(args) -> int:
    check_outputs({"--json": args.json}, {"--plots": args.plots, "--log": args.log})
    scenario = load_scenario(args)
    transports.require(scenario, SIMULATOR, "compare")
    installed = registry.names("observer")
    for name in args.observer:
        if name not in installed:
            raise ConfigError(f"--observer {name!r}: unknown observer; installed: {', '.join(installed)}")
    base = scenario.compare_runs or RUNS
    runs = tuple(dict.fromkeys(base + tuple((name, base[0][1]) for name in args.observer)))
    log_path = (lambda label: f"{args.log}/{label}.{args.log_format}") if args.log else None
    result = compare(scenario, runs, progress=lambda label: Progress(label, not args.quiet), log_path=log_path)
    results = result.results
    if args.plots:
        sources = {label: log_path(label) for label in result.logs} if log_path else None
        bar = Progress("figures", not args.quiet)
        try:
            report.write_report(result.logs, args.plots, sources, progress=bar, results=results)
        finally:
            bar.close()
    if not args.quiet:
        print(f"# {scenario.source}; {result.note}")
        print(format_table(results, COLUMNS))
        if any(run.exp.actuation_mode == "joints" for run in result.runs.values()):
            print(format_table(results, WALK_COLUMNS))
        if all(label in results for label in ("gpi+adrc", "st+adrc", "st+pid")):
            g, s, sp = results["gpi+adrc"], results["st+adrc"], results["st+pid"]
            print(f"tracking bound st+pid / gpi+adrc = {sp['tracking_bound'] / g['tracking_bound']:.2f}; "
                  f"estimation bound st+adrc / gpi+adrc = {s['estimation_bound'] / g['estimation_bound']:.2f}")
        print(f"estimation bound of each observer replayed on the {'+'.join(runs[0])} run (same measurements and "
              "inputs): " + ", ".join(f"{k} {v:.4f}" for k, v in result.shared.items()))
    write_json(args.json, {"scenario": scenario.source, "runs": results, "shared_trajectory_estimation": result.shared})
    return 0
