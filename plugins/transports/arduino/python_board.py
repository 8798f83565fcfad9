"""The board of docs/protocol.md in Python, behind a real pty.

It behaves as the firmware does (firmware/main.c): HELLO -> HELLO_ACK; COMMAND -> clamp
each duty to +-1000, write the outputs (8-bit PWM, OCR = |d| * 255 / 1000, direction =
d < 0), answer STATE with the latest potentiometer counts; COMMAND_QUIET -> the same, not
answered; POLL -> a STATE at once (protocol version 2); frames that fail COBS, type,
length or CRC are counted (``crc_errors``, flag CRC_ERROR); a frame longer than any valid
one is dropped up to the next delimiter (flag OVERFLOW, bounded memory); 50 ms without a
valid COMMAND of either kind zero the outputs (flag WATCHDOG; IDLE while the outputs are
zero for want of a COMMAND -- a STATE answering a COMMAND is assembled after the COMMAND is
applied, so only a STATE answering a POLL can carry IDLE).

Behind it is the simulated Brat (BoardPlant: plant + calibration + DC motor), advanced in
1-ms physics steps up to the wall clock with the duty that is applied at the time. It is
stepped on demand -- up to the time of each COMMAND before it is applied, of a watchdog
trip, of a look at its truth, and every 20 ms otherwise -- which gives the trajectory of
stepping every millisecond (the duty only changes at those events) with far fewer thread
wake-ups. A STATE reads the counts of the plant at the last step (at most 1 ms old; the
firmware's ADC sweep is at most 0.63 ms old). The UART's byte time (10 bits a byte, 8N1)
is kept in both directions: a COMMAND takes effect when its last byte would have arrived,
and its STATE reaches the host when its own last byte would have left.

In lockstep (``period`` given: the ``serial`` transport's ``clock = "lockstep"``) nothing
follows the wall clock: the board's time is virtual and advances by exactly one control
period per COMMAND (either kind). Tick c spans [c T, (c+1) T) from the first COMMAND; a
frame arrives at max(tick start, the end of the previous frame, the end of the last
answer, which the host waits for) plus its own byte time, the plant is stepped (1 ms
steps) to that instant, the frame is handled, and an answer is written to the pty at once.
A COMMAND ends the tick: the plant is stepped to its end and its state there published as
the true state (the host's tick k is the board's tick k+1 -- the first COMMAND is the
activation's --, so a STATE is one period old and a command acts in the tick it was
computed for, as on the wall clock). A POLL or HELLO is answered within the tick; a piece
that fails its CRC ends it as the COMMAND it probably was. Before the first COMMAND the
plant waits on its stand. The bytes consumed and written are counted (``on_served``) so
that the host knows when the board is done (emulator_process.Truth).

``BoardProcess("python", ...)`` (the ``serial`` transport's ``emulate = "python"``) runs it in
a process of its own (board_process.py): in real time it steps its plant every millisecond
and publishes the true state after each step. The tests that inject faults hold one in
their own process.

Fault injection for tests: ``tamper_rx`` / ``tamper_tx`` (bytes -> bytes, e.g. a
:class:`FrameTamper`) on what the board receives / sends, ``answering = False`` (the board
keeps working but sends nothing), :meth:`vanish` (the pty is closed: the device is gone).
"""

from __future__ import annotations

import os
import random
import select
import sys
import threading
import time
import tty
from collections import deque
from typing import Callable

import numpy as np

from biped_adrc.core.realtime import fine_timer_slack  # beyond the API: the board waits as the paced loop does
from biped_adrc.model.actuators.dc_motor import DCMotor, DCMotorParams  # beyond the API: the motors the duties drive

from .board_model import BoardPlant
from .calibration import Calibration
from .protocol import (COMMAND, COMMAND_QUIET, DUTY_FULL, FLAG_CRC_ERROR, FLAG_IDLE, FLAG_OVERFLOW, FLAG_WATCHDOG,
                       HELLO, HELLO_ACK, JOINTS, POLL, STATE, VERSION, StreamDecoder, encode)

BITS_PER_BYTE = 10          # 8N1: start, 8 data, stop
FW_MAJOR, FW_MINOR = 1, 2   # the firmware release this emulates
WATCHDOG_S = 0.05
IDLE_TICK_S = 0.02          # the plant is stepped on demand; at least this often when nothing happens
# The board thread shares the interpreter with the control loop: a thread that wants the GIL
# waits up to the switch interval (5 ms by default) for the one holding it, longer than a
# control period. While a board runs, the interval is this (restored when the last one stops).
SWITCH_INTERVAL_S = 2e-4
_running_boards = 0
_switch_interval_before = None
_switch_lock = threading.Lock()


