"""The serial transport against the Python board on a real pty (pyserial on the slave side),
the Brat plant behind it: the board's protocol behaviour, handshake, a 200-Hz run that
tracks, a vanishing or silent device, corrupted links, duty limits.

Everything that is judged runs in lockstep (framework/core/clock.py): the board's time is
virtual and advances one control period per COMMAND, and the host waits until the board has
served every byte it sent, so each outcome -- a frame answered or not, a watchdog tripped or
not, a lost link at a given tick -- is the same on any machine. Faults are injected between
a tick's read and its write, when the board is idle. On the wall clock only what holds on any
machine is checked: a board's watchdog trips once it has had no COMMAND for a long while, and
a link that vanishes or goes silent ends the run with a safe stop well within a second.
"""

import os
import time
import tty
from pathlib import Path

import numpy as np
import pytest
import serial
from faults import faults_before_write

from biped_adrc.analysis import metrics
from biped_adrc.core import loop
from biped_adrc.core.clock import Clock
from biped_adrc.core.errors import ConfigError
from biped_adrc.core.transport import State, TransportError
from biped_adrc.model.actuators.dc_motor import DCMotor, DCMotorParams
from biped_adrc.plugins.transports.arduino import protocol as P
from biped_adrc.plugins.transports.arduino.board_model import BoardPlant
from biped_adrc.plugins.transports.arduino.calibration import Calibration
from biped_adrc.plugins.transports.arduino.python_board import FrameTamper, PythonBoard
from biped_adrc.run.scenario import Scenario, build

BRAT = str(Path(__file__).resolve().parents[1] / "framework" / "run" / "scenarios" / "brat_hil.toml")
JOINTS = ("hip_L", "knee_L", "ankle_L", "hip_R", "knee_R", "ankle_R")
PERIOD = 0.005
PATIENCE_S = 10.0            # the most a test waits for a board that is expected to answer


def brat(duration=1.0, **transport):
    table = {"name": "serial", "emulate": "python", **transport}
    return build(Scenario.load(BRAT, {"duration": duration, "transport": table}))


def own_board(**kw) -> PythonBoard:
    """A board on the scenario's plant (at its initial state) that the test holds in its own
    process; a transport opens its pty as it would open a real board's port."""
    plant = build(Scenario.load(BRAT, {"transport": {"name": "sim"}})).plant
    cal = Calibration.load(None, JOINTS)
    return PythonBoard(BoardPlant(plant, cal, DCMotor(DCMotorParams())), **kw).start()


class Link:
    """The host end of a lockstep board, by hand: each exchange writes frames and returns
    the frames the board answered once it has served every byte (no waiting on the clock)."""

    def __init__(self, board: PythonBoard):
        self.board = board
        self.port = serial.Serial(board.slave_path, board.baud, timeout=0)
        self.decoder = P.StreamDecoder()
        self.sent = self.received = 0

    def exchange(self, wire: bytes) -> list:
        self.port.write(wire)
        self.sent += len(wire)
        frames = []
        give_up = time.monotonic() + PATIENCE_S
        while not (self.board.consumed >= self.sent and self.received >= self.board.answered):
            data = self.port.read(4096)
            self.received += len(data)
            frames += self.decoder.feed(data)
            assert time.monotonic() < give_up, "the board did not serve what it was sent"
            if not data:
                time.sleep(0.0005)
        data = self.port.read(4096)
        assert not data                       # nothing after the board said it was done
        return frames

    def one(self, wire: bytes):
        frames = self.exchange(wire)
        assert len(frames) == 1, frames
        return frames[0]

    def close(self):
        self.port.close()


def board_counts(board):
    """Every STATE's ADC counts the board sent, as tuples."""
    return {fields[:6] for _, ftype, fields in board.sent if ftype == P.STATE}


# --- the board on its own ---------------------------------------------------------------------

