"""`biped-adrc hil`: the same loop against a hardware transport, paced to the wall clock."""

from __future__ import annotations

import importlib.resources as ir
import sys

from biped_adrc import loop, metrics
from biped_adrc.realtime import Pacer
from biped_adrc.scenario import build

from .common import Progress, add_scenario_args, format_table, load_scenario, write_json
from .simulate import COLUMNS

HIL_SCENARIO = "brat_hil.toml"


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
                        "real firmware); can -> emulated actuators on python-can's virtual bus")
    p.add_argument("--log", metavar="PATH", help="save the run's arrays (NPZ)")
    p.set_defaults(func=main)


def main(args) -> int:
    if args.scenario is None:
        args.scenario = str(ir.files("biped_adrc") / "scenarios" / HIL_SCENARIO)
    extra = {"transport.name": args.transport}
    for flag, key in (("port", "port"), ("baud", "baud"), ("interface", "interface"), ("channel", "channel"),
                      ("bitrate", "bitrate")):
        if getattr(args, flag) is not None:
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
    scenario = load_scenario(args, extra)
    exp = build(scenario)
    pacer = Pacer(exp.context.period)
    label = f"{exp.names['observer']}+{exp.names['controller']}"
    log = loop.run(exp, pacer=pacer, progress=Progress(f"hil {args.transport}", not args.quiet))
    if args.log:
        log.save_npz(args.log)
    result = {**metrics.summarize(log), **pacer.report(), **exp.transport.counters.as_dict()}
    stops = [e for e in log.events if e["kind"] == "safe_stop"]
    result["safe_stop"] = {"t": stops[0]["t"], "why": stops[0]["detail"]} if stops else None
    if not args.quiet:
        print(f"# {scenario.source}; transport {args.transport}, {1 / exp.context.period:.0f} Hz")
        print(format_table({label: result}, COLUMNS))
        print(f"achieved {result['achieved_rate_hz']:.1f} Hz, period jitter p99 {result['period_jitter_p99_ms']:.3f} ms, "
              f"missed deadlines {result['missed_deadlines']}, CRC errors {result['crc_errors']}, "
              f"timeouts {result['timeouts']}")
        if stops:
            print(f"safe stop at t={stops[0]['t']:.3f} s: {stops[0]['detail']}", file=sys.stderr)
    write_json(args.json, {"scenario": scenario.source, "transport": args.transport, "run": result})
    return 0
