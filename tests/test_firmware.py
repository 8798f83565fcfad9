"""The board firmware (plugins/transports/arduino/firmware, C for the ATmega328P) built with
avr-gcc and run on simavr by the harness, against the simulated Brat: the host side talks
to it over the harness's real pty with pyserial and protocol.py (docs/protocol.md), and the
outputs are measured on the emulated pins.

Most tests step board and plant by hand (``paced=False``): the harness is gated, each frame
of the host is handed to the USART when the test says and what the firmware sends reaches
the pty when the test flushes it, so nothing depends on the machine's speed or on when the
pty passes bytes on. One runs the real-time thread as ``biped-adrc emulate`` does and
checks only that every COMMAND is answered, in order. Without avr-gcc or simavr the tests
skip locally and fail in CI (CI=true).
"""

from __future__ import annotations

import importlib.resources as ir
import os
import select
import subprocess
import time

import numpy as np
import pytest
import serial

from biped_adrc.model.actuators.dc_motor import DCMotor, DCMotorParams
from biped_adrc.plugins.transports.arduino import protocol as P
from biped_adrc.plugins.transports.arduino.board_model import BoardPlant
from biped_adrc.plugins.transports.arduino.calibration import Calibration
from biped_adrc.plugins.transports.arduino.simavr_board import (FIRMWARE_DIR, STEP_US, SimavrBoard, ToolchainMissing,
                                                                build_firmware, build_harness)
from biped_adrc.run.scenario import Scenario, build

BAUDS = (115_200, 1_000_000)
IN_CI = os.environ.get("CI", "").lower() == "true"
PATIENCE_S = 10.0                          # the most a test waits for what must come
RESOLUTION = 1 / 255                       # one OCR count


def _need_toolchain(make):
    try:
        return make()
    except ToolchainMissing as exc:
        if IN_CI:
            pytest.fail(f"CI must build and run the firmware: {exc}")
        pytest.skip(str(exc))


@pytest.fixture(scope="module")
def experiment():
    return build(Scenario.load(str(ir.files("biped_adrc.run") / "scenarios" / "brat_hil.toml")))


@pytest.fixture(scope="module")
def calibration(experiment):
    return Calibration.load(None, experiment.plant.robot.names)


def _board(experiment, calibration, baud, **kw) -> SimavrBoard:
    _need_toolchain(build_harness)
    elf = _need_toolchain(lambda: build_firmware(baud))
    plant = experiment.plant
    plant.reset(np.zeros(plant.robot.n), np.zeros(plant.robot.n), 0.0)
    return SimavrBoard(BoardPlant(plant, calibration, DCMotor(DCMotorParams())), baud, firmware_elf=elf, **kw)


class Host:
    """The host end: pyserial on the harness's pty, frames through protocol.py. With a board
    stepped by hand, what it writes is fed to the USART frame by frame and what the firmware
    sent is flushed and read to the last byte."""

    def __init__(self, board: SimavrBoard):
        self.board = board
        self.port = serial.Serial(board.slave_path, board.baud, timeout=0)
        self.decoder = P.StreamDecoder()
        self.seq = 0

    def write(self, wire: bytes) -> None:
        """Raw bytes; with a board stepped by hand, each delimited piece handed to its USART."""
        self.port.write(wire)
        self.port.flush()
        if not self.board.running:
            for _ in range(wire.count(0)):
                assert self.board.feed(PATIENCE_S) is not None, "the harness did not see the frame"

    def send(self, ftype, *fields) -> int:
        seq = self.seq
        self.write(P.encode(seq, ftype, *fields))
        self.seq = (self.seq + 1) & 0xFF
        return seq

    def receive(self) -> list:
        """Frames the firmware has sent since the last call, every byte of them."""
        expected = self.board.flush()
        data = b""
        give_up = time.monotonic() + PATIENCE_S
        while len(data) < expected:
            assert time.monotonic() < give_up, "the pty did not pass the harness's bytes on"
            if select.select([self.port.fileno()], [], [], 0.01)[0]:
                data += self.port.read(4096)
        return self.decoder.feed(data)

    def receive_until(self, deadline: float) -> list:
        """Frames arriving until ``deadline`` (time.perf_counter)."""
        frames = []
        while (left := deadline - time.perf_counter()) > 0:
            if select.select([self.port.fileno()], [], [], left)[0]:
                frames += self.decoder.feed(self.port.read(4096))
        return frames

    def step_until(self, ftype, max_steps: int = 12):
        """Step until a frame of ``ftype`` arrives; (frame, steps taken)."""
        for n in range(1, max_steps + 1):
            self.board.step()
            for frame in self.receive():
                if frame.type == ftype:
                    return frame, n
        raise AssertionError(f"no frame of type 0x{ftype:02x} within {max_steps} steps")

    def close(self):
        self.port.close()


