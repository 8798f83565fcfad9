"""The serial transport against the Python board on a real pty (pyserial on the slave side),
the Brat plant behind it: handshake, the board's protocol behaviour, a paced 200-Hz run that
tracks, a vanishing or silent device, corrupted links, duty limits."""

import os
import threading
import time
import tty
from pathlib import Path

import numpy as np
import pytest
import serial

from biped_adrc import loop, metrics
from biped_adrc.errors import ConfigError
from biped_adrc.motor import DCMotor, DCMotorParams
from biped_adrc.plugins.transports.arduino import protocol as P
from biped_adrc.plugins.transports.arduino.board_model import BoardPlant
from biped_adrc.plugins.transports.arduino.calibration import Calibration
from biped_adrc.plugins.transports.arduino.python_board import FrameTamper, PythonBoard
from biped_adrc.realtime import Pacer
from biped_adrc.scenario import Scenario, build
from biped_adrc.transport import State, TransportError

BRAT = str(Path(__file__).resolve().parents[1] / "framework" / "scenarios" / "brat_hil.toml")
JOINTS = ("hip_L", "knee_L", "ankle_L", "hip_R", "knee_R", "ankle_R")
PERIOD = 0.005
# Corrupted links run at 100 Hz: one lost frame in four, and a reply the scheduler delays on a
# loaded machine, must not make two misses in a row (a lost link) by chance.
FAULT_PERIOD = 0.01


def brat(duration=1.0, **transport):
    table = {"name": "serial", "emulate": "python", **transport}
    return build(Scenario.load(BRAT, {"duration": duration, "transport": table}))


def own_board(exp, **kw) -> PythonBoard:
    """A board on the scenario's plant that the test holds (fault injection); the transport
    opens its pty as it would open a real board's port."""
    cal = Calibration.load(None, JOINTS)
    return PythonBoard(BoardPlant(exp.context.plant, cal, DCMotor(DCMotorParams())), **kw).start()


def run_paced(exp, at=None, action=None):
    """loop.run at the scenario's period; ``action()`` runs ``at`` seconds into the run."""
    pacer = Pacer(exp.context.period)
    timer = None
    if action is not None:
        timer = threading.Timer(at, action)
        timer.start()
    try:
        log = loop.run(exp, pacer=pacer)
    finally:
        if timer is not None:
            timer.cancel()
    return log, pacer


def read_frame(port: serial.Serial, decoder: P.StreamDecoder, timeout=0.5):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        frames = decoder.feed(port.read(max(1, port.in_waiting)))
        if frames:
            assert len(frames) == 1
            return frames[0]
    raise AssertionError("no frame from the board")


def board_counts(board):
    """Every STATE's ADC counts the board sent, as tuples."""
    return {fields[:6] for _, ftype, fields in board.sent if ftype == P.STATE}


# --- the board on its own ---------------------------------------------------------------------

