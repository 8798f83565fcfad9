"""The MIT mini-cheetah actuator CAN protocol ("MIT mode" of the T-motor AK series).

One command frame per motor (8 bytes, arbitration id = the motor's CAN id) sets an
impedance law that the motor's controller applies at its own rate,

    tau = kp (p_des - p) + kd (v_des - v) + t_ff,

and the motor answers every frame it receives with one reply (6 bytes: its id and its
position, velocity and torque). Each field is an unsigned integer over [min, max] of the
motor model (``float_to_uint`` of Ben Katz's motor firmware, math_ops.c), packed big-endian:

    command  p:16 | v:12 | kp:12 | kd:12 | t_ff:12          (64 bits)
    reply    id:8 | p:16 | v:12  | t:12                     (48 bits)

Three special 8-byte frames switch the motor: FF FF FF FF FF FF FF FC enters motor mode,
...FD exits it (rest: no torque), ...FE sets the present position as zero. The same ranges
must be configured here as in the motor's firmware: a mismatch scales every value.

T-motor's newer firmware appends temperature (deg C + 40) and an error code to the reply
(8 bytes); ``decode_reply`` accepts that form too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

ENTER_MOTOR_MODE = bytes.fromhex("FFFFFFFFFFFFFFFC")
EXIT_MOTOR_MODE = bytes.fromhex("FFFFFFFFFFFFFFFD")
SET_ZERO = bytes.fromhex("FFFFFFFFFFFFFFFE")
SPECIAL = {ENTER_MOTOR_MODE: "enter", EXIT_MOTOR_MODE: "exit", SET_ZERO: "zero"}

COMMAND_LENGTH = 8
REPLY_LENGTHS = (6, 8)


class FrameError(ValueError):
    """A frame that is not a valid MIT-mode command or reply."""


@dataclass(frozen=True)
class Limits:
    """The ranges each field is packed over (rad, rad/s, N m/rad, N m s/rad, N m)."""

    p_min: float
    p_max: float
    v_min: float
    v_max: float
    t_min: float
    t_max: float
    kp_min: float = 0.0
    kp_max: float = 500.0
    kd_min: float = 0.0
    kd_max: float = 5.0

    def __post_init__(self) -> None:
        for lo, hi in (("p_min", "p_max"), ("v_min", "v_max"), ("t_min", "t_max"),
                       ("kp_min", "kp_max"), ("kd_min", "kd_max")):
            a, b = getattr(self, lo), getattr(self, hi)
            if not (math.isfinite(a) and math.isfinite(b) and a < b):
                raise ValueError(f"limits need finite {lo} < {hi}, got {a!r} and {b!r}")

    def overridden(self, **values: float | None) -> "Limits":
        """These limits with the given fields replaced (None keeps a field)."""
        known = {f.name for f in fields(self)}
        bad = sorted(set(values) - known)
        if bad:
            raise ValueError(f"unknown limit '{bad[0]}'; allowed: {', '.join(sorted(known))}")
        return replace(self, **{k: float(v) for k, v in values.items() if v is not None})


# Sources (checked against the firmware constants they quote):
# - "mini-cheetah": MIT Cheetah-Software, SPIne board firmware (spine/leg_message): P +-12.5 rad,
#   V +-65 rad/s, KP 0..500, KD 0..5, T +-18 N m, the ranges the mini cheetah's actuators run with.
# - "ak80-6": T-motor AK80-6 firmware V2 (AK series manual, MIT mode): P +-12.5, V +-76, T +-12;
#   "ak80-9" V2: P +-12.5, V +-25.64, T +-18; "ak10-9" V1.1: P +-12.5, V +-50, T +-65;
#   "ak70-10" V1.1: P +-12.5, V +-50, T +-24 -- as used by DFKI's mini-cheetah-tmotor-python-can
#   driver (motor_driver/canmotorlib.py). Older firmware (AK80-6 V1: P +-95.5, V +-45, T +-18)
#   differs: override the keys for it.
MODELS: dict[str, Limits] = {
    "mini-cheetah": Limits(-12.5, 12.5, -65.0, 65.0, -18.0, 18.0),
    "ak80-6": Limits(-12.5, 12.5, -76.0, 76.0, -12.0, 12.0),
    "ak80-9": Limits(-12.5, 12.5, -25.64, 25.64, -18.0, 18.0),
    "ak10-9": Limits(-12.5, 12.5, -50.0, 50.0, -65.0, 65.0),
    "ak70-10": Limits(-12.5, 12.5, -50.0, 50.0, -24.0, 24.0),
}


def limits_for(model: str, **overrides: float | None) -> Limits:
    """The preset of ``model`` with per-key overrides (``t_max=9.0``)."""
    if model not in MODELS:
        raise ValueError(f"unknown motor model '{model}'; known: {', '.join(sorted(MODELS))}")
    return MODELS[model].overridden(**overrides)


@dataclass(frozen=True, slots=True)
class Command:
    position: float
    velocity: float
    kp: float
    kd: float
    torque: float


@dataclass(frozen=True, slots=True)
class Reply:
    motor_id: int
    position: float
    velocity: float
    torque: float
    temperature: float | None = None     # deg C, 8-byte replies only
    error: int | None = None             # the motor's error code, 8-byte replies only


def float_to_uint(x: float, lo: float, hi: float, bits: int) -> int:
    """x clamped to [lo, hi] as an integer of ``bits`` bits. Rounds to nearest (the firmware
    truncates; both decode the same way, rounding halves the quantisation error)."""
    if not math.isfinite(x):
        raise FrameError(f"cannot encode {x!r}")
    top = (1 << bits) - 1
    x = lo if x < lo else hi if x > hi else x
    return min(top, int((x - lo) * top / (hi - lo) + 0.5))


def uint_to_float(raw: int, lo: float, hi: float, bits: int) -> float:
    return raw * (hi - lo) / ((1 << bits) - 1) + lo


def _check_length(data, allowed: tuple[int, ...], what: str) -> bytes:
    data = bytes(data)
    if len(data) not in allowed:
        want = " or ".join(map(str, allowed))
        raise FrameError(f"an MIT {what} frame has {want} bytes, got {len(data)}: {data.hex(' ')}")
    return data


def encode_command(position: float, velocity: float, kp: float, kd: float, torque: float,
                   limits: Limits) -> bytes:
    """8 bytes; every field clamped to its range."""
    L = limits
    word = (float_to_uint(position, L.p_min, L.p_max, 16) << 48
            | float_to_uint(velocity, L.v_min, L.v_max, 12) << 36
            | float_to_uint(kp, L.kp_min, L.kp_max, 12) << 24
            | float_to_uint(kd, L.kd_min, L.kd_max, 12) << 12
            | float_to_uint(torque, L.t_min, L.t_max, 12))
    data = word.to_bytes(8, "big")
    if data in SPECIAL:
        # Every field at its maximum would read as a mode switch: send one torque step less.
        data = data[:7] + b"\xfb"
    return data


def decode_command(data, limits: Limits) -> Command:
    data = _check_length(data, (COMMAND_LENGTH,), "command")
    if data in SPECIAL:
        raise FrameError(f"{data.hex(' ')} is the special frame '{SPECIAL[data]}', not a command")
    w, L = int.from_bytes(data, "big"), limits
    return Command(uint_to_float(w >> 48, L.p_min, L.p_max, 16),
                   uint_to_float((w >> 36) & 0xFFF, L.v_min, L.v_max, 12),
                   uint_to_float((w >> 24) & 0xFFF, L.kp_min, L.kp_max, 12),
                   uint_to_float((w >> 12) & 0xFFF, L.kd_min, L.kd_max, 12),
                   uint_to_float(w & 0xFFF, L.t_min, L.t_max, 12))


def encode_reply(motor_id: int, position: float, velocity: float, torque: float, limits: Limits) -> bytes:
    """6 bytes: the motor's id, then position, velocity and torque, clamped to their ranges."""
    if not 0 <= motor_id <= 0xFF:
        raise FrameError(f"a reply carries an 8-bit motor id, got {motor_id}")
    L = limits
    word = (motor_id << 40
            | float_to_uint(position, L.p_min, L.p_max, 16) << 24
            | float_to_uint(velocity, L.v_min, L.v_max, 12) << 12
            | float_to_uint(torque, L.t_min, L.t_max, 12))
    return word.to_bytes(6, "big")