@pytest.fixture(params=BAUDS, ids=lambda b: f"{b}baud")
def link(request, experiment, calibration):
    board = _board(experiment, calibration, request.param, paced=False)
    host = Host(board)
    yield host
    host.close()
    board.stop()


def expected_pwm(duties) -> np.ndarray:
    """What 8-bit fast PWM puts out for duties in 1/1000: OCR = |d| * 255 // 1000 is high for
    OCR + 1 of 256 counts; the firmware drives 0 and 255 as constant levels."""
    d = np.asarray(duties)
    ocr = np.abs(d) * 255 // 1000
    level = np.where(ocr == 0, 0.0, np.where(ocr == 255, 1.0, (ocr + 1) / 256))
    return np.sign(d) * level


def steady_duty(board: SimavrBoard, steps: int = 3) -> np.ndarray:
    """Duties measured over ``steps`` steps after one more: a new OCR takes effect at the next
    period, and a channel whose compare output was just connected starts at the next one too,
    so the PWM settles within one period (one step) after the COMMAND was applied."""
    board.step()
    rows = np.array([board.step().duty for _ in range(steps)])
    assert np.ptp(rows, axis=0).max() < 1e-3, rows
    return rows.mean(axis=0)


# --- build ----------------------------------------------------------------------------------

def test_make_builds_one_elf_per_baud_that_fits_the_uno(tmp_path):
    _need_toolchain(lambda: build_firmware(115_200, out=tmp_path))   # BAUD=115200 into tmp_path
    subprocess.run(["make", "-s", "-C", str(FIRMWARE_DIR), f"BUILD={tmp_path}"], check=True)
    subprocess.run(["make", "-s", "-C", str(FIRMWARE_DIR), f"BUILD={tmp_path}", "BAUD=1000000"], check=True)
    names = {p.name for p in tmp_path.iterdir()}
    for stem in ("brat_board", "brat_board_115200", "brat_board_1000000"):
        assert {f"{stem}.elf", f"{stem}.hex"} <= names
    assert (tmp_path / "brat_board.elf").read_bytes() == (tmp_path / "brat_board_1000000.elf").read_bytes()
    assert (tmp_path / "brat_board_115200.elf").read_bytes() != (tmp_path / "brat_board_1000000.elf").read_bytes()
    size = subprocess.run(["avr-size", str(tmp_path / "brat_board.elf")], capture_output=True, text=True, check=True)
    text, data, bss = (int(x) for x in size.stdout.splitlines()[1].split()[:3])
    assert text + data <= 32_256, "flash of an UNO without its 512-byte bootloader"
    assert data + bss <= 1_024, "half the 2 KB of RAM, the rest is stack"


def test_missing_avr_gcc_names_the_packages(tmp_path, monkeypatch):
    make = subprocess.run(["sh", "-c", "command -v make"], capture_output=True, text=True).stdout.strip()
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    if make:
        (bin_dir / "make").symlink_to(make)
    monkeypatch.setenv("PATH", str(bin_dir))
    with pytest.raises(ToolchainMissing) as err:
        build_firmware(115_200, out=tmp_path / "out")
    message = str(err.value)
    assert "\n" not in message
    assert ("gcc-avr avr-libc binutils-avr" if make else "make") in message


# --- protocol and pins ---------------------------------------------------------------------------

def test_outputs_are_zero_from_reset_and_hello_is_answered(link):
    for _ in range(3):
        assert np.all(link.board.step().duty == 0.0)
    link.send(P.HELLO, P.VERSION)
    ack, _ = link.step_until(P.HELLO_ACK)
    version, major, minor, joints, time_us = ack.fields
    assert (version, major, minor, joints) == (P.VERSION, 1, 2, P.JOINTS)
    assert ack.seq == 0
    # Sent after three steps; the firmware's clock starts after the C runtime's start-up, which
    # clears and copies RAM for ~0.1 ms after reset.
    assert 3 * STEP_US - 150 < time_us <= link.board.steps[-1].time_us
    assert all(np.all(s.duty == 0.0) for s in link.board.steps)


