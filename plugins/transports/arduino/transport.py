"""The ``serial`` transport: an Arduino UNO on USB serial, as in the paper's section 9
(potentiometers in, PWM magnitude plus a direction bit out), over the protocol of
docs/protocol.md.

Every period ``write(u)`` sends one COMMAND: the controller's torques (eq. 13) become
duties ``u / tau_full`` (the stall torque at the supply voltage, framework/model/actuators/dc_motor.py),
saturated at +-1 -- the paper's controller output "normalized to 5.0 V" plus the
direction pin. Two ways of sampling the potentiometers (``sample``, as the CAN backend's):

- ``reply`` (default): the board answers each COMMAND with one STATE; ``read()`` returns
  the STATE that answered the previous COMMAND, converted to radians by the calibration
  (eq. 12's output y = q), so y_k is about one period old. ``read`` waits for it at most
  until one period has passed since the COMMAND was sent (0.44 ms a round trip at 1 Mbaud,
  3.8 ms at 115200), and no later than the read's deadline (a paced loop's, Pacer.read_by); a
  STATE that arrives late is used by the next read.
- ``poll`` (protocol version 2): ``read()`` sends POLL and waits for the STATE answering it
  (its ``ack`` = the POLL's seq) until ``POLL_WAIT`` periods after the read began, so y_k is
  a fraction of a period old; ``write`` sends COMMAND_QUIET, which the board applies without
  answering. A STATE answering an earlier POLL arrives too late to be this tick's sample: it
  is discarded (``stale_states``).

A read without its STATE is a timeout (counted); when ``max_missed`` (default: the periods in
10 ms, at least two) reads in a row get no valid STATE at all (that many periods of silence)
the link is lost (LinkLost: the loop makes a safe stop and keeps its log). The device
vanishing (an error on read or write) is a lost link at once. A read that gets no STATE
returns NaN positions, which the loop predicts from the estimate.

Clock: a real board runs on the wall clock (``realtime``). An emulated one runs in
``lockstep`` by default (framework/core/clock.py): it advances one control period per COMMAND,
and each read waits for its STATE -- or until the board has served every byte sent and
every byte it answered has arrived, when no STATE is coming (a corrupt frame, a muted
board: a missing sample at once) -- with no deadline but the liveness timeout. The bytes
are the same; only the waiting changes.

Measurement time: ``t = k T`` for the k-th read since activation, stamped by the base class
(this backend's hooks are ``on_read`` and ``on_write``) -- the loop's own schedule (the
Pacer starts tick k at t0 + k T and the reference is sampled at k T), so it is monotonic
whatever the board's clock does. The positions are older than that: in
``reply`` sampling the STATE was assembled when the previous COMMAND was applied, about one
period earlier; in ``poll`` sampling when the POLL arrived, a fraction of a millisecond
after the read began. The board's clock is kept, unwrapped, in ``board_status.time_s``.

``emulate = "python"`` starts a :class:`PythonBoard` on a pty (``"simavr"``: the real
firmware on simavr, simavr_board.py), coupled to (a copy of) the scenario's plant, in a
process of its own (board_process.py), and opens that pty: the same bytes, termios and
pyserial as a real board, and this process holds its interpreter alone. Its measurements
also carry the plant's true state (shared memory: in real time the newest physics step,
carried forward to the read with its velocity; in lockstep the STATE's sample), for the
run's metrics only. ``start_emulator()`` is that board, with this transport's calibration,
motor, baud and clock (``biped-adrc emulate`` starts one on its own).
"""

from __future__ import annotations

import errno
import select
import time
from pathlib import Path

import numpy as np
import serial

from biped_adrc.api import (DEVICE, LIVENESS_TIMEOUT_S, Clock, LinkLost, Measurement, Transport, TransportError,
                            build_params, missed_limit)
from biped_adrc.model.actuators.dc_motor import DCMotor, DCMotorParams  # beyond the API: duty = u / stall torque

from . import protocol
from .board_process import BoardProcess
from .board_status import BoardStatus
from .calibration import ADC_MAX, Calibration
from .params import SerialParams
from .protocol import (COMMAND, COMMAND_QUIET, FLAG_WATCHDOG, HELLO, HELLO_ACK, JOINTS, OLDEST_VERSION, POLL, STATE,
                       VERSION, StreamDecoder, encode)