def _board_started() -> None:
    global _running_boards, _switch_interval_before
    with _switch_lock:
        if _running_boards == 0:
            _switch_interval_before = sys.getswitchinterval()
            sys.setswitchinterval(min(_switch_interval_before, SWITCH_INTERVAL_S))
        _running_boards += 1


def _board_stopped() -> None:
    global _running_boards
    with _switch_lock:
        _running_boards -= 1
        if _running_boards == 0 and _switch_interval_before is not None:
            sys.setswitchinterval(_switch_interval_before)


class FrameTamper:
    """One fault in every ``every``-th frame of a byte stream (frames end at 0x00), at a
    random position before the delimiter: ``corrupt`` (xor a random non-zero mask into one
    byte), ``drop`` (delete a byte), ``insert`` (insert a random byte) or ``mixed`` (one of
    the three at random). Each fault loses exactly that one frame; the delimiter is never
    touched, so the next frame survives. Works on any chunking of the stream."""

    MODES = ("corrupt", "drop", "insert", "mixed")

    def __init__(self, mode: str = "mixed", every: int = 5, frame_len: int = 26, first: int = 1, seed: int = 0):
        if mode not in self.MODES:
            raise ValueError(f"mode '{mode}' is not one of {', '.join(self.MODES)}")
        self.mode, self.every, self.frame_len, self.first = mode, every, frame_len, first
        self._rng = random.Random(seed)
        self._frame = 0
        self._pos = 0
        self._target: int | None = None
        self.hits = 0

    def __call__(self, chunk: bytes) -> bytes:
        out = bytearray()
        for b in chunk:
            if self._pos == 0:
                k = self._frame - self.first
                self._target = self._rng.randrange(self.frame_len - 1) if k >= 0 and k % self.every == 0 else None
            if self._pos == self._target and b != 0:
                self.hits += 1
                mode = self._rng.choice(self.MODES[:3]) if self.mode == "mixed" else self.mode
                if mode == "corrupt":
                    out.append(b ^ self._rng.randrange(1, 256))
                elif mode == "insert":
                    out += bytes((self._rng.randrange(256), b))
            else:
                out.append(b)
            self._pos += 1
            if b == 0:
                self._frame += 1
                self._pos = 0
        return bytes(out)


