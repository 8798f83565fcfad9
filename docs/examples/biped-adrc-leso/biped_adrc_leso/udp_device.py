"""A device on a datagram link (entry point ``udp``, kind ``device``): a robot whose board
answers the datagrams of datagram.py over UDP, or, with ``emulate = true``, that board
emulated on the scenario's plant behind a socket pair (udp_emulator.py).

Every tick ``on_read`` sends a SAMPLE and waits for the STATE answering it -- in lockstep
(the emulator's default clock) until it is in or the emulator has dealt with the SAMPLE,
with no limit but LIVENESS_TIMEOUT_S; on the wall clock for at most one period, and never
past the paced loop's deadline -- and ``on_write`` sends the COMMAND. The base class checks
the state and stamps the time. An unanswered SAMPLE reads NaN (the loop predicts it from the
estimate); ``max_missed`` of them in a row are a lost link, which the loop ends with a safe
stop: a zero COMMAND. The device's own watchdog stops its robot when COMMANDs stop coming.
"""

from __future__ import annotations

import math
import select
import socket
import time
from dataclasses import dataclass, field

import numpy as np

from biped_adrc.api import (DEVICE, LIVENESS_TIMEOUT_S, Clock, LinkLost, Measurement, Transport, TransportError,
                            check_max_missed, missed_limit)

from .datagram import COMMAND, HELLO, SAMPLE, STATE, pack, unpack
from .udp_emulator import DeviceEmulator


@dataclass(frozen=True)
class UdpParams:
    address: str = field(default="", metadata={"help": "host:port of the device (not needed with emulate)"})
    emulate: bool = field(default=False, metadata={
        "help": "no robot: the device emulated on the scenario's plant, behind a socket pair"})
    watchdog: float = field(default=0.05, metadata={
        "help": "the emulated device holds zero effort once its last COMMAND is older than this", "unit": "s"})
    physics_dt: float | None = field(default=None, metadata={
        "help": "the emulator's RK4 step; none = one step per control period", "unit": "s"})
    max_missed: int | None = field(default=None, metadata={
        "help": "this many unanswered SAMPLEs in a row are a lost link; none = the periods in 10 ms, at least 2"})
    hello_timeout: float = field(default=1.0, metadata={
        "help": "how long activation waits for the device's first answer", "unit": "s"})

    def validate(self) -> None:
        check_max_missed(self.max_missed)
        if not self.emulate and not self.endpoint():
            raise ValueError(f"key 'address' must be host:port, e.g. \"192.168.1.20:9870\" (or emulate = true), "
                             f"got {self.address!r}")
        for key in ("watchdog", "hello_timeout", "physics_dt"):
            value = getattr(self, key)
            if value is not None and not (value > 0 and math.isfinite(value)):
                raise ValueError(f"key '{key}' must be a positive number of seconds, got {value!r}")

    def endpoint(self) -> tuple[str, int] | None:
        host, _, port = self.address.rpartition(":")
        return (host, int(port)) if host and port.isdigit() else None


