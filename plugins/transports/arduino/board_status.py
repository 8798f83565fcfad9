"""What a board says about itself, as the serial backend keeps it (docs/protocol.md)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class BoardStatus:
    """What the board says about itself: HELLO_ACK, then every STATE."""

    version: int = 0
    firmware: str = ""
    flags: int = 0               # of the newest STATE
    flags_seen: int = 0          # every flag any STATE carried since activation
    crc_errors: int = 0          # the board's count of corrupt frames since its reset (16-bit)
    watchdog_trips: int = 0      # STATEs reporting WATCHDOG
    time_us: int = 0             # the board's clock in the newest STATE
    time_s: float = 0.0          # the same, unwrapped, since the HELLO_ACK