class PythonBoard:
    """The emulated UNO: a thread serving the master side of a pty; the host opens
    :attr:`slave_path` with pyserial."""

    def __init__(self, board: BoardPlant, baud: int = 1_000_000, *, version: int = VERSION,
                 watchdog: float = WATCHDOG_S, history: int = 100_000, clock: Callable[[], float] = time.perf_counter,
                 idle_tick: float = IDLE_TICK_S, on_state: Callable[[float, np.ndarray, np.ndarray], None] | None = None,
                 period: float | None = None, on_served: Callable[[int, int], None] | None = None):
        """``period``: run in lockstep with a host of this control period (module docstring);
        None: in real time on ``clock``. ``on_state(t, q, v)``: after each physics step (real
        time) or at each STATE's sample (lockstep). ``on_served(consumed, written)``: lockstep's
        count of the host's bytes finished with and of the bytes answered."""
        if len(board.duty) != JOINTS:
            raise ValueError(f"the board drives {JOINTS} joints, the plant has {len(board.duty)}")
        if period is not None and not period > 0:
            raise ValueError(f"period must be positive, got {period}")
        self.board = board
        self.period = period
        self.lockstep = period is not None
        self.on_served = on_served
        self.baud = baud
        self.byte_time = BITS_PER_BYTE / baud
        self.version = version
        self.watchdog = watchdog
        self.idle_tick = idle_tick
        self.on_state = on_state                # called with (wall time, q, v) after each physics step
        self._clock = clock
        self.master, self._slave = os.openpty()
        tty.setraw(self._slave)
        os.set_blocking(self.master, False)
        self.slave_path = os.ttyname(self._slave)
        self._wake_r, self._wake_w = os.pipe()
        self.lock = threading.Lock()            # guards the plant (the host may read its truth)
        self.decoder = StreamDecoder()
        # firmware state
        self._tx_seq = 0
        self._flags = 0
        self._foreign = 0                       # valid frames of a type the host never sends
        self._idle = True
        self._last_command = 0.0
        self.outputs = np.zeros(JOINTS)         # applied duty, -1..1 (PWM level with its sign)
        self.ocr = np.zeros(JOINTS, dtype=int)
        self.direction = np.zeros(JOINTS, dtype=bool)
        # fault injection
        self.tamper_rx: Callable[[bytes], bytes] | None = None
        self.tamper_tx: Callable[[bytes], bytes] | None = None
        self.answering = True
        # what happened
        self.received: deque = deque(maxlen=history)   # (time, seq, duties as received) per valid COMMAND (either kind)
        self.polls: deque = deque(maxlen=history)      # (time, seq) per valid POLL
        self.sent: deque = deque(maxlen=history)       # (time, type, fields) per frame sent, before tampering
        self.frames_sent = 0
        self.watchdog_trips = 0
        self.max_abs_output = 0.0
        self.physics_steps = 0
        self.tx_dropped = 0
        self.vanished_at: float | None = None
        self.error: BaseException | None = None
        self._tx: deque = deque()               # (time the last byte is out, bytes)
        self._rx_free = self._tx_free = 0.0
        # lockstep: virtual time; the tick the next frame falls in; the plant frozen until released
        self._tick_start = 0.0
        self._ticks = 0
        self._released = not self.lockstep
        self._written = 0
        self.consumed = self.answered = 0       # lockstep: the host's bytes finished with, bytes answered
        if self.lockstep:
            self._clock = lambda: 0.0
        self._t0 = self._clock()
        self._next_step = self._t0 + board.physics_dt
        self._stop = False
        self._vanish_request = False
        self._vanished = threading.Event()
        self._closed = False
        self._thread: threading.Thread | None = None

    # --- life -----------------------------------------------------------------------------
    def start(self) -> "PythonBoard":
        self._t0 = self._clock()
        self._next_step = self._t0 + self.board.physics_dt
        run = self._run_lockstep if self.lockstep else self._run
        self._thread = threading.Thread(target=run, name="python-board", daemon=True)
        _board_started()
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop the thread and close the pty. Idempotent."""
        if self._stop:
            return
        self._stop = True
        self._wake()
        if self._thread is not None:
            if self._thread is not threading.current_thread():
                self._thread.join(timeout=2.0)
            _board_stopped()
        self._close_pty()
        for fd in (self._wake_r, self._wake_w):
            try:
                os.close(fd)
            except OSError:
                pass
        self._wake_r = self._wake_w = -1

    def __enter__(self) -> "PythonBoard":
        return self.start() if self._thread is None else self

    def __exit__(self, *exc) -> None:
        self.stop()

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def vanish(self) -> float:
        """Close the pty as an unplugged board would vanish; returns the clock time it happened."""
        if self.running:
            self._vanish_request = True
            self._wake()
            self._vanished.wait(2.0)
        else:
            self._close_pty()
            self.vanished_at = self._clock()
        return self.vanished_at

    def truth(self) -> tuple[np.ndarray, np.ndarray]:
        """The plant's true joint positions and velocities now (for run metrics)."""
        with self.lock:
            if not self._closed and not self.lockstep:
                self._advance(self._clock())
            return self.board.plant.q, self.board.plant.v

    @property
    def crc_errors(self) -> int:
        """Corrupt frames since reset (what the STATE reports, before its 16-bit wrap)."""
        return self.decoder.rejected + self._foreign

    def time_us(self, now: float | None = None) -> int:
        return int(((self._clock() if now is None else now) - self._t0) * 1e6) & 0xFFFFFFFF

    # --- the board's main loop ---------------------------------------------------------------
    def _wake(self) -> None:
        try:
            os.write(self._wake_w, b"x")
        except OSError:
            pass

    def _close_pty(self) -> None:
        if not self._closed:
            self._closed = True
            for fd in (self.master, self._slave):
                try:
                    os.close(fd)
                except OSError:
                    pass

    def _vanish_now(self) -> None:
        self._close_pty()
        self.vanished_at = self._clock()
        self._vanished.set()

    def _run(self) -> None:
        fine_timer_slack()                        # else every select() below wakes up to 50 us late
        try:
            while not self._stop:
                if self._vanish_request:
                    self._vanish_now()
                    return
                now = self._clock()
                due = now + self.idle_tick
                if self._tx:
                    due = min(due, self._tx[0][0])
                if not self._idle:
                    due = min(due, self._last_command + self.watchdog + 1e-5)
                ready, _, _ = select.select([self.master, self._wake_r], [], [], max(0.0, due - now))
                now = self._clock()
                if self._wake_r in ready:
                    os.read(self._wake_r, 64)
                self._check_watchdog(now)
                if self.master in ready:
                    self._read_pty(now)
                with self.lock:
                    self._advance(now)
                while self._tx and self._tx[0][0] <= now:
                    self._write_pty(self._tx.popleft()[1])
            self._read_pty(self._clock())         # the host's last bytes (its zero COMMAND at close)
        except BaseException as exc:              # the plant diverged, or a bug: the board goes silent
            self.error = exc
            self._vanished.set()

    def _run_lockstep(self) -> None:
        """Serve the host frame by frame on the virtual clock (module docstring)."""
        try:
            while not self._stop:
                if self._vanish_request:
                    self._vanish_now()
                    return
                ready, _, _ = select.select([self.master, self._wake_r], [], [], 0.5)
                if self._wake_r in ready:
                    os.read(self._wake_r, 64)
                if self.master not in ready:
                    continue
                try:
                    data = os.read(self.master, 4096)
                except (BlockingIOError, InterruptedError, OSError):
                    continue
                if not data:
                    continue
                taken = len(data)
                if self.tamper_rx is not None:
                    data = self.tamper_rx(data)
                self._receive(data, None)
                written, self._written = self._written, 0
                self.answered += written
                self.consumed += taken
                if self.on_served is not None:
                    self.on_served(taken, written)
        except BaseException as exc:              # the plant diverged, or a bug: the board goes silent
            self.error = exc
            self._vanished.set()

    def _end_tick(self) -> None:
        """Lockstep: the plant to the end of the tick, and its state there published as the true
        state of the host's next tick (the host's tick k is the board's [kT, (k+1)T) shifted by
        one period: its sample is one period old, its command acts in the tick it was computed
        for, as on the wall clock)."""
        self._ticks += 1
        end = self._ticks * self.period
        self._check_watchdog(end)
        with self.lock:
            self._advance(end)
            if self.on_state is not None:
                self.on_state(end, self.board.plant.q, self.board.plant.v)
        self._tick_start = end

    def _read_pty(self, now: float) -> None:
        try:
            data = os.read(self.master, 4096)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:                    # EIO: no slave side open (cannot happen while we hold it)
            return
        if not data:
            return
        if self.tamper_rx is not None:
            data = self.tamper_rx(data)
        start = max(now, self._rx_free)
        self._rx_free = start + len(data) * self.byte_time
        self._receive(data, start)

    def _write_pty(self, data: bytes) -> None:
        try:
            os.write(self.master, data)
        except (BlockingIOError, InterruptedError):
            self.tx_dropped += 1          # nobody reads the port: the bytes are lost, as on a UART
        except OSError:
            self.tx_dropped += 1

    def _advance(self, t: float) -> None:
        """Physics up to time t in 1-ms steps with the outputs applied now (caller holds the
        lock). The outputs only change at events (a COMMAND, the watchdog), and the plant is
        brought up to an event's time before it, so stepping on demand gives the same
        trajectory as stepping every millisecond."""
        if not self._released:            # lockstep, before the first COMMAND: on its stand
            return
        dt = self.board.physics_dt
        if not self.lockstep and t - self._next_step > 1.0:     # the process was stopped for a second: do not replay it
            self._next_step = t
        stepped = False
        t += 1e-9                         # tick ends are whole physics steps: no step lost to rounding
        while self._next_step <= t:
            self.board.step(self.outputs, dt)
            self.physics_steps += 1
            self._next_step += dt
            stepped = True
        if stepped and self.on_state is not None and not self.lockstep:
            self.on_state(self._next_step - dt, self.board.plant.q, self.board.plant.v)

    def _check_watchdog(self, now: float) -> None:
        if not self._idle and now - self._last_command > self.watchdog:
            with self.lock:
                self._advance(self._last_command + self.watchdog)
                self._set_outputs((0,) * JOINTS)
            self._idle = True
            self._flags |= FLAG_WATCHDOG
            self.watchdog_trips += 1

    # --- frames -------------------------------------------------------------------------------
    def _receive(self, data: bytes, start: float | None) -> None:
        """Bytes that the UART starts delivering at ``start``, one byte time each (lockstep,
        ``start`` None: each piece at its virtual arrival). One delimited piece at a time,
        handled when its last byte is in, so flags follow the order of the bytes as in the
        firmware's byte-by-byte assembly. (Handled now, as of that time: the plant is stepped
        ahead by at most a frame's byte time.)"""
        i = 0
        while i < len(data):
            end = data.find(b"\x00", i)
            end = len(data) if end < 0 else end + 1
            piece = data[i:end]
            if start is None:
                begin = max(self._tick_start, self._rx_free, self._tx_free) if self._released else 0.0
                arrival = begin + len(piece) * self.byte_time
                self._rx_free = arrival
            else:
                arrival = start + end * self.byte_time
            rejected, overflows = self.decoder.rejected, self.decoder.overflows
            frames = self.decoder.feed(piece)
            if self.decoder.overflows != overflows:
                self._flags |= FLAG_OVERFLOW
            if self.decoder.rejected != rejected:
                self._flags |= FLAG_CRC_ERROR
            if start is None:
                self._check_watchdog(arrival)
            for frame in frames:
                self._handle(frame, arrival)
            if start is None and self._released and piece.endswith(b"\x00") and (
                    not frames or frames[-1].type in (COMMAND, COMMAND_QUIET)):
                self._end_tick()                         # a COMMAND (or what probably was one) ends the tick
            i = end

    def _handle(self, frame, t: float) -> None:
        known = (HELLO, COMMAND) if self.version < 2 else (HELLO, COMMAND, COMMAND_QUIET, POLL)
        if frame.type not in known:         # a valid frame the host never sends: rejected
            self._foreign += 1
            self._flags |= FLAG_CRC_ERROR
        elif frame.type == HELLO:
            self._send(t, HELLO_ACK, self.version, FW_MAJOR, FW_MINOR, JOINTS, self.time_us(t))
        elif frame.type in (COMMAND, COMMAND_QUIET):
            self.received.append((t, frame.seq, frame.fields))
            if not self._released:                # lockstep: the first COMMAND releases the plant at t = 0
                self._released = True
                self._rx_free = t
            with self.lock:
                self._advance(t)
                self._set_outputs(frame.fields)
                counts = self.board.adc_counts()
            self._last_command = t
            self._idle = False
            if frame.type == COMMAND:
                self._send_state(t, frame.seq, counts)
        elif frame.type == POLL:
            self.polls.append((t, frame.seq))
            with self.lock:
                self._advance(t)
                counts = self.board.adc_counts()
            self._send_state(t, frame.seq, counts)

    def _set_outputs(self, duties) -> None:
        d = np.clip(np.asarray(duties, dtype=int), -DUTY_FULL, DUTY_FULL)
        self.ocr = np.abs(d) * 255 // DUTY_FULL                 # integer arithmetic, as in C
        self.direction = d < 0
        self.outputs = np.where(self.direction, -1.0, 1.0) * self.ocr / 255.0
        self.max_abs_output = max(self.max_abs_output, float(np.max(np.abs(self.outputs))))

    def _send_state(self, now: float, ack: int, counts) -> None:
        flags = self._flags | (FLAG_IDLE if self._idle else 0)
        self._flags = 0
        self._send(now, STATE, *(int(c) for c in counts), self.time_us(now), flags, self.crc_errors & 0xFFFF, ack)

    def _send(self, now: float, ftype: int, *fields) -> None:
        if not self.answering:
            return
        wire = encode(self._tx_seq, ftype, *fields)
        self._tx_seq = (self._tx_seq + 1) & 0xFF
        self.sent.append((now, ftype, fields))
        self.frames_sent += 1
        if self.tamper_tx is not None:
            wire = self.tamper_tx(wire)
        done = max(now, self._tx_free) + len(wire) * self.byte_time
        self._tx_free = done
        if self.lockstep:                         # out at once: nobody waits on the wall clock
            self._write_pty(wire)
            self._written += len(wire)
        else:
            self._tx.append((done, wire))


def serve(plant, truth, calibration: Calibration, motor: DCMotorParams, baud: int, period: float | None = None):
    """In the emulator's process (emulator_process.py): a running board on ``plant``. In real
    time (``period`` None) it steps the plant every physics step (1 ms) and publishes each to
    ``truth``; in lockstep with a host of control period ``period`` it publishes each STATE's
    sample and counts what it served."""
    board = BoardPlant(plant, calibration, DCMotor(motor))
    board_ = PythonBoard(board, baud, idle_tick=board.physics_dt, on_state=truth.publish, period=period,
                         on_served=truth.served).start()
    return board_, {"slave_path": board_.slave_path}
