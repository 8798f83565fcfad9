"""`biped-adrc hil`: the same loop against a hardware transport, paced to the wall clock."""

from __future__ import annotations

import importlib.resources as ir
import sys

from biped_adrc import loop, metrics
from biped_adrc.realtime import EMULATOR_PRIORITY, LOOP_PRIORITY, Pacer, realtime_priority, steal_ms_since, steal_seconds
from biped_adrc.scenario import build

from .common import Progress, add_scenario_args, format_table, load_scenario, write_json
from .simulate import COLUMNS

HIL_SCENARIO = "brat_hil.toml"


def hil_scenario() -> str:
    """The default scenario of hil, emulate and bench --transport: the Brat on a stand."""
    return str(ir.files("biped_adrc") / "scenarios" / HIL_SCENARIO)


def add_parser(sub) -> None:
    p = sub.add_parser("hil", help="run a scenario on a hardware transport (serial Arduino, CAN), paced in real time",
                       description="Run the control loop against a robot over a hardware transport, at the "
                                   "scenario's control period on the monotonic clock. Default scenario: the "
                                   "Lynxmotion Brat on a stand (framework/scenarios/brat_hil.toml). Without a "
                                   "robot, --emulate runs an emulated board or actuators coupled to the "
                                   "simulated robot. A lost link makes a safe stop and keeps the log.")
    add_scenario_args(p)
    p.add_argument("--transport", choices=["serial", "can"], required=True, help="the backend")
    p.add_argument("--port", help="serial device, e.g. /dev/ttyACM0 (serial)")
    p.add_argument("--baud", type=int, choices=[115200, 1000000], help="serial baud rate (serial)")
    p.add_argument("--interface", help="python-can interface, e.g. socketcan, pcan, virtual (can)")
    p.add_argument("--channel", help="CAN channel, e.g. can0 (can)")
    p.add_argument("--bitrate", type=int, help="CAN bitrate, bit/s (can)")
    p.add_argument("--rate", type=float, metavar="HZ", help="control rate (overrides transport.control_period)")
    p.add_argument("--emulate", nargs="?", const="default", choices=["default", "python", "simavr"],
                   help="no robot: serial -> an emulated board ('python', the default, or 'simavr' running the "
                        "real firmware); can -> emulated actuators; each in a process of its own")
    p.add_argument("--log", metavar="PATH", help="save the run to PATH as it runs (kept on a safe stop or a "
                                                 "crash): .mcap (Foxglove, mcap) or .npz (numpy); see docs/logs.md")
    add_realtime_arg(p)
    p.set_defaults(func=main)


def add_realtime_arg(p) -> None:
    p.add_argument("--realtime", action="store_true",
                   help="run the loop (and the emulators it starts) under the SCHED_FIFO real-time policy, so "
                        "that other processes on the machine cannot delay a tick; the loop runs one priority "
                        "above its emulators (needs root or CAP_SYS_NICE)")


def transport_overrides(args) -> dict:
    """Scenario overrides from the transport flags (shared with `bench --transport`)."""
    extra = {"transport.name": args.transport}
    for flag, key in (("port", "port"), ("baud", "baud"), ("interface", "interface"), ("channel", "channel"),
                      ("bitrate", "bitrate")):
        if getattr(args, flag, None) is not None:
            extra[f"transport.{key}"] = getattr(args, flag)
    if args.rate is not None:
        if not args.rate > 0:
            from biped_adrc.errors import ConfigError
            raise ConfigError(f"--rate {args.rate}: must be positive")
        extra["transport.control_period"] = 1.0 / args.rate
    if args.emulate:
        if args.transport == "can":
            extra["transport.emulate"] = True
            extra.setdefault("transport.interface", "virtual")
        else:
            extra["transport.emulate"] = "python" if args.emulate == "default" else args.emulate
    return extra


def apply_realtime(args) -> int | None:
    """--realtime: SCHED_FIFO for this process before any emulator starts (they inherit
    EMULATOR_PRIORITY); returns the priority the loop takes once they run (or None)."""
    if getattr(args, "realtime", False):
        why = realtime_priority(EMULATOR_PRIORITY)
        if why is None:
            return LOOP_PRIORITY
        print(f"warning: --realtime: {why}; running at normal priority", file=sys.stderr)
    return None


def run_paced(scenario, progress=None, log_path=None, priority=None):
    """Build ``scenario`` and run it paced to the wall clock (the loop at SCHED_FIFO
    ``priority`` once the transport is active, if given): (experiment, log, result), the
    result with the run's metrics, the pacer's report, the transport's counters and the
    safe stop (if any)."""
    exp = build(scenario)
    pacer = Pacer(exp.context.period, priority=priority)
    stolen = steal_seconds()
    log = loop.run(exp, pacer=pacer, progress=progress, log_path=log_path)
    result = {**metrics.summarize(log), **pacer.report(), **exp.transport.counters.as_dict(),
              "steal_ms": steal_ms_since(stolen)}
    stops = [e for e in log.events if e["kind"] == "safe_stop"]
    result["safe_stop"] = {"t": stops[0]["t"], "why": stops[0]["detail"]} if stops else None
    result["rate_hz"] = 1.0 / exp.context.period
    return exp, log, result


def main(args) -> int:
    if args.scenario is None:
        args.scenario = hil_scenario()
    scenario = load_scenario(args, transport_overrides(args))
    priority = apply_realtime(args)
    exp, _, result = run_paced(scenario, Progress(f"hil {args.transport}", not args.quiet), args.log, priority)
    label = f"{exp.names['observer']}+{exp.names['controller']}"
    stop = result["safe_stop"]
    if not args.quiet:
        print(f"# {scenario.source}; transport {args.transport}, {result['rate_hz']:.0f} Hz")
        print(format_table({label: result}, COLUMNS))
        print(f"achieved {result['achieved_rate_hz']:.1f} Hz, period jitter p99 {result['period_jitter_p99_ms']:.3f} ms, "
              f"missed deadlines {result['missed_deadlines']}, CRC errors {result['crc_errors']}, "
              f"timeouts {result['timeouts']}")
        if stop:
            print(f"safe stop at t={stop['t']:.3f} s: {stop['why']}", file=sys.stderr)
    write_json(args.json, {"scenario": scenario.source, "transport": args.transport, "run": result})
    return 0