class UdpDevice(Transport):
    """The datagram device: its board over UDP, or emulated."""

    Params = UdpParams
    kind = DEVICE

    @classmethod
    def needs_plant(cls, params: UdpParams) -> bool:
        return params.emulate

    def allowed_clocks(self) -> tuple[Clock, ...]:
        return (Clock.LOCKSTEP, Clock.REALTIME) if self.params.emulate else (Clock.REALTIME,)

    def clock_note(self) -> str:
        return "the emulated device runs in lockstep or in real time" if self.params.emulate else \
            "a device on the network runs on the wall clock"

    def __init__(self, params: UdpParams, context, plant=None):
        super().__init__(params, context, plant)
        self.max_missed = missed_limit(params.max_missed, context.period)
        self.where = "the emulated device" if params.emulate else f"the device at udp://{params.address}"
        self.emulator: DeviceEmulator | None = None      # kept after the run, for inspection
        self.sock: socket.socket | None = None
        self._seq = 0
        self._misses = 0

    def on_configure(self) -> None:
        if self.params.emulate:
            if self.plant is None:
                raise TransportError("emulate = true needs the scenario's plant; none was built")
            self.sock, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_DGRAM)
            self.emulator = DeviceEmulator(theirs, self.plant, self.context.m, self.period,
                                           self.params.physics_dt or self.period, self.params.watchdog)
        else:
            self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            try:
                self.sock.connect(self.params.endpoint())
            except OSError as exc:
                self.on_cleanup()
                raise TransportError(f"{self.where}: {exc.strerror or exc}") from None
        self.sock.setblocking(False)

    def on_activate(self) -> None:
        self._misses = 0
        try:
            answer = self._state(self._send(HELLO), self.answer_by(time.perf_counter() + self.params.hello_timeout,
                                                                   None))
        except LinkLost as exc:
            raise TransportError(str(exc)) from None
        if answer is None:
            raise TransportError(f"{self.where} did not answer within {self.params.hello_timeout:g} s (is it on? "
                                 "its address?)")

    def on_read(self, t: float, deadline: float | None) -> Measurement:
        seq = self._send(SAMPLE)
        q = self._state(seq, self.answer_by(time.perf_counter() + self.period, deadline))
        if q is None:
            q = self._missing()
        else:
            self._misses = 0
        if self.emulator is None:
            return Measurement(t, q)
        return Measurement(t, q, *self.emulator.truth)

    def on_write(self, u: np.ndarray) -> None:
        self._send(COMMAND, u)

    def on_safe_stop(self) -> None:
        self._send(COMMAND, np.zeros(self.context.m))

    def on_deactivate(self) -> None:
        self.safe_stop()

    def on_cleanup(self) -> None:
        if self.sock is not None:
            self.sock.close()
            self.sock = None
        if self.emulator is not None:
            self.emulator.stop()

    def _send(self, kind: int, values=()) -> int:
        self._seq += 1
        try:
            self.sock.send(pack(kind, self._seq, values))
        except OSError as exc:
            raise LinkLost(f"{self.where} cannot be reached ({exc.strerror or exc})") from None
        self.counters.frames_sent += 1
        return self._seq

    def _state(self, seq: int, until: float | None) -> np.ndarray | None:
        """The positions of the STATE answering ``seq``, or None when it is not in by
        ``until`` (None, lockstep: once the emulator has dealt with ``seq``)."""
        give_up = time.perf_counter() + LIVENESS_TIMEOUT_S
        while True:
            served = until is None and self.emulator.served >= seq      # read first: its answer is then in
            left = 0.002 if until is None else until - time.perf_counter()
            data = self._receive(0.0 if served else max(left, 0.0))
            if data is not None:
                message = unpack(data)
                if message is None:
                    self.counters.crc_errors += 1
                elif message[0] == STATE and message[1] == seq & 0xFFFFFFFF:
                    self.counters.frames_received += 1
                    return message[2]
                continue                      # an earlier SAMPLE's late answer
            if served or (until is not None and left <= 0):
                return None
            if until is None and time.perf_counter() > give_up:
                raise LinkLost(f"{self.where} has not answered for {LIVENESS_TIMEOUT_S:g} s (lockstep)")

    def _receive(self, timeout: float) -> bytes | None:
        if not select.select([self.sock], [], [], timeout)[0]:
            return None
        try:
            return self.sock.recv(65536)
        except BlockingIOError:
            return None
        except OSError as exc:
            raise LinkLost(f"{self.where} cannot be reached ({exc.strerror or exc})") from None

    def _missing(self) -> np.ndarray:
        """An unanswered SAMPLE: NaN positions; ``max_missed`` in a row are a lost link."""
        if self.emulator is not None and self.emulator.ended is not None:
            raise self.emulator.ended
        self.counters.timeouts += 1
        self._misses += 1
        if self._misses >= self.max_missed:
            raise LinkLost(f"no STATE from {self.where} for {self._misses} periods; [transport] max_missed sets how "
                           "many make a lost link")
        return np.full(self.context.n, np.nan)