def test_python_board_speaks_the_protocol():
    exp = brat(emulate="", port="unused")
    cal = Calibration.load(None, JOINTS)
    # WATCHDOG aside: a test thread the machine holds up for 50 ms between two COMMANDs trips it.
    flags = lambda state: state.fields[7] & ~P.FLAG_WATCHDOG
    board = own_board(exp)
    try:
        port = serial.Serial(board.slave_path, 1_000_000, timeout=0.05)
        dec = P.StreamDecoder()
        port.write(P.encode(0, P.HELLO, 2))
        ack = read_frame(port, dec)
        assert ack.type == P.HELLO_ACK and ack.fields[:4] == (2, 1, 2, 6)

        # version 2: a POLL before any COMMAND is answered at once, IDLE (outputs zero since reset)
        port.write(P.encode(9, P.POLL))
        st = read_frame(port, dec)
        assert st.type == P.STATE and st.fields[-1] == 9 and flags(st) == P.FLAG_IDLE

        # the counts of the plant's angles (at rest: zero outputs since reset)
        port.write(P.encode(1, P.COMMAND, *(0,) * 6))
        st = read_frame(port, dec)
        assert st.type == P.STATE and st.fields[-1] == 1 and flags(st) == 0
        q, _ = board.truth()
        assert np.all(np.abs(np.array(st.fields[:6]) - cal.to_counts(q)) <= 2)     # the feet sag slowly

        # clamping, 8-bit PWM and direction pins (docs/protocol.md, board side)
        port.write(P.encode(2, P.COMMAND, 2000, -32768, 500, -500, 0, 1))
        st = read_frame(port, dec)
        assert st.type == P.STATE and st.fields[-1] == 2 and flags(st) == 0
        assert board.ocr.tolist() == [255, 255, 127, 127, 0, 0]
        assert board.direction.tolist() == [False, True, False, True, False, False]
        assert np.allclose(board.outputs, [1, -1, 127 / 255, -127 / 255, 0, 0])

        # a corrupt frame: counted, flagged in the next STATE, not applied
        bad = bytearray(P.encode(2, P.COMMAND, 0, 0, 0, 0, 0, 0))
        bad[5] ^= 0x40
        port.write(bytes(bad) + P.encode(3, P.COMMAND, 100, 0, 0, 0, 0, 0))
        st = read_frame(port, dec)
        assert st.fields[-1] == 3 and flags(st) == P.FLAG_CRC_ERROR and st.fields[8] == 1
        assert board.ocr[0] == 25 and [seq for _, seq, _ in board.received][-2:] == [2, 3]

        # a frame of a type the host never sends is rejected too
        port.write(P.encode(4, P.STATE, *(0,) * 10) + P.encode(5, P.COMMAND, *(0,) * 6))
        st = read_frame(port, dec)
        assert flags(st) == P.FLAG_CRC_ERROR and st.fields[8] == 2

        # a run longer than any frame: dropped up to the next delimiter (bounded memory)
        port.write(b"\x07" * 200 + b"\x00" + P.encode(6, P.COMMAND, *(0,) * 6))
        st = read_frame(port, dec)
        assert st.fields[-1] == 6 and flags(st) == P.FLAG_CRC_ERROR | P.FLAG_OVERFLOW and st.fields[8] == 3
        assert len(board.decoder._buf) <= P.MAX_FRAME

        # 50 ms without a COMMAND: outputs zero, WATCHDOG reported in the next STATE
        port.write(P.encode(7, P.COMMAND, 800, 800, 800, 800, 800, 800))
        assert flags(read_frame(port, dec)) == 0
        trips = board.watchdog_trips
        time.sleep(0.035)
        assert board.watchdog_trips == trips and np.all(board.ocr == 204)
        time.sleep(0.04)
        assert board.watchdog_trips == trips + 1 and np.all(board.outputs == 0)
        port.write(P.encode(8, P.COMMAND, *(0,) * 6))
        assert read_frame(port, dec).fields[7] == P.FLAG_WATCHDOG

        # COMMAND_QUIET: applied, not answered; it feeds the watchdog as a COMMAND does; a POLL
        # is answered with the counts of the plant and the POLL's seq
        trips = board.watchdog_trips
        port.write(P.encode(10, P.COMMAND_QUIET, 400, -400, 0, 0, 0, 0))
        time.sleep(0.03)
        assert port.in_waiting == 0 and board.ocr[:2].tolist() == [102, 102]
        assert board.direction[:2].tolist() == [False, True] and board.received[-1][1] == 10
        port.write(P.encode(11, P.COMMAND_QUIET, 400, -400, 0, 0, 0, 0))
        time.sleep(0.03)                                         # 60 ms after the first quiet one
        port.write(P.encode(12, P.POLL))
        st = read_frame(port, dec)
        assert st.type == P.STATE and st.fields[-1] == 12 and st.fields[7] == 0
        assert board.watchdog_trips == trips and board.ocr[0] == 102
        q, _ = board.truth()
        assert np.all(np.abs(np.array(st.fields[:6]) - cal.to_counts(q)) <= 2)
        port.close()
    finally:
        board.stop()
    assert not board.running


# --- lifecycle and errors ---------------------------------------------------------------------

