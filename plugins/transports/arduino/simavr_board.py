"""The real board firmware (firmware/, C for the ATmega328P) on an emulated chip: simavr runs
it at 16 MHz in a small C harness (simavr/harness.c) whose USART0 is a pty, coupled to the
simulated Brat (BoardPlant: plant + calibration + DC motor).

A thread steps the two together, paced to the wall clock: each step sends the harness the
potentiometer counts the plant gives now (BoardPlant.adc_counts()), the harness runs the AVR
for ``step_us`` of simulated time and answers the signed duty it measured on the emulated
PWM and direction pins over that step, and the plant is advanced by the same time with that
duty (BoardPlant.step). Board time and plant time therefore advance together; the wall clock
only sets the pace. The default step is 1024 us, exactly one period of the 977-Hz PWM, so a
step's time-high fraction is the PWM duty itself, whatever the phase of the timers.

In lockstep (``period`` given: the ``serial`` transport's ``clock = "lockstep"``) the wall
clock sets nothing. The harness is gated: a host's bytes reach the USART one whole frame at a
time, when this side releases it, and what the firmware sends reaches the pty when this side
flushes it. Tick c spans [c T, (c+1) T) of AVR time from the first COMMAND. A COMMAND (either
kind) is released at once and the AVR and the plant run to the end of its tick, in steps of
at most ``step_us``, where the plant's state is published as the true state (as the Python
board does: python_board.py); a POLL or HELLO is released and run in PACE_US steps until its
answer is out. An answer is flushed after the step it completed in; each frame finished with
and each byte flushed is counted (emulator_process.Truth). Before the first COMMAND the plant
waits on its stand while the AVR runs. The AVR's cycles, and so the firmware's behaviour,
depend on nothing but the bytes and the plant.

The firmware and the harness are built with make on first use, into
``$XDG_CACHE_HOME/biped-adrc/firmware/`` (``~/.cache/...``, framework/core/build_cache.py), one
folder per version of their sources. Debian/Ubuntu packages: gcc-avr avr-libc binutils-avr (firmware), simavr
libsimavr-dev libelf-dev pkg-config gcc make (harness).
"""

from __future__ import annotations

import shutil
import subprocess
import threading
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from biped_adrc.api import UserError
from biped_adrc.core.build_cache import build_dir, build_lock  # beyond the API: the firmware's build cache
from biped_adrc.model.actuators.dc_motor import DCMotor, DCMotorParams  # beyond the API: the motors the pins drive

from .board_model import BoardPlant
from .calibration import Calibration
from .protocol import COMMAND, COMMAND_QUIET, JOINTS, StreamDecoder

HERE = Path(__file__).resolve().parent
FIRMWARE_DIR = HERE / "firmware"
HARNESS_DIR = HERE / "simavr"
FIRMWARE_PACKAGES = "gcc-avr avr-libc binutils-avr"
HARNESS_PACKAGES = "simavr libsimavr-dev libelf-dev pkg-config gcc make"
STEP_US = 1024                 # one PWM period: 16 MHz / 64 / 256
PACE_US = 128                  # the harness's real-time chunk: the longest a pty byte waits
BEHIND_RESET_S = 0.1           # further behind the wall clock than this: stop trying to catch up


class ToolchainMissing(UserError):
    """avr-gcc, make, a C compiler or simavr's headers are not installed."""


def _build_dir(sources: Path) -> Path:
    """A cache folder per version of the sources (build_cache)."""
    files = [p for p in sorted(sources.iterdir())
             if p.is_file() and (p.suffix in (".c", ".h") or p.name == "Makefile")]
    return build_dir("firmware", sources.name, (p.name.encode() + b"\0" + p.read_bytes() for p in files))


def _need(tool: str, packages: str) -> None:
    if shutil.which(tool) is None:
        raise ToolchainMissing(f"'{tool}' not found: install the Debian/Ubuntu packages {packages}")


def _make(directory: Path, out: Path, *args: str) -> None:
    with build_lock(out):
        proc = subprocess.run(["make", "-s", "-C", str(directory), f"BUILD={out}", *args],
                              capture_output=True, text=True)
    if proc.returncode != 0:
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-5:]
        raise UserError(f"building {directory.name} failed: {' | '.join(tail)}")


