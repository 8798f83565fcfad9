"""How much of a CAN bus one control period needs (docs/can.md, bus load)."""

from __future__ import annotations

from . import mit
from .mit import frame_bits


class BusLoadWarning(UserWarning):
    """The frames of one control period need more time than the bus has."""


def bus_load(joints: int, period: float, bitrate: float, polled: bool = True, reply_bytes: int = 6,
             buses: int = 1) -> float:
    """Fraction of the busiest bus one control period needs: per joint one command (8 bytes)
    and one reply, twice when polled, the joints spread over ``buses`` buses (the busiest
    carries ceil(joints / buses)). Above 1 the frames do not fit in the period."""
    pairs = 2 if polled else 1
    per_bus = -(-joints // buses)
    bits = per_bus * pairs * (frame_bits(mit.COMMAND_LENGTH) + frame_bits(reply_bytes))
    return bits / (bitrate * period)
