"""The ``[transport]`` keys of the CAN backend (docs/can.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

from biped_adrc.api import check_max_missed

from . import mit


def _opt(help: str, unit: str = "") -> object:
    return field(default=None, metadata={"help": help, "unit": unit})


@dataclass(frozen=True)
class CanParams:
    interface: str = field(default="virtual", metadata={
        "help": "python-can interface: virtual, socketcan, pcan, slcan, kvaser, ..."})
    channel: str | tuple[str, ...] = field(default="biped-adrc", metadata={
        "help": "python-can channel (can0 for socketcan; any name on the virtual bus), or a list: one bus "
                "per group of joints, the joints split in equal consecutive groups (e.g. one leg a bus)"})
    bitrate: int = field(default=1_000_000, metadata={"help": "CAN bit rate", "unit": "bit/s"})
    ids: tuple[int, ...] | None = field(default=None, metadata={
        "help": "CAN id of each actuated joint's motor, in the actuated order; none = 1, 2, ..., m"})
    host_id: int = field(default=0, metadata={
        "help": "arbitration id the motors reply on (the firmware's master id)"})
    model: str = field(default="ak80-6", metadata={
        "help": f"motor preset: {', '.join(sorted(mit.MODELS))}; sets the packing ranges"})
    p_min: float | None = _opt("override the model's position range (must match the firmware)", "rad")
    p_max: float | None = _opt("override the model's position range", "rad")
    v_min: float | None = _opt("override the model's velocity range", "rad/s")
    v_max: float | None = _opt("override the model's velocity range", "rad/s")
    kp_min: float | None = _opt("override the model's kp range", "N m/rad")
    kp_max: float | None = _opt("override the model's kp range", "N m/rad")
    kd_min: float | None = _opt("override the model's kd range", "N m s/rad")
    kd_max: float | None = _opt("override the model's kd range", "N m s/rad")
    t_min: float | None = _opt("override the model's torque range", "N m")
    t_max: float | None = _opt("override the model's torque range", "N m")
    torque_limit: float | None = field(default=None, metadata={
        "help": "commanded torque is clamped to +-this; none = the model's torque range", "unit": "N m"})
    directions: tuple[float, ...] | None = field(default=None, metadata={
        "help": "+1 or -1 per joint: motor axis relative to the robot's coordinate; none = all +1"})
    offsets: tuple[float, ...] | None = field(default=None, metadata={
        "help": "robot coordinate at motor position zero, per joint; none = all 0", "unit": "rad"})
    sample: Literal["poll", "reply"] = field(default="poll", metadata={
        "help": "'poll': re-send the held command at read time for a fresh position (2 frame pairs "
                "per joint per period); 'reply': use the replies to the previous write (1 pair, "
                "positions one period old)"})
    reply_timeout: float | None = field(default=None, metadata={
        "help": "a reply later than this after its request is missing; none = half the control period", "unit": "s"})
    activate_timeout: float = field(default=0.5, metadata={
        "help": "how long activation waits for every motor to answer enter-motor-mode", "unit": "s"})
    max_missed: int | None = field(default=None, metadata={
        "help": "this many consecutive periods without a reply from one joint is a lost link; none = "
                "the periods in 10 ms, at least 2 (2 at 200 Hz, 10 at 1 kHz)"})
    emulate: bool = field(default=False, metadata={
        "help": "run emulated motors in a process of their own, driving the scenario's simulated plant "
                "(the host reaches them over a socket pair per channel; 'interface' is not used)"})
    emulator_dt: float = field(default=0.001, metadata={
        "help": "the emulator's physics step (RK4, paced to the wall clock)", "unit": "s"})

    def validate(self) -> None:
        for key in ("reply_timeout", "torque_limit"):
            value = getattr(self, key)
            if value is not None and not (value > 0 and math.isfinite(value)):
                raise ValueError(f"key '{key}' must be a positive number, got {value!r}")
        for key in ("activate_timeout", "emulator_dt"):
            value = getattr(self, key)
            if not (value > 0 and math.isfinite(value)):
                raise ValueError(f"key '{key}' must be a positive number, got {value!r}")
        if self.bitrate <= 0:
            raise ValueError(f"key 'bitrate' must be a positive number of bit/s, got {self.bitrate}")
        check_max_missed(self.max_missed)
        if not 0 <= self.host_id <= 0x7FF:
            raise ValueError(f"key 'host_id' must be an 11-bit CAN id (0..2047), got {self.host_id}")
        if self.directions is not None and any(d not in (1.0, -1.0) for d in self.directions):
            raise ValueError(f"key 'directions' takes +1 or -1 per joint, got {list(self.directions)}")
        limits = self.limits()
        if not limits.t_min < 0.0 < limits.t_max:
            raise ValueError(f"the torque range [{limits.t_min:g}, {limits.t_max:g}] N m must contain zero")

    def limits(self) -> mit.Limits:
        over = {k: getattr(self, k) for k in ("p_min", "p_max", "v_min", "v_max", "kp_min", "kp_max",
                                              "kd_min", "kd_max", "t_min", "t_max")}
        return mit.limits_for(self.model, **over)