def test_command_sets_the_pins_and_state_reports_the_potentiometers(link, calibration):
    plant = link.board.board.plant
    q = np.array([0.30, -0.25, 0.12, -0.40, 0.21, -0.33])
    plant.reset(q, np.zeros(6), 0.0)
    counts = calibration.to_counts(q)
    assert len(set(counts)) == 6                     # a swapped channel would show
    for duties in ((300, -500, 1000, -1000, 0, 3), (-750, 250, -100, 600, -999, 1000)):
        seq = link.send(P.COMMAND, *duties)
        state, _ = link.step_until(P.STATE)
        *adc, time_us, flags, crc_errors, ack = state.fields
        assert (ack, flags, crc_errors) == (seq, 0, 0)
        fed = np.array([s.adc for s in list(link.board.steps)[-4:]])
        for j in range(6):                            # a reading of what the harness fed lately
            assert adc[j] in fed[:, j], (j, adc[j], fed[:, j])
        assert np.all(np.abs(calibration.to_radians(adc) - q) <= 2 * calibration.scale)
        q = plant.q.copy()

        measured = steady_duty(link.board)
        target = np.asarray(duties) / 1000
        assert np.all(np.abs(measured - target) <= RESOLUTION), (measured, target)
        assert np.allclose(measured, expected_pwm(duties), atol=5e-4)
        assert np.all(measured[target == 0] == 0.0) and np.all(measured[np.abs(target) < 0.004] == 0.0)
        assert np.all(np.sign(measured[measured != 0]) == np.sign(target[measured != 0]))


def _corrupt(wire: bytes) -> bytes:
    """Flip one bit of the last CRC byte (keeping it non-zero, so the framing survives)."""
    i = len(wire) - 2
    bad = bytearray(wire)
    bad[i] ^= 0x01 if bad[i] != 0x01 else 0x02
    return bytes(bad)


def test_corrupt_frame_is_rejected_counted_and_changes_nothing(link):
    a, b = (400, -300, 200, -100, 600, -700), (-900, 900, -900, 900, -900, 900)
    link.send(P.COMMAND, *a)
    link.step_until(P.STATE)
    before = steady_duty(link.board)

    link.write(_corrupt(P.encode(link.seq, P.COMMAND, *b)))
    link.seq += 1
    for _ in range(8):
        link.board.step()
        assert link.receive() == [], "a rejected frame is not answered"
    assert np.allclose(steady_duty(link.board), before, atol=1e-3)

    seq = link.send(P.COMMAND, *a)
    state, _ = link.step_until(P.STATE)
    *_, flags, crc_errors, ack = state.fields
    assert ack == seq and crc_errors == 1
    assert flags == P.FLAG_CRC_ERROR
    link.send(P.COMMAND, *a)
    state, _ = link.step_until(P.STATE)
    assert state.fields[-3:-1] == (0, 1)             # the flag covers one STATE, the count stays


def test_oversize_frame_sets_overflow_and_empty_frames_are_ignored(link):
    link.write(b"\x55" * (P.MAX_FRAME + 6) + b"\x00" + b"\x00\x00")
    seq = link.send(P.COMMAND, *(0,) * 6)
    state, _ = link.step_until(P.STATE)
    *_, flags, crc_errors, ack = state.fields
    assert ack == seq and crc_errors == 1
    assert flags == P.FLAG_OVERFLOW | P.FLAG_CRC_ERROR


def _edge_times(prev_us: int, step, level_before: float) -> np.ndarray:
    """When, within a step, each full-scale output switched (a plain port level, so |duty|
    is the fraction of the step before or after the switch)."""
    high = np.abs(step.duty)
    span = step.time_us - prev_us
    return prev_us + (high if level_before else 1.0 - high) * span


def test_watchdog_zeroes_every_output_50_ms_after_the_last_command(link):
    board = link.board
    for _ in range(20):                              # the watchdog is fed, the outputs are zero
        link.send(P.COMMAND, *(0,) * 6)
        for _ in range(5):
            assert np.all(board.step().duty == 0.0)
    full = (1000, -1000, 1000, -1000, 1000, -1000)
    link.send(P.COMMAND, *full)
    for _ in range(75):
        board.step()
    steps = list(board.steps)
    times = [s.time_us for s in steps]

    on = next(i for i, s in enumerate(steps) if np.any(s.duty != 0))
    assert np.all(steps[on].duty != 0), "all six switch on in the same step"
    applied = _edge_times(times[on - 1], steps[on], 0.0)
    assert np.all(steps[on + 1].duty == np.asarray(full) / 1000)
    off = next(i for i in range(on + 1, len(steps)) if np.any(np.abs(steps[i].duty) < 1))
    assert np.all(np.abs(steps[off].duty) < 1), "all six switch off in the same step"
    tripped = _edge_times(times[off - 1], steps[off], 1.0)
    zero = next(i for i in range(off, len(steps)) if np.all(steps[i].duty == 0.0))
    assert all(np.all(s.duty == 0.0) for s in steps[zero:])

    # Not before 50 ms after the COMMAND arrived, and soon after: the firmware checks at least
    # once per ADC conversion (~110 us). It counts from the end of the COMMAND's write and
    # writes and zeroes the six channels back to back (outputs.c), so no channel is early.
    assert np.all(tripped - applied >= 50_000) and np.all(tripped - applied <= 50_150), tripped - applied
    assert times[zero - 1] - applied.min() <= 50_000 + STEP_US    # the first all-zero step's start

    link.receive()                                   # the STATEs answering the commands above
    seq = link.send(P.COMMAND, *(0,) * 6)
    state, _ = link.step_until(P.STATE)
    assert state.fields[-1] == seq and state.fields[-3] == P.FLAG_WATCHDOG
    link.send(P.COMMAND, *(0,) * 6)
    state, _ = link.step_until(P.STATE)
    assert state.fields[-3] == 0


