"""The ``[transport]`` keys of the serial backend (docs/hardware.md, docs/protocol.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

from biped_adrc.api import check_max_missed

BAUDS = (115_200, 1_000_000)


@dataclass(frozen=True)
class SerialParams:
    port: str = field(default="", metadata={
        "help": "serial device of the board, e.g. /dev/ttyACM0 or COM3 (not needed with emulate)"})
    baud: int = field(default=1_000_000, metadata={
        "help": "UART rate, 115200 or 1000000: the rate the firmware was built for", "unit": "bit/s"})
    calibration: str = field(default="", metadata={
        "help": "potentiometer calibration TOML (docs/protocol.md), relative to the scenario; "
                "empty = the shipped Brat calibration"})
    motor: dict = field(default_factory=dict, metadata={
        "help": "DC-motor parameters (keys of framework/model/actuators/dc_motor.py's DCMotorParams): "
                "duty = u / stall torque; also the emulated board's motors"})
    hello_timeout: float = field(default=2.0, metadata={
        "help": "how long the handshake may take (opening the port resets an UNO)", "unit": "s"})
    max_missed: int | None = field(default=None, metadata={
        "help": "this many consecutive reads without a valid STATE is a lost link (the firmware's own "
                "watchdog stops the motors 50 ms after the last COMMAND); none = the periods in 10 ms, "
                "at least 2 (2 at 200 Hz, 10 at 1 kHz)"})
    sample: Literal["reply", "poll"] = field(default="reply", metadata={
        "help": "'reply': each COMMAND is answered by a STATE, read() returns the answer to the previous "
                "write (positions one period old); 'poll': read() polls a fresh STATE and write() sends "
                "an unanswered COMMAND (protocol version 2, docs/protocol.md)"})
    emulate: Literal["", "python", "simavr"] = field(default="", metadata={
        "help": "'' = a real board on 'port'; 'python' = the Python board emulator, 'simavr' = the "
                "real firmware on an emulated ATmega328P, each on a pty driving the scenario's plant"})

    def validate(self) -> None:
        if self.baud not in BAUDS:
            raise ValueError(f"key 'baud' = {self.baud} is not allowed; allowed: 115200, 1000000")
        if not self.emulate and not self.port:
            raise ValueError("key 'port' is required: the board's serial device (hil --port /dev/ttyACM0, or port = "
                             "\"/dev/ttyACM0\"); without a robot, an emulated board (hil --emulate, or emulate = "
                             "\"python\")")
        if not (self.hello_timeout > 0 and math.isfinite(self.hello_timeout)):
            raise ValueError(f"key 'hello_timeout' must be a positive number of seconds, got {self.hello_timeout!r}")
        if not isinstance(self.motor, dict):
            raise ValueError(f"key 'motor' must be a table of DC-motor parameters, got {self.motor!r}")
        check_max_missed(self.max_missed)