def test_python_board_speaks_the_protocol():
    exp = brat(emulate="", port="unused")
    cal = Calibration.load(None, JOINTS)
    # Lockstep, 20 ms of board time per COMMAND: a frame lost on the way ends its tick as the
    # COMMAND it probably was, so two valid COMMANDs are at most 40 ms apart: no watchdog.
    board = own_board(period=0.02)
    link = Link(board)
    try:
        ack = link.one(P.encode(0, P.HELLO, 2))
        assert ack.type == P.HELLO_ACK and ack.fields[:4] == (2, 1, 2, 6)

        # version 2: a POLL before any COMMAND is answered at once, IDLE (outputs zero since reset)
        st = link.one(P.encode(9, P.POLL))
        assert st.type == P.STATE and st.fields[-1] == 9 and st.fields[7] == P.FLAG_IDLE

        # the counts of the plant's angles (at rest: zero outputs since reset)
        st = link.one(P.encode(1, P.COMMAND, *(0,) * 6))
        assert st.type == P.STATE and st.fields[-1] == 1 and st.fields[7] == 0
        assert np.array_equal(st.fields[:6], cal.to_counts(exp.q0))      # sampled as it was released

        # clamping, 8-bit PWM and direction pins (docs/protocol.md, board side)
        st = link.one(P.encode(2, P.COMMAND, 2000, -32768, 500, -500, 0, 1))
        assert st.type == P.STATE and st.fields[-1] == 2 and st.fields[7] == 0
        assert board.ocr.tolist() == [255, 255, 127, 127, 0, 0]
        assert board.direction.tolist() == [False, True, False, True, False, False]
        assert np.allclose(board.outputs, [1, -1, 127 / 255, -127 / 255, 0, 0])

        # a corrupt frame: counted, flagged in the next STATE, not applied
        bad = bytearray(P.encode(2, P.COMMAND, 0, 0, 0, 0, 0, 0))
        bad[5] ^= 0x40
        st = link.one(bytes(bad) + P.encode(3, P.COMMAND, 100, 0, 0, 0, 0, 0))
        assert st.fields[-1] == 3 and st.fields[7] == P.FLAG_CRC_ERROR and st.fields[8] == 1
        assert board.ocr[0] == 25 and [seq for _, seq, _ in board.received][-2:] == [2, 3]

        # a frame of a type the host never sends is rejected too
        st = link.one(P.encode(4, P.STATE, *(0,) * 10) + P.encode(5, P.COMMAND, *(0,) * 6))
        assert st.fields[7] == P.FLAG_CRC_ERROR and st.fields[8] == 2

        # a run longer than any frame: dropped up to the next delimiter (bounded memory)
        st = link.one(b"\x07" * 200 + b"\x00" + P.encode(6, P.COMMAND, *(0,) * 6))
        assert st.fields[-1] == 6 and st.fields[7] == P.FLAG_CRC_ERROR | P.FLAG_OVERFLOW and st.fields[8] == 3
        assert len(board.decoder._buf) <= P.MAX_FRAME

        # COMMANDs 20 ms apart feed the watchdog: the outputs stay on
        assert link.one(P.encode(7, P.COMMAND, 800, 800, 800, 800, 800, 800)).fields[7] == 0
        assert link.one(P.encode(8, P.COMMAND, 800, 800, 800, 800, 800, 800)).fields[7] == 0
        assert board.watchdog_trips == 0 and np.all(board.ocr == 204)

        # COMMAND_QUIET: applied, not answered; it feeds the watchdog as a COMMAND does (the
        # POLL comes 60 ms after the last COMMAND, 20 ms after the last quiet one); a POLL is
        # answered with the counts of the plant and the POLL's seq
        assert link.exchange(P.encode(10, P.COMMAND_QUIET, 400, -400, 0, 0, 0, 0)) == []
        assert board.ocr[:2].tolist() == [102, 102] and board.direction[:2].tolist() == [False, True]
        assert board.received[-1][1] == 10
        assert link.exchange(P.encode(11, P.COMMAND_QUIET, 400, -400, 0, 0, 0, 0)) == []
        assert link.exchange(P.encode(13, P.COMMAND_QUIET, 400, -400, 0, 0, 0, 0)) == []
        st = link.one(P.encode(12, P.POLL))
        assert st.type == P.STATE and st.fields[-1] == 12 and st.fields[7] == 0
        assert board.watchdog_trips == 0 and board.ocr[0] == 102
        q, _ = board.truth()
        assert np.all(np.abs(np.array(st.fields[:6]) - cal.to_counts(q)) <= 2)
        link.close()
    finally:
        board.stop()
    assert not board.running


def test_the_watchdog_zeroes_the_outputs_50_ms_after_the_last_command():
    """In lockstep a period of 40 ms keeps the outputs on from COMMAND to COMMAND, one of 60 ms
    lets the watchdog zero them after 50; the next STATE reports it."""
    for period, trips in ((0.04, 0), (0.06, 1)):
        board = own_board(period=period)
        link = Link(board)
        try:
            link.one(P.encode(0, P.COMMAND, *(800,) * 6))
            st = link.one(P.encode(1, P.POLL))
            assert board.watchdog_trips == trips
            assert st.fields[7] == (P.FLAG_WATCHDOG | P.FLAG_IDLE if trips else 0)
            assert np.all(board.outputs == 0) if trips else np.all(board.ocr == 204)
            link.close()
        finally:
            board.stop()


