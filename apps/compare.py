"""`biped-adrc compare`: the paper's comparison (section 8) on one scenario."""

from __future__ import annotations

from biped_adrc import metrics, registry, replay
from biped_adrc.errors import ConfigError
from biped_adrc.scenario import build

from .common import Progress, add_scenario_args, format_table, load_scenario, write_json
from .simulate import COLUMNS, actuation_note, run_one

RUNS = (("gpi", "adrc"), ("st", "adrc"), ("st", "pid"), ("hosm", "adrc"))


def add_parser(sub) -> None:
    p = sub.add_parser("compare", help="run gpi+adrc, st+adrc, st+pid and hosm+adrc and compare",
                       description="The paper's comparison: the GPI observer (eq. 12) with ADRC (eq. 13) against "
                                   "the super-twisting differentiator with the same controller and with a PID, and "
                                   "Levant's high-order sliding-mode differentiator with ADRC, all on one scenario. "
                                   "Plugin parameters for the non-default runs come from [observers.NAME] and "
                                   "[controllers.NAME] tables of the scenario.")
    add_scenario_args(p)
    p.add_argument("--plots", metavar="DIR", help="write the paper's figure set (Figs. 2-5, PNG and SVG), report.md and report.html to DIR")
    p.add_argument("--log", metavar="DIR", help="save each run to DIR as it runs, one file per run named after "
                                                "it (DIR/gpi+adrc.mcap, ...); see docs/logs.md")
    p.add_argument("--log-format", choices=["mcap", "npz"], default="mcap",
                   help="format of the --log files: mcap (Foxglove, mcap; default) or npz (numpy)")
    p.add_argument("--observer", action="append", default=[], metavar="NAME",
                   help="also run observer NAME with ADRC (repeatable; params from [observers.NAME], else its defaults)")
    p.set_defaults(func=main)


def shared_trajectory(scenario, log, runs=RUNS) -> dict:
    """Each observer of the comparison replayed on one closed-loop run (the paper's Fig. 2 view)."""
    out = {}
    for obs in dict.fromkeys(o for o, _ in runs):
        exp = build(scenario, observer=obs)
        q_hat, v_hat = replay.replay(exp.observer, log, exp.context.input_gain)
        out[obs] = replay.estimation_bound(log, q_hat, v_hat)
    return out


def main(args) -> int:
    scenario = load_scenario(args)
    logs, results, note = {}, {}, ""
    installed = registry.names("observer")
    for name in args.observer:
        if name not in installed:
            raise ConfigError(f"--observer {name!r}: unknown observer; installed: {', '.join(installed)}")
    runs = tuple(dict.fromkeys(RUNS + tuple((name, "adrc") for name in args.observer)))
    for obs, ctl in runs:
        label = f"{obs}+{ctl}"
        log_path = f"{args.log}/{label}.{args.log_format}" if args.log else None
        exp, log = run_one(scenario, observer=obs, controller=ctl, progress=Progress(label, not args.quiet),
                           log_path=log_path)
        note = actuation_note(exp)
        logs[label], results[label] = log, metrics.summarize(log)
    shared = shared_trajectory(scenario, logs["gpi+adrc"], runs)
    if args.plots:
        from biped_adrc import report
        report.write_report(logs, args.plots)
    if not args.quiet:
        print(f"# {scenario.source}; {note}")
        print(format_table(results, COLUMNS))
        g, s, sp = results["gpi+adrc"], results["st+adrc"], results["st+pid"]
        print(f"tracking bound st+pid / gpi+adrc = {sp['tracking_bound'] / g['tracking_bound']:.2f}; "
              f"estimation bound st+adrc / gpi+adrc = {s['estimation_bound'] / g['estimation_bound']:.2f}")
        print("estimation bound of each observer replayed on the gpi+adrc run (same measurements and inputs): "
              + ", ".join(f"{k} {v:.4f}" for k, v in shared.items()))
    write_json(args.json, {"scenario": scenario.source, "runs": results, "shared_trajectory_estimation": shared})
    return 0