def build_firmware(baud: int, out: Path | None = None) -> Path:
    """The firmware ELF for ``baud`` (make BAUD=...), built if missing or stale."""
    _need("make", HARNESS_PACKAGES)
    _need("avr-gcc", FIRMWARE_PACKAGES)
    out = out or _build_dir(FIRMWARE_DIR)
    _make(FIRMWARE_DIR, out, f"BAUD={int(baud)}")
    return out / f"brat_board_{int(baud)}.elf"


def build_harness(out: Path | None = None) -> Path:
    """The simavr harness executable, built if missing or stale."""
    _need("make", HARNESS_PACKAGES)
    _need("cc", HARNESS_PACKAGES)
    have_headers = (subprocess.run(["pkg-config", "--exists", "simavr"]).returncode == 0
                    if shutil.which("pkg-config") else Path("/usr/include/simavr/sim_avr.h").is_file())
    if not have_headers:
        raise ToolchainMissing(f"simavr's headers not found: install the Debian/Ubuntu packages {HARNESS_PACKAGES}")
    out = out or _build_dir(HARNESS_DIR)
    _make(HARNESS_DIR, out)
    return out / "brat_simavr"


@dataclass(frozen=True)
class Step:
    """One harness step: board time at its end (us since reset), the signed duty measured on
    each joint's pins over it, the ADC counts the board was given for it, and the frames the
    firmware has sent since reset."""
    time_us: int
    duty: np.ndarray
    adc: np.ndarray
    frames_out: int = 0


BOOT_LIMIT_US = 200_000        # lockstep: how long the AVR may run to answer a frame before the first COMMAND


