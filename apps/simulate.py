"""`biped-adrc simulate`: one run of a scenario."""

from __future__ import annotations

import sys

from biped_adrc.analysis import metrics
from biped_adrc.core.transport import SIMULATOR
from biped_adrc.report import runs as report
from biped_adrc.run import transports
from biped_adrc.run.runner import run_label, run_note, run_scenario

from .common import (Progress, add_live_args, add_scenario_args, check_outputs, format_table, live_session,
                     load_scenario, print_events, run_exit, serve, visual, write_json)


def add_parser(sub) -> None:
    p = sub.add_parser("simulate", help="run one scenario and print its metrics",
                       description="Run one scenario (default: the paper's simulation) on a simulator (its "
                                   "[transport], a transport of kind 'simulator') and print the run's metrics. "
                                   "--observer/--controller choose other plugins with the scenario's "
                                   "[observers.NAME]/[controllers.NAME] tables, as compare runs them. For a device "
                                   "(a robot over its link, or its emulator) use 'biped-adrc hil'.",
                       epilog="The metrics: estimation and tracking ultimate bounds (the last second), convergence "
                              "time, RMS tracking, peak |u|, time saturated, total variation of u, stance slip "
                              "(docs/reproduction.md). JSON: "
                              "scenario, actuation, run (the metrics, its status and what the errors are against), "
                              "events, plugins. A run that diverges exits with 3, one ended by a safe stop with 4.")
    add_scenario_args(p)
    p.add_argument("--observer", help="observer plugin (see 'biped-adrc plugins')")
    p.add_argument("--controller", help="controller plugin")
    p.add_argument("--plots", metavar="DIR", help="write the run's figures (Figs. 2-5, PNG and SVG), report.md and report.html to DIR")
    p.add_argument("--log", metavar="PATH", help="save the run to PATH as it runs: .mcap (Foxglove, mcap) or "
                                                 ".npz (numpy); see docs/logs.md")
    add_live_args(p)
    p.set_defaults(func=main)


def main(args) -> int:
    check_outputs({"--json": args.json, "--log": args.log}, {"--plots": args.plots})
    extra = {"transport.clock": "realtime"} if args.meshcat else {}
    scenario = load_scenario(args, extra)
    transports.require(scenario, SIMULATOR, "simulate")
    observer = args.observer or scenario.config["observer"]["name"]
    controller = args.controller or scenario.config["controller"]["name"]
    label = run_label(observer, controller)
    progress = Progress(label, not args.quiet)
    session = None
    if args.meshcat:
        session, hooks = live_session(args, label)
    else:
        hooks = ()
    try:
        run = run_scenario(scenario, args.observer, args.controller, progress=progress, log_path=args.log, hooks=hooks)
        if session is not None:
            visual("live", "simulate --meshcat").review(session, run, hooks[0])
    except BaseException:
        if session is not None:
            session.__exit__(*sys.exc_info())     # stops our server; a silent server becomes a UserError
        raise
    exp, log, result = run.exp, run.log, run.metrics
    if args.plots:
        bar = Progress("figures", not args.quiet)
        try:
            report.write_report({label: log}, args.plots, {label: args.log} if args.log else None, progress=bar,
                                results={label: result})
        finally:
            bar.close()
    if not args.quiet:
        print(f"# {scenario.source}; {run_note(exp)}")
        print(format_table({label: result}, metrics.COLUMNS))
        if exp.actuation_mode == "joints":
            print(format_table({label: result}, metrics.WALK_COLUMNS))
        print_events(log.events)
    # A paced run (--meshcat) also says how it kept time: the pacer's rate, jitter and missed deadlines.
    paced = {k: v for k, v in run.result.items() if k not in result} if "achieved_rate_hz" in run.result else {}
    write_json(args.json, {"scenario": scenario.source, "actuation": exp.actuation_mode, "run": result,
                           "events": log.events, "plugins": exp.names, **({"pacing": paced} if paced else {})})
    if session is not None:
        with session:
            serve(session, args.quiet)
    return run_exit(result["status"])