def test_on_the_wall_clock_a_board_left_without_commands_stops_its_motors():
    board = own_board()
    try:
        port = serial.Serial(board.slave_path, 1_000_000, timeout=0)
        port.write(P.encode(0, P.COMMAND, *(800,) * 6))
        give_up = time.monotonic() + PATIENCE_S
        while board.watchdog_trips == 0 and time.monotonic() < give_up:
            time.sleep(0.01)
        assert board.watchdog_trips == 1 and np.all(board.outputs == 0)
        port.close()
    finally:
        board.stop()


# --- lifecycle and errors ---------------------------------------------------------------------

def test_handshake_and_first_state():
    exp = brat()
    tr = exp.transport
    assert tr.clock is Clock.LOCKSTEP
    tr.open()
    try:
        assert tr.state is State.ACTIVE
        assert (tr.board_status.version, tr.board_status.firmware) == (2, "1.2")
        assert tr.counters.frames_sent == 2 and tr.counters.frames_received == 2   # HELLO, zero COMMAND
        assert tr.board.received[0][2] == (0,) * 6
        m = tr.read()
        assert m.t == 0.0
        counts = next(f for _, t, f in reversed(tr.board.sent) if t == P.STATE)[:6]
        assert np.array_equal(m.q, tr.calibration.to_radians(counts))
        assert np.max(np.abs(m.q - m.true_q)) < 0.01          # a few counts of 4.6 mrad
        tr.write(np.full(6, 0.201))                           # half the stall torque
        m = tr.read()
        assert m.t == PERIOD and tr.board.received[-1][2] == (500,) * 6
    finally:
        tr.close()
    assert tr.state is State.UNCONFIGURED and not tr.board.running
    assert tr.board.received[-1][2] == (0,) * 6               # the safe stop at close


def test_open_errors_name_the_port_and_what_to_do():
    with pytest.raises(TransportError, match="/dev/no-such-board: no such device"):
        brat(emulate="", port="/dev/no-such-board").transport.open()

    first = brat()
    first.transport.open()
    try:
        second = brat(emulate="", port=first.transport.port_name).transport
        with pytest.raises(TransportError, match="busy"):
            second.open()
    finally:
        first.transport.close()

    master, slave = os.openpty()                              # a device that never answers
    tty.setraw(slave)
    try:
        silent = brat(emulate="", port=os.ttyname(slave), hello_timeout=0.3).transport
        t0 = time.monotonic()
        with pytest.raises(TransportError, match="no HELLO_ACK .* after 3 HELLOs"):
            silent.open()
        assert time.monotonic() - t0 >= 0.3                   # it tried for hello_timeout, then gave up
    finally:
        os.close(master)
        os.close(slave)

    board = own_board(version=3)
    try:
        with pytest.raises(TransportError, match="protocol version 3, this host versions 1 to 2"):
            brat(emulate="", port=board.slave_path).transport.open()
    finally:
        board.stop()
    board = own_board(version=1)                                # a version-1 board: no POLL
    try:
        with pytest.raises(TransportError, match="protocol version 1, which has no POLL") as err:
            brat(emulate="", port=board.slave_path, sample="poll").transport.open()
        assert "\n" not in str(err.value)
        old = brat(emulate="", port=board.slave_path).transport    # 'reply' sampling needs none
        old.open()
        try:
            assert old.board_status.version == 1 and np.all(np.isfinite(old.read().q))
        finally:
            old.close()
    finally:
        board.stop()

    slow = build(Scenario.load(BRAT, {"transport": {"name": "serial", "emulate": "python", "baud": 115200,
                                                    "control_period": 0.001}}))
    with pytest.raises(TransportError, match="exchange takes 3.82 ms at 115200 baud"):
        slow.transport.open()
    slow = build(Scenario.load(BRAT, {"transport": {"name": "serial", "emulate": "python", "baud": 115200,
                                                    "sample": "poll", "control_period": 0.004}}))
    with pytest.raises(TransportError, match="POLL/STATE/COMMAND_QUIET exchange takes 4.34 ms"):
        slow.transport.open()
    with pytest.raises(ConfigError, match=r"\[transport\] clock: 'lockstep' is not allowed for this backend "
                                          r"\(a board on /dev/ttyACM0 runs on the wall clock\); allowed: 'realtime'"):
        brat(emulate="", port="/dev/ttyACM0", clock="lockstep")