class SimavrBoard:
    """The emulated UNO running the real firmware; the host opens :attr:`slave_path`.

    ``paced`` (default): a thread steps board and plant in real time. ``period``: a thread
    serves a host in lockstep (module docstring). Neither: nothing runs until the caller
    steps it by hand -- :meth:`feed` hands the USART the host's next frame, :meth:`step`
    runs AVR and plant, :meth:`flush` writes what the firmware sent to the pty -- so that
    what happens depends on nothing but the calls (the tests' lockstep)."""

    def __init__(self, plant_board: BoardPlant, baud: int, firmware_elf: str | Path | None = None,
                 step_us: int = STEP_US, history: int = 20_000, paced: bool = True,
                 harness: str | Path | None = None, pace_us: int = PACE_US, on_state=None,
                 period: float | None = None, on_served=None):
        """``on_state(t, q, v)``: after each paced step, or in lockstep at each tick's end;
        ``on_served(consumed, written)``: lockstep's count of the bytes finished with and
        answered."""
        if len(plant_board.duty) != JOINTS:
            raise ValueError(f"the board drives {JOINTS} joints, the plant has {len(plant_board.duty)}")
        if step_us < 1:
            raise ValueError(f"step_us must be >= 1, got {step_us}")
        self.board = plant_board
        self.baud = baud
        self.step_us = int(step_us)
        self.firmware = Path(firmware_elf) if firmware_elf else build_firmware(baud)
        if not self.firmware.is_file():
            raise UserError(f"{self.firmware}: firmware ELF not found")
        harness = Path(harness) if harness else build_harness()
        self.pace_us = int(pace_us)
        self.on_state = on_state                     # called with (wall time, q, v) after each step
        self.period_us = None if period is None else int(round(period * 1e6))
        self.on_served = on_served
        self.lock = threading.Lock()                 # guards the plant (the host may read its truth)
        self._io = threading.Lock()                  # one exchange with the harness at a time
        self.steps: deque[Step] = deque(maxlen=history)
        self.error: BaseException | None = None
        self.late_steps = 0                          # steps that ended a step behind the wall clock
        self.sim_s = 0.0                             # board (= plant) time simulated
        self.harness_s = 0.0                         # wall time spent inside the harness
        self._stderr: deque[str] = deque(maxlen=20)
        self._proc = subprocess.Popen([str(harness), str(self.firmware)], stdin=subprocess.PIPE,
                                      stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, bufsize=1)
        threading.Thread(target=self._drain_stderr, name="simavr-stderr", daemon=True).start()
        first = self._proc.stdout.readline()
        if not first.startswith("pty "):
            self._kill()
            raise UserError(f"the simavr harness did not start: {first.strip() or self._last_words()}")
        self.slave_path = first.split(maxsplit=1)[1].strip()
        self._stop = threading.Event()
        self._stopped = False
        self._thread = threading.Thread(target=self._run, name="simavr-board", daemon=True)
        self._t0 = time.perf_counter()
        self._frames_out = 0
        if self.period_us is not None:
            self._exchange("gate 1")
            self._thread = threading.Thread(target=self._lockstep, name="simavr-board", daemon=True)
            self._thread.start()
        elif paced:
            if self.pace_us > 0:
                self._exchange(f"pace {self.pace_us}")
            self._thread.start()
        else:
            self._exchange("gate 1")

    # --- life -----------------------------------------------------------------------------
    @property
    def running(self) -> bool:
        return self._thread.is_alive()

    def stop(self) -> None:
        """Stop stepping, end the harness (its pty goes with it). Idempotent."""
        if self._stopped:
            return
        self._stopped = True
        self._stop.set()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(timeout=5.0)
        try:
            self._proc.stdin.write("quit\n")
            self._proc.stdin.flush()
        except (OSError, ValueError):
            pass
        try:
            self._proc.wait(timeout=2.0)
        except subprocess.TimeoutExpired:
            self._kill()

    def __enter__(self) -> "SimavrBoard":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def _kill(self) -> None:
        self._proc.kill()
        self._proc.wait()

    def _drain_stderr(self) -> None:
        for line in self._proc.stderr:
            self._stderr.append(line.rstrip())

    def _last_words(self) -> str:
        return " | ".join(self._stderr) or f"exit code {self._proc.poll()}"

    # --- what the host may look at ------------------------------------------------------------
    def truth(self) -> tuple[np.ndarray, np.ndarray]:
        """The plant's true joint positions and velocities now (for run metrics)."""
        with self.lock:
            return self.board.plant.q, self.board.plant.v

    def speed(self) -> dict:
        """How fast the emulation runs, as simulated time over wall time: ``simavr_ratio`` with
        the wall time simavr spent running the AVR, ``harness_ratio`` with the wall time of the
        lockstep exchanges (pipes included), ``realtime_ratio`` with the wall time since the
        start (1 when the pacing keeps up with the wall clock)."""
        reply = self._exchange("stats")
        sim_us, run_us = float(reply[1]), float(reply[2])
        wall = time.perf_counter() - self._t0
        nan = float("nan")
        return {"sim_s": self.sim_s, "simavr_ratio": sim_us / run_us if run_us else nan,
                "harness_ratio": self.sim_s / self.harness_s if self.harness_s else nan,
                "realtime_ratio": self.sim_s / wall if wall else nan, "late_steps": self.late_steps}

    # --- stepping ------------------------------------------------------------------------------
    def _exchange(self, line: str) -> list[str]:
        with self._io:
            self._proc.stdin.write(line + "\n")
            self._proc.stdin.flush()
            reply = self._proc.stdout.readline().split()
        if not reply or reply[0] == "error":
            raise RuntimeError(f"simavr harness: {' '.join(reply) or self._last_words()}")
        return reply

    def step(self, us: int | None = None, plant: bool = True) -> Step:
        """One exchange with the harness (``us`` microseconds of AVR time, default ``step_us``)
        and the matching plant step (``plant`` False: the plant stays where it is)."""
        us = self.step_us if us is None else int(us)
        with self.lock:
            counts = np.asarray(self.board.adc_counts(), dtype=int)
        t = time.perf_counter()
        reply = self._exchange(f"step {us} {' '.join(str(int(c)) for c in counts)}")
        self.harness_s += time.perf_counter() - t
        if len(reply) != JOINTS + 3 or reply[0] != "pwm":
            raise RuntimeError(f"simavr harness: unexpected reply {' '.join(reply)}")
        duty = np.array([float(x) for x in reply[1:1 + JOINTS]])
        dt = us * 1e-6
        if plant:
            with self.lock:
                self.board.step(duty, dt)
                if self.on_state is not None and self.period_us is None:
                    self.on_state(time.perf_counter(), self.board.plant.q, self.board.plant.v)
        self.sim_s += dt
        record = Step(int(reply[-2]), duty, counts, int(reply[-1]))
        self.steps.append(record)
        return record

    def feed(self, timeout: float = 0.2) -> bytes | None:
        """Gated: wait up to ``timeout`` seconds for the host's next whole frame on the pty and
        hand it to the USART from the next step on; its bytes, or None if none came."""
        reply = self._exchange(f"frame {max(1, int(timeout * 1e3))}")
        return bytes.fromhex(reply[1]) if reply[0] == "frame" else None

    def flush(self) -> int:
        """Gated: write what the firmware has sent to the pty; the number of bytes."""
        return int(self._exchange("flush")[1])

    def _lockstep(self) -> None:
        """Serve the host frame by frame on the AVR's clock (module docstring)."""
        decoder = StreamDecoder()
        released, tick, start_us = False, 0, 0
        now_us = 0
        try:
            while not self._stop.is_set():
                wire = self.feed()
                if wire is None:
                    continue
                frames = decoder.feed(wire)
                ends_tick = not frames or frames[-1].type in (COMMAND, COMMAND_QUIET)
                if ends_tick and not released and frames:
                    released, start_us = True, now_us
                if ends_tick and released:              # run to the end of the tick
                    end_us = start_us + (tick + 1) * self.period_us
                    tick += 1
                    while now_us < end_us:
                        now_us = self._lockstep_step(min(self.step_us, end_us - now_us), True)
                    if self.on_state is not None:
                        with self.lock:
                            self.on_state(self.sim_s, self.board.plant.q, self.board.plant.v)
                else:                                   # a POLL or a HELLO: until answered
                    limit = now_us + (self.period_us if released else BOOT_LIMIT_US)
                    sent = self._frames_out
                    while self._frames_out == sent and now_us < limit:
                        now_us = self._lockstep_step(min(self.pace_us or STEP_US, limit - now_us), released)
                if self.on_served is not None:
                    self.on_served(len(wire), 0)
        except BaseException as exc:                 # the harness died or the plant diverged
            self.error = exc

    def _lockstep_step(self, us: int, plant: bool) -> int:
        """One gated step; an answer completed in it is flushed. The AVR time after it."""
        record = self.step(us, plant)
        if record.frames_out != self._frames_out:
            self._frames_out = record.frames_out
            written = self.flush()
            if self.on_served is not None:
                self.on_served(0, written)
        return record.time_us

    def _run(self) -> None:
        """Step after step against the wall clock. With ``pace_us`` the harness paces the AVR
        itself, in chunks of that many microseconds, moving the pty's bytes after each chunk
        (so a byte waits at most a chunk, not a 1.024-ms step): this thread only couples
        the plant. Otherwise it waits here between steps."""
        period = self.step_us * 1e-6
        harness_paced = self.pace_us > 0
        deadline = time.perf_counter()
        try:
            while not self._stop.is_set():
                self.step()
                deadline += period
                ahead = deadline - time.perf_counter()
                if ahead > 0:
                    if not harness_paced:
                        self._stop.wait(ahead)
                elif -ahead > period:                  # a whole step behind the wall clock
                    self.late_steps += 1
                    if -ahead > BEHIND_RESET_S:        # stalled (or too slow): resume from now
                        deadline = time.perf_counter()
        except BaseException as exc:                 # the harness died or the plant diverged
            self.error = exc


def serve(plant, truth, calibration: Calibration, motor: DCMotorParams, baud: int,
          firmware_elf: str | None = None, harness: str | None = None, pace_us: int = PACE_US,
          period: float | None = None):
    """In the emulator's process (emulator_process.py): a SimavrBoard on ``plant``, paced
    (publishing the plant's state to ``truth`` after every step) or, with ``period``, in
    lockstep with a host of that control period."""
    board = SimavrBoard(BoardPlant(plant, calibration, DCMotor(motor)), baud, firmware_elf=firmware_elf,
                        harness=harness, pace_us=pace_us, on_state=truth.publish, period=period,
                        on_served=truth.served)
    return board, {"slave_path": board.slave_path}