def test_handshake_and_first_state():
    exp = brat()
    tr = exp.transport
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
        assert time.monotonic() - t0 < 0.6
    finally:
        os.close(master)
        os.close(slave)

    exp = brat(emulate="", port="unused")
    board = own_board(exp, version=3)
    try:
        with pytest.raises(TransportError, match="protocol version 3, this host versions 1 to 2"):
            brat(emulate="", port=board.slave_path).transport.open()
    finally:
        board.stop()
    board = own_board(exp, version=1)                           # a version-1 board: no POLL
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


# --- closed loop --------------------------------------------------------------------------------

def position_rms(log, t0):
    keep = log["t"] >= t0 - 1e-9
    e = (log["q_true"] - log["q_ref"])[keep]
    return float(np.sqrt(np.mean(np.sum(e ** 2, axis=1))))


@pytest.mark.parametrize("baud, sample", [(1_000_000, "reply"), (115_200, "reply"), (1_000_000, "poll")])
def test_brat_tracks_at_200_hz_like_the_simulation(baud, sample):
    exp = brat(2.0, baud=baud, sample=sample)
    log, pacer = run_paced(exp)
    s = metrics.summarize(log)
    tr = exp.transport
    assert s["status"] == "completed" and log.size == 401
    assert abs(pacer.report()["achieved_rate_hz"] - 200.0) < 1.0
    # At 115200 the exchange takes 3.8 of the 5 ms: a reply held up > 1 ms is late (a timeout).
    assert tr.counters.timeouts <= 0.05 * log.size and tr.counters.crc_errors == 0
    if sample == "poll":                     # one POLL a read, every COMMAND of the run quiet
        assert len(tr.board.polls) == log.size and tr.stale_states <= tr.counters.timeouts
        assert [ftype for _, ftype, _ in tr.board.sent].count(P.STATE) == log.size + 2   # + activation, stop
    assert np.isfinite(s["tracking_bound"]) and np.isfinite(s["estimation_bound"])
    # The same scenario simulated, without and with the ADC's quantisation (4.6 mrad a count).
    sim = loop.run(build(Scenario.load(BRAT, {"duration": 2.0, "transport": {"name": "sim"}})))
    sim_q = loop.run(build(Scenario.load(BRAT, {"duration": 2.0, "transport": {
        "name": "sim", "quantization": 0.004602}})))
    ref_rms = float(np.sqrt(np.mean(np.sum(log["q_ref"][log["t"] >= 1.0] ** 2, axis=1))))
    hil, simq = position_rms(log, 1.0), position_rms(sim_q, 1.0)
    rms, rms_sim = s["rms_tracking"], metrics.summarize(sim)["rms_tracking"]
    # Measured, position error over the second second: sim 0.0003 rad, sim with ADC steps 0.0067,
    # this 0.014 (1 Mbaud) / 0.021 (115200) -- the extra is the one-period-old measurement --
    # against a reference of 0.81 rad RMS; RMS tracking error (positions and velocities, the
    # start-up included) 1.1 against the sim's 0.88. 'poll' (a fresh sample): 0.0066 and 0.95.
    why = f"position RMS {hil:.4f} (sim with ADC steps {simq:.4f}), tracking RMS {rms:.3f} (sim {rms_sim:.3f})"
    assert hil < 0.1 * ref_rms and hil < 15 * simq, why
    assert rms < 1.5 * rms_sim, why


# --- faults ---------------------------------------------------------------------------------------

def test_device_vanishing_is_a_safe_stop_within_two_periods_and_the_log_is_kept():
    probe = brat(1.0, emulate="", port="unused")
    board = own_board(probe)
    exp = build(Scenario.load(BRAT, {"duration": 1.0, "transport": {"name": "serial", "port": board.slave_path}}))
    # the board drives the plant of `probe`; this experiment only talks to it
    try:
        log, pacer = run_paced(exp, at=0.4, action=board.vanish)
    finally:
        board.stop()
    tr = exp.transport
    assert [e["kind"] for e in log.events][-1] == "safe_stop" and "vanished" in log.events[-1]["detail"]
    assert board.vanished_at is not None and tr.stopped_at is not None
    assert 0.0 < tr.stopped_at - board.vanished_at <= 2 * PERIOD
    vanished_tick = (board.vanished_at - pacer.t0) / PERIOD
    assert vanished_tick - 2 <= log.size <= vanished_tick + 2
    held = (log["flags"] & 1).astype(bool)                     # samples a timeout replaced, if any
    assert np.count_nonzero(held) <= 2
    assert np.all(np.isfinite(log["y"][~held])) and np.all(np.isfinite(log["u"]))   # the log up to then
    assert np.allclose(np.diff(log["t"]), PERIOD)
    assert tr.state is State.UNCONFIGURED


