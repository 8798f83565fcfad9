"""The host-board serial protocol, version 2 (docs/protocol.md): COBS-framed bodies
``seq type payload crc16`` with CRC-16/XMODEM (binascii.crc_hqx = avr-libc's
_crc_xmodem_update), big-endian fields."""

from __future__ import annotations

import binascii
import struct
from dataclasses import dataclass

import numpy as np

VERSION = 2
OLDEST_VERSION = 1            # a version-1 board has no POLL or COMMAND_QUIET: "reply" sampling only
JOINTS = 6
MAX_BODY = 32                 # bytes before COBS
MAX_FRAME = MAX_BODY + 2      # COBS overhead for <= 254 bytes is one byte, plus one spare

HELLO, HELLO_ACK, COMMAND, STATE = 0x01, 0x81, 0x02, 0x82
POLL, COMMAND_QUIET = 0x04, 0x05          # version 2: a STATE on demand; a COMMAND not answered
FLAG_WATCHDOG, FLAG_CRC_ERROR, FLAG_OVERFLOW, FLAG_IDLE = 1, 2, 4, 8
DUTY_FULL = 1000

_PAYLOAD = {HELLO: struct.Struct(">B"), HELLO_ACK: struct.Struct(">BBBBI"),
            COMMAND: struct.Struct(">6h"), STATE: struct.Struct(">6HIBHB"),
            POLL: struct.Struct(">"), COMMAND_QUIET: struct.Struct(">6h")}


class FrameError(ValueError):
    """A frame that must be rejected (bad COBS, length, type or CRC)."""


def crc16(data: bytes) -> int:
    return binascii.crc_hqx(data, 0)


def cobs_encode(data: bytes) -> bytes:
    out = bytearray()
    block = bytearray()
    for b in data:
        if b == 0:
            out.append(len(block) + 1)
            out += block
            block.clear()
        else:
            block.append(b)
            if len(block) == 254:
                out.append(255)
                out += block
                block.clear()
    out.append(len(block) + 1)
    out += block
    return bytes(out)


def cobs_decode(data: bytes) -> bytes:
    out = bytearray()
    i, n = 0, len(data)
    while i < n:
        code = data[i]
        if code == 0 or i + code > n:
            raise FrameError("bad COBS code")
        block = data[i + 1:i + code]
        if 0 in block:
            raise FrameError("zero inside a COBS block")
        out += block
        i += code
        if code != 255 and i < n:
            out.append(0)
    return bytes(out)


@dataclass(frozen=True)
class Frame:
    seq: int
    type: int
    fields: tuple


def encode(seq: int, ftype: int, *fields) -> bytes:
    """The wire bytes of one frame, delimiter included."""
    body = bytes((seq & 0xFF, ftype)) + _PAYLOAD[ftype].pack(*fields)
    body += struct.pack(">H", crc16(body))
    return cobs_encode(body) + b"\x00"


def decode(frame: bytes) -> Frame:
    """One frame without its delimiter -> Frame, or FrameError."""
    if len(frame) > MAX_FRAME:
        raise FrameError("frame too long")
    body = cobs_decode(frame)
    if len(body) < 4:
        raise FrameError("frame too short")
    seq, ftype = body[0], body[1]
    spec = _PAYLOAD.get(ftype)
    if spec is None:
        raise FrameError(f"unknown type 0x{ftype:02x}")
    if len(body) != 2 + spec.size + 2:
        raise FrameError(f"type 0x{ftype:02x}: payload of {len(body) - 4} bytes, expected {spec.size}")
    if crc16(body[:-2]) != struct.unpack(">H", body[-2:])[0]:
        raise FrameError("CRC mismatch")
    return Frame(seq, ftype, spec.unpack(body[2:-2]))


class StreamDecoder:
    """Bytes in, valid frames out. Bounded: a run of bytes longer than a frame is dropped
    and the decoder resynchronises at the next delimiter. Counts what it rejects."""

    def __init__(self):
        self._buf = bytearray()
        self._overflowed = False
        self.rejected = 0
        self.overflows = 0

    def feed(self, data: bytes) -> list[Frame]:
        frames = []
        start = 0
        while True:
            idx = data.find(b"\x00", start)
            piece = data[start:] if idx < 0 else data[start:idx]
            if not self._overflowed:
                if len(self._buf) + len(piece) > MAX_FRAME:
                    self._buf.clear()
                    self._overflowed = True
                    self.overflows += 1
                else:
                    self._buf += piece
            if idx < 0:
                break
            if self._overflowed:
                self.rejected += 1
                self._overflowed = False
            elif self._buf:
                try:
                    frames.append(decode(bytes(self._buf)))
                except FrameError:
                    self.rejected += 1
            self._buf.clear()
            start = idx + 1
        return frames


def wire_length(ftype: int) -> int:
    """Bytes of one frame of ``ftype`` on the wire: COBS adds one byte to a body this short,
    plus the delimiter."""
    return 2 + _PAYLOAD[ftype].size + 2 + 1 + 1


def duties(u_over_full: np.ndarray) -> tuple[int, ...]:
    """-1..1 -> six int16 duties in 1/1000 (clamped; NaN -> 0, +-inf -> +-full scale; halves
    round to even, as numpy's rint). Plain Python: six numbers cost less than numpy's calls."""
    out = []
    for x in np.asarray(u_over_full, dtype=float).tolist():
        if x != x:
            out.append(0)
        else:
            out.append(round(DUTY_FULL * (1.0 if x > 1.0 else -1.0 if x < -1.0 else x)))
    return tuple(out)