# --- closed loop --------------------------------------------------------------------------------

def position_rms(log, t0):
    keep = log["t"] >= t0 - 1e-9
    e = (log["q_true"] - log["q_ref"])[keep]
    return float(np.sqrt(np.mean(np.sum(e ** 2, axis=1))))


@pytest.mark.parametrize("baud, sample", [(1_000_000, "reply"), (115_200, "reply"), (1_000_000, "poll")])
def test_brat_tracks_at_200_hz_like_the_simulation(baud, sample):
    exp = brat(2.0, baud=baud, sample=sample)
    log = loop.run(exp)
    s = metrics.summarize(log)
    tr = exp.transport
    assert s["status"] == "completed" and log.size == 401
    assert tr.counters.timeouts == 0 and tr.counters.crc_errors == 0     # lockstep: every STATE in
    if sample == "poll":                     # one POLL a read, every COMMAND of the run quiet
        assert len(tr.board.polls) == log.size and tr.stale_states == 0
        assert [ftype for _, ftype, _ in tr.board.sent].count(P.STATE) == log.size + 2   # + activation, stop
    assert np.isfinite(s["tracking_bound"]) and np.isfinite(s["estimation_bound"])
    # The same scenario simulated, without and with the ADC's quantisation (4.6 mrad a count).
    sim = loop.run(build(Scenario.load(BRAT, {"duration": 2.0, "transport": {"name": "sim"}})))
    sim_q = loop.run(build(Scenario.load(BRAT, {"duration": 2.0, "transport": {
        "name": "sim", "quantization": 0.004602}})))
    ref_rms = float(np.sqrt(np.mean(np.sum(log["q_ref"][log["t"] >= 1.0] ** 2, axis=1))))
    hil, simq = position_rms(log, 1.0), position_rms(sim_q, 1.0)
    rms, rms_sim = s["rms_tracking"], metrics.summarize(sim)["rms_tracking"]
    # Position error over the second second: sim 0.0003 rad, sim with ADC steps 0.0067, this
    # one period old (reply) about twice that, against a reference of 0.81 rad RMS.
    why = f"position RMS {hil:.4f} (sim with ADC steps {simq:.4f}), tracking RMS {rms:.3f} (sim {rms_sim:.3f})"
    assert hil < 0.1 * ref_rms and hil < 15 * simq, why
    assert rms < 1.5 * rms_sim, why


# --- faults, in lockstep ------------------------------------------------------------------------

def test_device_vanishing_is_a_safe_stop_and_the_log_is_kept():
    exp = brat(1.0)
    faults_before_write(exp, {80: lambda tr: tr.board.call("vanish")})
    log = loop.run(exp)
    tr = exp.transport
    assert [e["kind"] for e in log.events][-1] == "safe_stop" and "vanished" in log.events[-1]["detail"]
    assert log.size == 80                                     # tick 80's write found the device gone
    assert np.all(np.isfinite(log["y"])) and np.all(np.isfinite(log["u"]))   # the log up to then
    assert np.allclose(np.diff(log["t"]), PERIOD)
    assert tr.state is State.UNCONFIGURED


def test_a_board_that_stops_answering_is_a_lost_link_after_two_periods():
    exp = brat(1.0)
    faults_before_write(exp, {80: lambda tr: tr.board.set("answering", False)})
    log = loop.run(exp)
    tr = exp.transport
    kinds = [e["kind"] for e in log.events]
    assert kinds[-2:] == ["nan_measurement", "safe_stop"] and "for 2 periods" in log.events[-1]["detail"]
    assert "[transport] max_missed sets how many" in log.events[-1]["detail"]      # the rule's own setting
    assert log.size == 82                                     # tick 81 predicted its sample, 82 lost the link
    assert log["flags"][81] & 1 and not log["flags"][:81].any()
    assert tr.counters.timeouts == 2


def run_tampered(direction: str, ftype: int, seed: int):
    """A 1-s run against a board whose link corrupts, drops or inserts bytes in one frame out
    of four in ``direction`` ('tx': board to host, 'rx': host to board), from the first tick."""
    tamper = FrameTamper("mixed", every=4, frame_len=P.wire_length(ftype), first=1, seed=seed)
    exp = brat(1.0)
    faults_before_write(exp, {0: lambda tr: tr.board.set(f"tamper_{direction}", tamper)})
    log = loop.run(exp)
    board = exp.transport.board
    return exp, board, board.get(f"tamper_{direction}"), log