def test_a_board_that_stops_answering_is_a_lost_link_after_two_periods():
    probe = brat(1.0, emulate="", port="unused")
    board = own_board(probe)
    exp = build(Scenario.load(BRAT, {"duration": 1.0, "transport": {"name": "serial", "port": board.slave_path}}))
    silent_at = []

    def mute():
        board.answering = False
        silent_at.append(time.perf_counter())

    try:
        log, pacer = run_paced(exp, at=0.4, action=mute)
    finally:
        board.stop()
    tr = exp.transport
    kinds = [e["kind"] for e in log.events]
    assert kinds[-2:] == ["nan_measurement", "safe_stop"] and "for 2 periods" in log.events[-1]["detail"]
    # the last COMMAND before the silence may still be answered; then two periods without a STATE
    assert 2 * PERIOD - 0.001 <= tr.lost_at - silent_at[0] <= 3 * PERIOD + 0.005
    assert tr.counters.timeouts >= 2
    assert log["flags"][-1] & 1                               # the first miss: the sample predicted


def run_tampered(direction: str, ftype: int, seed: int):
    """A 1-s paced run against a board whose link corrupts, drops or inserts bytes in one
    frame out of four in ``direction`` ('tx': board to host, 'rx': host to board)."""
    board = own_board(brat(emulate="", port="unused"))
    tamper = FrameTamper("mixed", every=4, frame_len=P.wire_length(ftype), first=3, seed=seed)
    setattr(board, f"tamper_{direction}", tamper)
    exp = build(Scenario.load(BRAT, {"duration": 1.0, "transport": {
        "name": "serial", "port": board.slave_path, "control_period": FAULT_PERIOD}}))
    try:
        log, _ = run_paced(exp)
    finally:
        board.stop()
    return exp, board, tamper, log


def test_corrupted_states_are_all_rejected_and_counted():
    exp, board, tamper, log = run_tampered("tx", P.STATE, seed=1)
    tr, c = exp.transport, exp.transport.counters
    assert metrics.summarize(log)["status"] == "completed"          # one lost STATE at a time is no lost link
    assert tamper.hits >= 20
    assert tamper.hits <= c.crc_errors <= 2 * tamper.hits           # an inserted 0x00 makes two bad pieces
    assert board.frames_sent - tamper.hits - 2 <= c.frames_received <= board.frames_sent - tamper.hits
    assert c.timeouts >= tamper.hits - 2
    # Every sample the loop used is one the board sent, bit for bit: no corrupt frame was accepted.
    sent = {tuple(tr.calibration.to_radians(counts)) for counts in board_counts(board)}
    y = log["y"]
    used = ~np.isnan(y).any(axis=1)
    assert all(tuple(row) in sent for row in y[used])
    assert np.count_nonzero(~used) == [e["kind"] for e in log.events].count("nan_measurement")


def test_corrupted_commands_are_rejected_by_the_board_and_reported():
    exp, board, tamper, log = run_tampered("rx", P.COMMAND, seed=2)
    tr = exp.transport
    assert metrics.summarize(log)["status"] == "completed"
    assert tamper.hits >= 20
    assert tamper.hits <= board.crc_errors <= 2 * tamper.hits
    assert board.crc_errors - 2 <= tr.board_status.crc_errors <= board.crc_errors   # what its STATEs said
    assert tr.board_status.flags_seen & P.FLAG_CRC_ERROR
    assert tr.counters.crc_errors == 0 and tr.counters.timeouts >= tamper.hits - 2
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
    log, _ = run_paced(exp)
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