HELLO_EVERY = 0.1           # s between HELLOs during the handshake (docs/protocol.md)
KNOWN_FLAGS = 0x0F
POLL_WAIT = 0.8             # 'poll': a read waits this many periods for the STATE answering its POLL


def _open_error(port: str, exc: Exception) -> TransportError:
    """One line naming the port and what to do."""
    code = exc.errno if isinstance(getattr(exc, "errno", None), int) else None
    if code is None and exc.args and isinstance(exc.args[0], int):
        code = exc.args[0]
    if code in (errno.ENOENT, errno.ENODEV, errno.ENXIO):
        what = "no such device; plug the board in, or name its port (ls /dev/ttyACM* /dev/ttyUSB*)"
    elif code in (errno.EACCES, errno.EPERM):
        what = "permission denied; add your user to the 'dialout' group and log in again"
    elif code in (errno.EBUSY, errno.EAGAIN, errno.EWOULDBLOCK):
        what = "busy: another program (a serial monitor, another run) has it open; close that first"
    else:
        what = f"cannot be opened ({exc})"
    return TransportError(f"serial port {port}: {what}")


class SerialTransport(Transport):
    """The Arduino board of docs/protocol.md, a real one or an emulated one."""

    Params = SerialParams
    kind = DEVICE

    @classmethod
    def needs_plant(cls, params: SerialParams) -> bool:
        return bool(params.emulate)

    def allowed_clocks(self) -> tuple[Clock, ...]:
        return (Clock.LOCKSTEP, Clock.REALTIME) if self.params.emulate else (Clock.REALTIME,)

    def clock_note(self) -> str:
        return ("an emulated board runs in lockstep or in real time" if self.params.emulate
                else f"a board on {self.params.port} runs on the wall clock")

    def __init__(self, params: SerialParams, context, plant=None):
        super().__init__(params, context, plant)
        if context.m != JOINTS:
            raise TransportError(f"the serial board drives {JOINTS} joints; this scenario actuates {context.m} "
                                 "coordinates (the Brat on a stand: robot.torso = \"supported\")")
        joints = tuple(context.nominal.names[i] for i in context.actuated)
        path = Path(params.calibration) if params.calibration else None
        if path is not None and not path.is_absolute() and context.base_dir is not None:
            path = Path(context.base_dir) / path
        self.calibration = Calibration.load(path, joints)
        self.motor = DCMotor(build_params(DCMotorParams, params.motor, "[transport.motor]"))
        self.full_scale = self.motor.full_scale_torque       # duty 1 = the stall torque
        self.port_name = params.port
        self.board = None                                      # the PythonBoard when emulating (kept after the run)
        self.board_status = BoardStatus()
        self.max_missed = missed_limit(params.max_missed, context.period)
        self.last_duty: tuple[int, ...] = (0,) * JOINTS
        self.stopped_at: float | None = None                   # clock time of the first safe stop
        self.lost_at: float | None = None                      # clock time LinkLost was raised
        self._port: serial.Serial | None = None
        self._clock = time.perf_counter
        self._bytes_sent = self._bytes_received = 0
        self._reset_session()

    def _reset_session(self) -> None:
        self._decoder = StreamDecoder()
        self._rejected0 = self._overflows0 = 0
        self._semantic_rejects = 0
        self._seq = 0
        self._await_seq = -1                   # the STATE awaited answers this COMMAND or POLL
        self._await_time = 0.0
        self._answered = False
        self._fresh = False
        self._state = None
        self._hello_ack = None
        self._misses = 0
        self._dead = False
        self._stopped = False
        self.stale_states = 0                  # 'poll': STATEs answering an earlier POLL, discarded

    # --- lifecycle --------------------------------------------------------------------------
    def on_configure(self) -> None:
        frames = (POLL, STATE, COMMAND_QUIET) if self.params.sample == "poll" else (COMMAND, STATE)
        exchange = sum(protocol.wire_length(f) for f in frames) * 10 / self.params.baud
        if exchange >= self.period:
            what = "POLL/STATE/COMMAND_QUIET" if self.params.sample == "poll" else "COMMAND/STATE"
            raise TransportError(f"a {what} exchange takes {exchange * 1e3:.2f} ms at {self.params.baud} baud, "
                                 f"more than the control period of {self.period * 1e3:g} ms; use baud = 1000000 "
                                 "or a longer control_period")
        self._bytes_sent = self._bytes_received = 0
        try:
            if self.params.emulate:
                self.board = self.start_emulator()
                self.port_name = self.board.slave_path
            self._port = self._open(self.port_name)
        except BaseException:
            self._release()
            raise

    def start_emulator(self) -> BoardProcess:
        """The board of ``emulate`` ('python' or 'simavr', in a process of its own) on this
        transport's plant, with its calibration, motor and baud, on its clock; its pty is
        ``slave_path``. The firmware and the harness are built first, so that a missing tool
        is the usual one-line error."""
        if not self.params.emulate or self.plant is None:
            raise TransportError("start_emulator needs emulate = \"python\" or \"simavr\" and the scenario's plant")
        period = self.period if self.clock is Clock.LOCKSTEP else None
        extra = {}
        if self.params.emulate == "simavr":
            from .simavr_board import build_firmware, build_harness
            extra = {"firmware_elf": str(build_firmware(self.params.baud)), "harness": str(build_harness())}
        return BoardProcess(self.params.emulate, self.plant, self.calibration, self.motor, self.params.baud,
                            period=period, **extra)

    def _open(self, port: str) -> serial.Serial:
        try:
            # A write returns at once unless the driver's buffer is full; pyserial counts its
            # timeout from before the write, so a short one fires whenever the process is
            # descheduled. Non-blocking writes (0) spin forever in pyserial on a full buffer.
            return serial.Serial(port=port, baudrate=self.params.baud, timeout=0,
                                 write_timeout=max(10 * self.period, 0.1), exclusive=True)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise _open_error(port, exc) from None

    def on_activate(self) -> None:
        self._reset_session()
        self.stopped_at = self.lost_at = None
        self.board_status = BoardStatus()
        try:
            self._handshake()
            self._rejected0, self._overflows0 = self._decoder.rejected, self._decoder.overflows
            self._send_command((0,) * JOINTS)
            self._settle(self.answer_by(self._clock() + self.params.hello_timeout, None))
            if not self._answered:
                raise TransportError(f"the board on {self.port_name} answered HELLO but no COMMAND within "
                                     f"{self.params.hello_timeout:g} s; check its firmware")
        except LinkLost as exc:
            self._release()
            raise TransportError(f"serial port {self.port_name}: {exc}") from None
        except BaseException:
            self._release()
            raise

    def _handshake(self) -> None:
        """docs/protocol.md, session step 1: HELLO every 100 ms until a HELLO_ACK, every other
        byte discarded (an UNO runs its bootloader for a while after the port resets it)."""
        lockstep = self.clock is Clock.LOCKSTEP
        tries = 1 if lockstep else max(1, int(round(self.params.hello_timeout / HELLO_EVERY)))
        received = 0
        for _ in range(tries):
            self._write(encode(self._next_seq(), HELLO, VERSION))
            if lockstep:
                self._await()
            deadline = self._clock() + HELLO_EVERY
            while self._hello_ack is None:
                data = self._read_now()
                received += len(data)
                if data:
                    self._take(data)
                    continue
                remaining = deadline - self._clock()
                if remaining <= 0:
                    break
                select.select([self._port.fileno()], [], [], remaining)
            ack = self._hello_ack
            if ack is None:
                continue
            version, major, minor, joints, time_us = ack.fields
            if not OLDEST_VERSION <= version <= VERSION:
                raise TransportError(f"the board on {self.port_name} speaks protocol version {version}, this host "
                                     f"versions {OLDEST_VERSION} to {VERSION}; flash the firmware of this release "
                                     "(plugins/transports/arduino/firmware)")
            if version < 2 and self.params.sample == "poll":
                raise TransportError(f"the board on {self.port_name} speaks protocol version {version}, which has no "
                                     "POLL: use sample = \"reply\" or flash the firmware of this release "
                                     "(plugins/transports/arduino/firmware)")
            if joints != JOINTS:
                raise TransportError(f"the board on {self.port_name} reports {joints} joints, the protocol has {JOINTS}")
            self.board_status.version, self.board_status.firmware = version, f"{major}.{minor}"
            self.board_status.time_us = time_us
            return
        hint = (f"received {received} bytes but no valid frame: is the baud rate ({self.params.baud}) the firmware's?"
                if received else "nothing received: is the biped-adrc firmware flashed?")
        raise TransportError(f"no HELLO_ACK from {self.port_name} after {tries} HELLOs in "
                             f"{self.params.hello_timeout:g} s; {hint}")

    def on_deactivate(self) -> None:
        self.on_safe_stop()

    def on_cleanup(self) -> None:
        self._release()

    def on_safe_stop(self) -> None:
        """A zero COMMAND (once, until the next write), and a short wait for its STATE: then
        the board has applied it."""
        if self.stopped_at is None:
            self.stopped_at = self._clock()
        if self._port is not None and self._port.is_open and not self._dead and not self._stopped:
            try:
                self._send_command((0,) * JOINTS)
                self._stopped = True
                self._settle(self.answer_by(self._clock() + 2 * self.period, None))
            except LinkLost:
                pass

    def _release(self) -> None:
        port, self._port = self._port, None
        if port is not None:
            try:
                port.close()
            except Exception:
                pass
        if self.board is not None:
            self.board.stop()                      # idempotent; kept for inspection after the run

    # --- data ---------------------------------------------------------------------------------
    def on_read(self, t: float, deadline: float | None) -> Measurement:
        now = self._clock()
        if self.params.sample == "poll":
            self._take(self._read_now())             # what arrived since: late answers, discarded
            seq = self._next_seq()
            self._write(encode(seq, POLL))
            self._expect(seq)
            until = now + POLL_WAIT * self.period
        else:
            until = self._await_time + self.period
        self._settle(self.answer_by(until, deadline))
        if self._answered or self._fresh:
            if not self._answered:
                self.counters.timeouts += 1          # late: the STATE of an earlier COMMAND
            self._misses = 0
            q = self.calibration.to_radians(self._state.fields[:JOINTS])
        else:
            q = self._missed_state()
        self._fresh = False
        if self.board is not None:
            true_q, true_v = self.board.truth()
            return Measurement(t, q, true_q, true_v)
        return Measurement(t, q)

    def on_write(self, u: np.ndarray) -> None:
        u = np.asarray(u, dtype=float)
        if u.shape != (JOINTS,):
            raise ValueError(f"write needs {JOINTS} torques, got shape {u.shape}")
        self._send_command(protocol.duties(u / self.full_scale),     # NaN -> 0, saturated at +-1
                           answered=self.params.sample == "reply")

    def _missed_state(self) -> np.ndarray:
        """A read without a valid STATE: NaN positions, counted; ``max_missed`` in a row are a
        lost link."""
        self.counters.timeouts += 1
        self._misses += 1
        if self._misses >= self.max_missed:
            self.lost_at = self._clock()
            if self.board is not None:
                self.board.raise_ending()
            raise LinkLost(f"no STATE from the board on {self.port_name} for {self._misses} periods "
                           f"({self._misses * self.period * 1e3:g} ms); [transport] max_missed sets how many "
                           "make a lost link")
        return np.full(JOINTS, np.nan)

    # --- bytes ----------------------------------------------------------------------------------
    def _next_seq(self) -> int:
        seq = self._seq
        self._seq = (seq + 1) & 0xFF
        return seq

    def _send_command(self, duty: tuple[int, ...], answered: bool = True) -> None:
        """COMMAND (answered by a STATE, then awaited) or COMMAND_QUIET (not answered)."""
        seq = self._next_seq()
        self._write(encode(seq, COMMAND if answered else COMMAND_QUIET, *duty))
        if answered:
            self._expect(seq)
        self._stopped = False
        self.last_duty = duty

    def _expect(self, seq: int) -> None:
        self._await_seq, self._await_time = seq, self._clock()
        self._answered = False

    def _lost(self, why: str) -> LinkLost:
        """The device is gone: nothing more is sent to it (not even the safe stop's COMMAND)."""
        self._dead = True
        self.lost_at = self._clock()
        return LinkLost(f"serial device {self.port_name} {why}")

    def _write(self, wire: bytes) -> None:
        try:
            self._port.write(wire)
            self._bytes_sent += len(wire)
        except serial.SerialTimeoutException:
            raise self._lost("takes no data (write timeout)") from None
        except (serial.SerialException, OSError) as exc:
            raise self._lost(f"vanished ({exc})") from None
        self.counters.frames_sent += 1

    def _read_now(self) -> bytes:
        try:
            data = self._port.read(4096)              # timeout = 0: what has arrived, at once
        except (serial.SerialException, OSError) as exc:
            raise self._lost(f"vanished ({exc})") from None
        self._bytes_received += len(data)
        return data

    def _settle(self, deadline: float | None) -> None:
        """Wait for the STATE awaited until ``deadline``; None (lockstep): until it is in or
        no answer is coming (``_await``)."""
        if deadline is None:
            self._await()
        else:
            self._pump(deadline)

    def _await(self) -> None:
        """Lockstep: take what arrives until the emulated board has finished with every byte
        sent (its tick included: its true state is then the tick's) and every byte it answered
        is in (emulator_process.Truth): nothing more is coming. A board silent for
        LIVENESS_TIMEOUT_S is a lost link."""
        fd = self._port.fileno()
        give_up = self._clock() + LIVENESS_TIMEOUT_S
        while True:
            data = self._read_now()
            if data:
                self._take(data)
            consumed, written = self.board.progress()
            if consumed >= self._bytes_sent and self._bytes_received >= written:
                return
            self.board.raise_ending()
            if not self.board.alive:
                raise self._lost(f"is gone: its emulator process ended (exit code {self.board.process.poll()})")
            if self._clock() > give_up:
                raise LinkLost(f"the emulated board on {self.port_name} has not answered for "
                               f"{LIVENESS_TIMEOUT_S:g} s (lockstep)")
            if not data:
                select.select([fd], [], [], 0.002)

    def _pump(self, deadline: float) -> None:
        """Take what arrives until the STATE awaited (answering the last COMMAND or POLL) is
        in, or ``deadline``."""
        fd = self._port.fileno()
        while True:
            data = self._read_now()
            if data:
                self._take(data)
            if self._answered:
                return
            remaining = deadline - self._clock()
            if remaining <= 0:
                return
            if not data:
                select.select([fd], [], [], remaining)

    def _take(self, data: bytes) -> None:
        for frame in self._decoder.feed(data):
            if frame.type == STATE:
                adc, flags = frame.fields[:JOINTS], frame.fields[JOINTS + 1]
                if max(adc) > ADC_MAX or flags & ~KNOWN_FLAGS:
                    self._semantic_rejects += 1       # passed the CRC, yet impossible: corrupt
                    continue
                self.counters.frames_received += 1
                self._state_arrived(frame)
            elif frame.type == HELLO_ACK:
                self.counters.frames_received += 1
                self._hello_ack = frame
            # a HELLO or COMMAND (an echo of our own frames) is not for us: ignored
        self.counters.crc_errors = self._decoder.rejected - self._rejected0 + self._semantic_rejects
        self.counters.overruns = self._decoder.overflows - self._overflows0

    def _state_arrived(self, frame) -> None:
        *_, time_us, flags, crc_errors, ack = frame.fields
        s = self.board_status
        s.time_s += ((time_us - s.time_us) & 0xFFFFFFFF) * 1e-6     # time_us starts at the HELLO_ACK's
        s.time_us, s.flags, s.crc_errors = time_us, flags, crc_errors
        s.flags_seen |= flags
        if flags & FLAG_WATCHDOG:
            s.watchdog_trips += 1
        if ack != self._await_seq and self.params.sample == "poll":
            self.stale_states += 1                # answers an earlier POLL: not this tick's sample
            return
        self._state = frame
        self._fresh = True
        if ack == self._await_seq:
            self._answered = True
