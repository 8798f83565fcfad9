"""`biped-adrc simulate`: one run of a scenario."""

from __future__ import annotations

import sys

from biped_adrc import loop, metrics
from biped_adrc.metrics import COLUMNS
from biped_adrc.scenario import build

from . import view
from .common import Progress, add_scenario_args, format_table, load_scenario, write_json


def add_parser(sub) -> None:
    p = sub.add_parser("simulate", help="run one scenario and print its metrics",
                       description="Run one scenario (default: the paper's simulation) and print the run's metrics.")
    add_scenario_args(p)
    p.add_argument("--observer", help="observer plugin (see 'biped-adrc plugins')")
    p.add_argument("--controller", help="controller plugin")
    p.add_argument("--plots", metavar="DIR", help="write the run's figures (Figs. 2-5, PNG and SVG), report.md and report.html to DIR")
    p.add_argument("--log", metavar="PATH", help="save the run to PATH as it runs: .mcap (Foxglove, mcap) or "
                                                 ".npz (numpy); see docs/logs.md")
    view.add_live_args(p)
    p.set_defaults(func=main)


def run_one(scenario, observer=None, controller=None, progress=None, log_path=None):
    exp = build(scenario, observer=observer, controller=controller)
    log = loop.run(exp, progress=progress, log_path=log_path)
    return exp, log


def actuation_note(exp) -> str:
    if exp.actuation_mode == "paper" and len(exp.plant_robot.base_index):
        return ("actuation 'paper': all coordinates are driven, the base (x0, y0, alpha) by a virtual "
                "actuation, as the paper's g(x_a) in R^{n x n} assumes")
    return f"actuation '{exp.actuation_mode}': driven coordinates {[exp.plant_robot.names[i] for i in exp.context.actuated]}"


def main(args) -> int:
    extra = {}
    if args.observer:
        extra["observer.name"] = args.observer
    if args.controller:
        extra["controller.name"] = args.controller
    scenario = load_scenario(args, extra)
    label = f"{scenario.config['observer']['name']}+{scenario.config['controller']['name']}"
    session = None
    if args.meshcat:
        exp, log, session = view.run_live(args, scenario, progress=Progress(label, not args.quiet), log_path=args.log)
    else:
        exp, log = run_one(scenario, progress=Progress(label, not args.quiet), log_path=args.log)
    result = metrics.summarize(log)
    if args.plots:
        from biped_adrc import report
        report.write_report({label: log}, args.plots)
    if not args.quiet:
        print(f"# {scenario.source}; {actuation_note(exp)}")
        print(format_table({label: result}, COLUMNS))
        for ev in log.events:
            print(f"event at t={ev['t']:.3f}s: {ev['kind']} {ev['detail']}", file=sys.stderr)
    write_json(args.json, {"scenario": scenario.source, "actuation": exp.actuation_mode, "run": result,
                           "events": log.events, "plugins": exp.names})
    if session is not None:
        with session:
            return view.serve(session, args.quiet)
    return 0
