"""`biped-adrc hil`: the same loop against a hardware transport, on the transport's clock."""

from __future__ import annotations

from biped_adrc.analysis.metrics import COLUMNS
from biped_adrc.core.logs.runlog import ENDINGS
from biped_adrc.core.transport import DEVICE
from biped_adrc.run import transports
from biped_adrc.run.runner import run_scenario

from .common import (Progress, add_device_args, add_realtime_arg, add_scenario_args, add_transport_arg, check_outputs,
                     format_table, hil_scenario, load_scenario, print_events, run_exit, transport_overrides, write_json)


def add_parser(sub) -> None:
    p = sub.add_parser("hil", help="run a scenario on a device: a robot over its link, or its emulator",
                       description="Run the control loop against a robot over a device transport. Default "
                                   "scenario: the Lynxmotion Brat on a stand (framework/run/scenarios/brat_hil.toml). "
                                   "A real device runs paced to the wall clock at the scenario's control period. "
                                   "Without a robot, --emulate runs an emulated board or actuators coupled to the "
                                   "simulated robot, in lockstep by default (the emulator advances one control "
                                   "period per command: the same result on any machine) or, with --clock "
                                   "realtime, paced to the wall clock. A lost link makes a safe stop and keeps "
                                   "the log.",
                       epilog="The table adds CRC errors and timeouts, and on the realtime clock the achieved rate, "
                              "period jitter (p99) and missed deadlines. JSON: scenario, transport, run (metrics, "
                              "clock, counters, safe_stop; on the realtime clock also the pacer's figures and steal_ms, "
                              "the CPU time a virtual machine's host took from it during the run, from /proc/stat). "
                              "With an emulator the errors are against the true state, on a real robot against the "
                              "measured positions (run.against). Exit status 3: diverged, 4: safe stop. See "
                              "docs/hardware.md, docs/can.md, docs/backends.md.")
    add_scenario_args(p, default="the Brat on a stand", duration="length of the run, s (overrides 'duration')")
    add_transport_arg(p, "the device", required=True)
    add_device_args(p)
    p.add_argument("--rate", type=float, metavar="HZ", help="control rate (overrides transport.control_period)")
    p.add_argument("--emulate", nargs="?", const=True, metavar="NAME",
                   help="no robot: the device emulated on the simulated robot ([transport] emulate: true, or NAME for a "
                        "device with several emulators, e.g. simavr to run a board's real firmware; 'biped-adrc "
                        "plugins --describe DEVICE' lists them)")
    p.add_argument("--clock", choices=["lockstep", "realtime"],
                   help="with --emulate: 'lockstep' (default: one control period per command, deterministic) or "
                        "'realtime' (paced to the wall clock); a real device is always realtime")
    p.add_argument("--log", metavar="PATH", help="save the run to PATH as it runs (kept on a safe stop or a "
                                                 "crash): .mcap (Foxglove, mcap) or .npz (numpy); see docs/logs.md")
    add_realtime_arg(p)
    p.set_defaults(func=main)


def main(args) -> int:
    check_outputs({"--json": args.json, "--log": args.log})
    if args.scenario is None:
        args.scenario = hil_scenario()
    scenario = load_scenario(args, transport_overrides(args, "hil"))
    transports.require(scenario, DEVICE, "hil")
    run = run_scenario(scenario, progress=Progress(f"hil {args.transport}", not args.quiet), log_path=args.log,
                       realtime=args.realtime)
    result = run.result
    if not args.quiet:
        print(f"# {scenario.source}; transport {args.transport}, {result['rate_hz']:.0f} Hz, clock {result['clock']}; "
              f"errors against the {result['against']}")
        print(format_table({run.label: result}, COLUMNS))
        timing = (f"achieved {result['achieved_rate_hz']:.1f} Hz, period jitter p99 {result['period_jitter_p99_ms']:.3f} ms, "
                  f"missed deadlines {result['missed_deadlines']}, " if "achieved_rate_hz" in result else "")
        print(f"{timing}CRC errors {result['crc_errors']}, timeouts {result['timeouts']}")
        print_events([e for e in run.log.events if e["kind"] in ENDINGS])
    write_json(args.json, {"scenario": scenario.source, "transport": args.transport, "run": result})
    return run_exit(result["status"])