def test_corrupted_states_are_all_rejected_and_counted():
    exp, board, tamper, log = run_tampered("tx", P.STATE, seed=1)
    tr, c = exp.transport, exp.transport.counters
    assert metrics.summarize(log)["status"] == "completed"          # one lost STATE at a time is no lost link
    assert tamper.hits >= 40
    assert tamper.hits <= c.crc_errors <= 2 * tamper.hits           # an inserted 0x00 makes two bad pieces
    assert c.frames_received == board.frames_sent - tamper.hits
    # Each one a missing sample, at once -- but the last: it answers the safe stop's COMMAND
    # (the tamper hits frames 1, 5, ..., 201 of the 202 the run's COMMANDs are answered with).
    assert c.timeouts == tamper.hits - 1
    # Every sample the loop used is one the board sent, bit for bit: no corrupt frame was accepted.
    sent = {tuple(tr.calibration.to_radians(counts)) for counts in board_counts(board)}
    y = log["y"]
    used = ~np.isnan(y).any(axis=1)
    assert all(tuple(row) in sent for row in y[used])
    assert np.count_nonzero(~used) == [e["kind"] for e in log.events].count("nan_measurement") == c.timeouts


def test_corrupted_commands_are_rejected_by_the_board_and_reported():
    exp, board, tamper, log = run_tampered("rx", P.COMMAND, seed=2)
    tr = exp.transport
    assert metrics.summarize(log)["status"] == "completed"
    assert tamper.hits >= 40
    assert tamper.hits <= board.crc_errors <= 2 * tamper.hits
    assert board.crc_errors - 2 <= tr.board_status.crc_errors <= board.crc_errors   # what its STATEs said
    assert tr.board_status.flags_seen & P.FLAG_CRC_ERROR
    # each lost COMMAND a missing STATE -- but the last, the safe stop's, which no tick reads
    assert tr.counters.crc_errors == 0 and tr.counters.timeouts == tamper.hits - 1
    # Every COMMAND the board applied is one the host sent.
    host = {P.duties(u / tr.full_scale) for u in log["u"]} | {(0,) * 6}
    assert all(duties in host for _, _, duties in board.received)


def test_duty_limits_are_never_exceeded_whatever_the_controller_asks():
    exp = brat()
    tr = exp.transport
    tr.open()
    try:
        tr.read()
        tr.write(np.array([np.nan, np.inf, -np.inf, 1e9, -0.1, 0.0]))
        tr.read()
        assert tr.board.received[-1][2] == (0, 1000, -1000, 1000, -249, 0)
    finally:
        tr.close()

    # A controller far beyond the motors (no torque limit before the transport): duties saturate.
    exp = build(Scenario.load(BRAT, {"duration": 0.5, "actuation": {"mode": "joints", "limit": 1e3},
                                     "controller": {"name": "adrc", "bandwidth": 60.0},
                                     "transport": {"name": "serial", "emulate": "python"}}))
    log = loop.run(exp)
    board = exp.transport.board
    assert np.max(np.abs(log["u"])) > 10 * exp.transport.full_scale
    received = np.array([d for _, _, d in board.received])
    assert np.max(np.abs(received)) == P.DUTY_FULL
    assert board.max_abs_output <= 1.0


def test_a_lost_link_is_declared_after_10_ms_of_silence_unless_max_missed_is_set():
    """The default max_missed is a time, so that 1 kHz does not lose the link after 2 ms."""
    at = lambda period, **kw: brat(emulate="", port="unused", control_period=period, **kw).transport.max_missed
    assert (at(0.005), at(0.002), at(0.001), at(0.0005)) == (2, 5, 10, 20)
    assert at(0.001, max_missed=3) == 3
    with pytest.raises(ConfigError, match="max_missed"):
        brat(emulate="", port="unused", max_missed=0)


# --- faults on the wall clock ---------------------------------------------------------------------

@pytest.mark.parametrize("fault", ["vanish", "mute"])
def test_on_the_wall_clock_a_lost_link_is_a_safe_stop_within_a_second(fault):
    exp = brat(3.0, clock="realtime", max_missed=100)         # half a second of silence: a lost link
    tr = exp.transport
    when = {}

    def inject(tr):
        when["at"] = time.perf_counter()
        if fault == "vanish":
            tr.board.call("vanish")
        else:
            tr.board.set("answering", False)
    faults_before_write(exp, {40: inject})
    log = loop.run(exp)
    assert log.events[-1]["kind"] == "safe_stop" and log.size < 3.0 / PERIOD
    assert tr.stopped_at - when["at"] < 1.0
