"""A python-can bus between two processes: one end of a Unix SOCK_SEQPACKET socket pair, one
datagram per CAN frame. The emulated actuators run in a process of their own
(emulator_process.py) and python-can's ``virtual`` bus only reaches within one process; this
carries the same ``can.Message`` objects, with the sender's timestamp (``time.time()`` at
``send``, as the virtual bus stamps them), across.

Like the virtual bus it has no bit timing: a frame arrives as soon as the other process
reads it. The emulator models the wire time itself (emulator.py), from the timestamps; a
lockstep host stamps its frames with its virtual time instead (``clock``). Each end keeps a
bounded ``history`` of the frames it sent and received (``is_rx``), which is what a
listener on the bus would see, and counts the frames it received (``received``).
"""

from __future__ import annotations

import select
import socket
import struct
import time
from collections import deque
from typing import NamedTuple

import can

_FRAME = struct.Struct("<dIBB8s")        # timestamp, arbitration id, flags, dlc, data
_ERROR, _REMOTE, _EXTENDED = 1, 2, 4
ERROR_FRAME = _ERROR
HISTORY = 50_000


def socket_pair() -> tuple[socket.socket, socket.socket]:
    """Two connected ends (the host's, the emulator's)."""
    return socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)


class Frame(NamedTuple):
    """One frame as it crosses the pair: what a ``can.Message`` carries, without building one."""
    timestamp: float
    arbitration_id: int
    flags: int
    data: bytes


class PipeBus(can.BusABC):
    """One end of a :func:`socket_pair`, as a python-can bus (``fd``: the socket's descriptor,
    which the bus then owns).

    ``send``/``recv`` are python-can's (``can.Message``); the emulator, the other node,
    uses ``send_frame``/``recv_frame``, the same datagrams without a Message each way."""

    def __init__(self, fd: int, channel: str = "pipe", history: int = HISTORY, clock=time.time, **kwargs):
        """``clock``: what a sent frame is stamped with (the virtual bus's ``time.time()``)."""
        self.sock = socket.socket(fileno=fd)
        self.sock.setblocking(False)
        self.channel_info = f"pipe {channel}"
        self.channel = channel
        self._history: deque = deque(maxlen=history)     # (Frame, is_rx)
        self.clock = clock
        self.received = 0
        super().__init__(channel=channel, **kwargs)

    def fileno(self) -> int:
        return self.sock.fileno()

    @property
    def history(self) -> list:
        """The frames this end sent and received, oldest first, as ``can.Message`` (``is_rx``)."""
        return [self._message(frame, is_rx) for frame, is_rx in self._history]

    def _message(self, frame: Frame, is_rx: bool) -> can.Message:
        flags = frame.flags
        return can.Message(timestamp=frame.timestamp, arbitration_id=frame.arbitration_id, data=frame.data,
                           dlc=len(frame.data), is_extended_id=bool(flags & _EXTENDED),
                           is_error_frame=bool(flags & _ERROR), is_remote_frame=bool(flags & _REMOTE),
                           is_rx=is_rx, channel=self.channel)

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        flags = (_ERROR if msg.is_error_frame else 0) | (_REMOTE if msg.is_remote_frame else 0) | \
                (_EXTENDED if msg.is_extended_id else 0)
        self.send_frame(msg.arbitration_id, bytes(msg.data), flags)

    def send_frame(self, arbitration_id: int, data: bytes, flags: int = 0) -> None:
        stamp = self.clock()
        try:
            self.sock.send(_FRAME.pack(stamp, arbitration_id, flags, len(data), data))
        except (BlockingIOError, InterruptedError):
            raise can.CanOperationError(f"{self.channel}: transmit buffer full") from None
        except OSError as exc:
            raise can.CanOperationError(f"{self.channel}: {exc}") from None
        if self._history.maxlen:
            self._history.append((Frame(stamp, arbitration_id, flags, data), False))

    def recv_frame(self, timeout: float | None) -> Frame | None:
        """The next frame within ``timeout`` (s; 0: only what is there), or None."""
        try:
            raw = self.sock.recv(_FRAME.size)
        except (BlockingIOError, InterruptedError):
            if timeout is not None and timeout <= 0:
                return None
            ready, _, _ = select.select([self.sock], [], [], timeout)
            if not ready:
                return None
            try:
                raw = self.sock.recv(_FRAME.size)
            except (BlockingIOError, InterruptedError):
                return None
        except OSError as exc:
            raise can.CanOperationError(f"{self.channel}: {exc}") from None
        if not raw:                                  # the other end closed
            raise can.CanOperationError(f"{self.channel}: the other end of the link closed")
        self.received += 1
        stamp, arbitration_id, flags, dlc, data = _FRAME.unpack(raw)
        frame = Frame(stamp, arbitration_id, flags, data[:dlc])
        if self._history.maxlen:
            self._history.append((frame, True))
        return frame

    def _recv_internal(self, timeout: float | None):
        frame = self.recv_frame(timeout)
        return (None if frame is None else self._message(frame, True)), False

    def shutdown(self) -> None:
        super().shutdown()
        try:
            self.sock.close()
        except OSError:
            pass


def recv_any(buses, timeout: float):
    """The next frame on any of ``buses`` within ``timeout`` (s; 0 = only what is there)."""
    if len(buses) == 1:
        return buses[0].recv(timeout)
    end = time.perf_counter() + timeout
    while True:
        for bus in buses:
            msg = bus.recv(0.0)
            if msg is not None:
                return msg
        left = end - time.perf_counter()
        if left <= 0:
            return None
        try:
            select.select([b.fileno() for b in buses], [], [], left)
        except (NotImplementedError, ValueError, OSError):
            time.sleep(min(left, 1e-4))             # a bus without a descriptor (python-can virtual)