def decode_reply(data, limits: Limits) -> Reply:
    data = _check_length(data, REPLY_LENGTHS, "reply")
    w, L = int.from_bytes(data[:6], "big"), limits
    temperature = error = None
    if len(data) == 8:
        temperature, error = float(data[6] - 40), int(data[7])
    return Reply(w >> 40,
                 uint_to_float((w >> 24) & 0xFFFF, L.p_min, L.p_max, 16),
                 uint_to_float((w >> 12) & 0xFFF, L.v_min, L.v_max, 12),
                 uint_to_float(w & 0xFFF, L.t_min, L.t_max, 12),
                 temperature, error)


def special_kind(data) -> str | None:
    """'enter', 'exit' or 'zero' for a mode-switch frame, else None."""
    return SPECIAL.get(bytes(data))


def frame_bits(data_bytes: int) -> int:
    """Worst-case length on the wire of a CAN 2.0A data frame (11-bit id), bits: 47 fixed bits
    (SOF, id, RTR, IDE, r0, DLC, CRC, delimiters, ACK, EOF, 3-bit intermission) + 8 per data
    byte + one stuff bit per 4 of the 34 + 8 s stuffed bits after the first (Davis, Burns,
    Bril & Lukkien 2007, eq. 1): 135 bits for a command (8 bytes), 115 for a reply (6)."""
    return 47 + 8 * data_bytes + (34 + 8 * data_bytes - 1) // 4


def resolution(limits: Limits) -> dict[str, float]:
    """One quantisation step of each field."""
    L = limits
    return {"position": (L.p_max - L.p_min) / 0xFFFF, "velocity": (L.v_max - L.v_min) / 0xFFF,
            "kp": (L.kp_max - L.kp_min) / 0xFFF, "kd": (L.kd_max - L.kd_min) / 0xFFF,
            "torque": (L.t_max - L.t_min) / 0xFFF}