def test_poll_is_answered_at_once_and_a_quiet_command_is_applied_unanswered(link, calibration):
    board = link.board
    seq = link.send(P.POLL)                          # before any COMMAND: outputs zero, IDLE
    state, _ = link.step_until(P.STATE)
    *adc, _, flags, crc_errors, ack = state.fields
    assert (ack, flags, crc_errors) == (seq, P.FLAG_IDLE, 0)
    assert np.all(np.abs(calibration.to_radians(adc) - board.board.plant.q) <= 2 * calibration.scale)

    duties = (500, -500, 250, -250, 1000, -1000)
    link.send(P.COMMAND_QUIET, *duties)
    for _ in range(8):
        board.step()
        assert link.receive() == [], "a quiet COMMAND is not answered"
    assert np.allclose(steady_duty(board), expected_pwm(duties), atol=5e-4)

    # It feeds the watchdog as a COMMAND does: a second one 40 ms after the first keeps the
    # outputs on 70 ms after the first; 50 ms after the second they are zero.
    for _ in range(40 - 12):
        board.step()
    link.send(P.COMMAND_QUIET, *duties)
    for _ in range(30):
        board.step()
    assert np.allclose(steady_duty(board), expected_pwm(duties), atol=5e-4)
    for _ in range(25):
        board.step()
    assert np.all(board.step().duty == 0.0)
    seq = link.send(P.POLL)
    state, _ = link.step_until(P.STATE)
    assert state.fields[-1] == seq and state.fields[-3] == P.FLAG_WATCHDOG | P.FLAG_IDLE
    assert link.decoder.rejected == 0 and state.fields[-2] == 0


# --- real time -------------------------------------------------------------------------------------

@pytest.mark.parametrize("baud", BAUDS)
def test_paced_board_answers_a_200_hz_host_in_real_time(baud, experiment, calibration):
    """The harness paced to the wall clock, as `biped-adrc emulate --firmware simavr` runs it:
    every COMMAND of a 200-Hz host is answered, in order, uncorrupted. The host keeps one
    COMMAND in flight (it sends the next at its slot or once the last is answered, whichever
    is later), so a stall of the machine delays the exchange instead of making a burst the
    board's 64-byte buffers would drop. How fast the emulation runs is a benchmark's figure
    (`biped-adrc bench --transport serial --firmware simavr`)."""
    board = _board(experiment, calibration, baud)
    host = Host(board)
    try:
        acks = []
        give_up = time.monotonic() + PATIENCE_S
        while not acks and time.monotonic() < give_up:          # HELLO every 100 ms until HELLO_ACK
            host.send(P.HELLO, P.VERSION)
            acks = [f for f in host.receive_until(time.perf_counter() + 0.1) if f.type == P.HELLO_ACK]
        assert acks and acks[0].fields[0] == P.VERSION
        sent, states = [], []
        start = time.perf_counter()
        for k in range(100):
            duty = P.duties(0.5 * np.sin(0.1 * k + np.arange(6)))
            sent.append(host.send(P.COMMAND, *duty))
            give_up = time.perf_counter() + PATIENCE_S
            while len(states) < len(sent) and time.perf_counter() < give_up:
                until = max(start + (k + 1) * 0.005, time.perf_counter() + 0.001)
                states += [f for f in host.receive_until(until) if f.type == P.STATE]
        assert [s.fields[-1] for s in states] == sent
        assert host.decoder.rejected == 0 and all(s.fields[-2] == 0 for s in states)
        speed = board.speed()
        print(f"\n{baud} baud: simavr {speed['simavr_ratio']:.1f}x real time, lockstep harness "
              f"{speed['harness_ratio']:.1f}x, paced {speed['realtime_ratio']:.3f}x, late steps {speed['late_steps']}")
        assert board.error is None
    finally:
        host.close()
        board.stop()
    assert not board.running
