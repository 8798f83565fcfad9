"""The datagrams of the example device: one message a datagram, little-endian,

    kind (uint8) | seq (uint32) | values (float64 each)

- HELLO (host -> device, no values): answered by a STATE; the device's periods start at
  the next SAMPLE.
- SAMPLE (host -> device, no values): ends the device's period -- its robot moves one period
  under the command it holds -- and is answered by a STATE with the same seq.
- COMMAND (host -> device, one effort per actuated coordinate): held from then on, not
  answered.
- STATE (device -> host, one position per coordinate).
"""

from __future__ import annotations

import struct

import numpy as np

HELLO, SAMPLE, COMMAND, STATE = 1, 2, 3, 4
HEAD = struct.Struct("<BI")


def pack(kind: int, seq: int, values=()) -> bytes:
    return HEAD.pack(kind, seq & 0xFFFFFFFF) + np.asarray(values, dtype="<f8").tobytes()


def unpack(data: bytes) -> tuple[int, int, np.ndarray] | None:
    """(kind, seq, values) of a datagram; None for one that is not a message."""
    if len(data) < HEAD.size or (len(data) - HEAD.size) % 8:
        return None
    kind, seq = HEAD.unpack_from(data)
    if kind not in (HELLO, SAMPLE, COMMAND, STATE):
        return None
    return kind, seq, np.frombuffer(data, dtype="<f8", offset=HEAD.size).copy()
