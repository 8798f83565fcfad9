"""`biped-adrc emulate arduino`: an emulated Brat board on a pty, to try `hil --transport serial`
without a robot."""

from __future__ import annotations

import signal
import sys
import threading

from biped_adrc.run.runner import start_emulator
from biped_adrc.run.scenario import Scenario

from .common import hil_scenario


def add_parser(sub) -> None:
    p = sub.add_parser("emulate", help="emulate a robot's hardware (an Arduino board on a pty)",
                       description="Start an emulated Arduino board coupled to the simulated robot of the scenario "
                                   "(default: the Brat on a stand) and print its serial device; then run e.g. "
                                   "'biped-adrc hil --transport serial --port DEVICE'. The board uses the scenario's "
                                   "[transport] calibration and motor settings, as 'hil --emulate' does, and runs in "
                                   "real time (a host on a port cannot run in lockstep). Runs until interrupted "
                                   "(Ctrl-C).")
    p.add_argument("target", choices=["arduino"], help="what to emulate")
    p.add_argument("scenario", nargs="?", help="scenario for the simulated robot (default: the Brat on a stand)")
    p.add_argument("--firmware", choices=["python", "simavr"], default="python",
                   help="'python': a Python model of the firmware (default); 'simavr': the real firmware on an "
                        "emulated ATmega328P")
    p.add_argument("--baud", type=int, choices=[115200, 1000000], default=1000000, help="baud rate (default 1000000)")
    p.set_defaults(func=main)


def main(args) -> int:
    scenario = Scenario.load(args.scenario or hil_scenario(), {
        "transport.name": "serial", "transport.emulate": args.firmware, "transport.baud": args.baud,
        "transport.clock": "realtime"})
    board = start_emulator(scenario)
    print(board.slave_path, flush=True)
    print(f"# {args.firmware} board at {args.baud} baud on {board.slave_path}; Ctrl-C to stop",
          file=sys.stderr, flush=True)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *a: stop.set())
    try:
        stop.wait()
    except KeyboardInterrupt:
        pass
    finally:
        board.stop()
    return 0
