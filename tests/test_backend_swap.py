"""One scenario (tests/data/swap.toml: the Brat on a stand, 2 s at 200 Hz), four backends: the
simulator, the serial board emulated in Python, the real firmware on simavr, and emulated CAN
actuators. Swapping the transport must not change how well the loop (eq. 12 observer, eq. 13
controller) tracks, beyond what the backend itself explains.

Metrics: ``pos`` = RMS over t >= 1 s of the joint position tracking error ||q - q*|| (the
reference is 0.81 rad RMS), ``bound`` = the tracking bound of framework/metrics.py (max of
||(q - q*, q' - q'*)|| over the last second; the velocity error dominates it).

Each backend is compared with a deterministic simulated model of what it does differently,
so that the tolerance only has to cover what the model leaves out:

- serial (Python board) vs ``board model``: the Plant stepped through the board's own
  BoardPlant (the DC motor: torque = tau_s (duty - w / w_0), back-EMF 0.061 N m s/rad, versus
  a pure torque on the simulator), its duties in 1/1000 (COMMAND), its positions read as
  10-bit ADC counts through the calibration (4.6 mrad a count: round(q / 0.004602)), and one
  period old (a STATE answers the previous COMMAND, so y_k = q((k-1)T)). Left out: the
  sample is not exactly one period old (the COMMAND arrives 0.1-1 ms after the tick, the
  STATE is assembled then, from a plant stepped in 1 ms steps), and the pacing jitter. With
  a quantised, delayed measurement the loop limit-cycles on the ADC steps (plain simulator
  0.0004 rad, with ADC steps 0.0023, with the delay as well ~0.008): a limit cycle whose
  amplitude is a few counts and whose phase depends on sub-millisecond timing, so run to run
  ``pos`` varies by +-10 % and ``bound`` by +-15 % (measured). Tolerance: ``pos`` and
  ``bound`` within a factor 1.5 of the model.
- serial (firmware on simavr) vs ``board model`` with 8-bit PWM (OCR = |d| 255 / 1000, one
  step of 1.6 mN m instead of 0.4): also left out, the harness steps board and plant in
  1.024-ms lockstep (one PWM period), so a COMMAND acts up to 1 ms later than on the Python
  board -- measured, ``pos`` 0.0094-0.0100 and ``bound`` 0.70-0.73 rad against the Python
  board's 0.0072-0.0084 and 0.40-0.44. Tolerance: ``pos`` within a factor 1.5 of the model,
  ``bound`` within a factor 2.
- CAN (``sample = "poll"``: the position at the tick, torque actuators, no back-EMF) vs
  ``CAN model``: the simulator with the motors' position resolution (16 bits over 25 rad:
  0.38 mrad), their 12-bit torques (5.9 mN m) and each command acting 1 ms after its sample
  (the poll round trip plus the computation, docs/can.md); model ``pos`` 0.00062, ``bound``
  0.054. Left out: the joints sampled one after another, the latency's spread. Measured on
  runs without a missed reply: ``pos`` 0.00069-0.00073, ``bound`` 0.064-0.087 (the bound is
  a velocity peak, sensitive to the latency: 0.5 ms gives 0.041, 1.5 ms 0.082). One motor
  silenced for one tick (three timeouts: the wait for its reply delays two commands) costs
  1.3 times ``pos`` and 2.9 times ``bound``: such a run counts as starved. Tolerance:
  ``pos`` within a factor 1.5 of the model, ``bound`` within a factor 2.

A real break is far outside these: a stale measurement of three periods, or one joint's
calibration sign flipped, multiplies ``pos`` by more than 3 (and a wrong sign makes the loop
unstable: ~8 rad); test_the_tolerances_catch_a_stale_or_mis_signed_measurement checks it on
the model. (On the emulated boards a wrong sign must be the host's alone: the emulator reads
the same calibration file, so a sign flipped in that file is consistent at both ends.)

Wall clock on a shared 2-core machine: a paced run whose pacer missed more than
``STARVED_MISSES`` deadlines or whose transport timed out more than ``STARVED_TIMEOUTS``
times was starved of the processor, not broken; it is repeated, at most ``ATTEMPTS`` runs in
all, and the last one is judged whatever its report. The tolerances are never widened.
"""

from __future__ import annotations

import itertools
import os
from collections import deque
from pathlib import Path

import numpy as np
import pytest

from biped_adrc import loop, metrics
from biped_adrc.motor import DCMotor, DCMotorParams
from biped_adrc.plugins.transports.arduino import protocol
from biped_adrc.plugins.transports.arduino.board_model import BoardPlant
from biped_adrc.plugins.transports.arduino.calibration import Calibration
from biped_adrc.plugins.transports.arduino.simavr_board import ToolchainMissing, build_firmware, build_harness
from biped_adrc.realtime import Pacer
from biped_adrc.scenario import Scenario, build
from biped_adrc.types import Measurement

SWAP = str(Path(__file__).resolve().parent / "data" / "swap.toml")
IN_CI = os.environ.get("CI", "").lower() == "true"
TICKS = 401                      # 2 s at 200 Hz, both ends included
SECOND_HALF = 1.0                # s: the metrics' window starts here
ADC_STEP = 0.004602              # rad a count (plugins/transports/arduino/brat_calibration.toml)
CAN_STEP = 25.0 / 65535          # rad: the AK80-6's 16-bit position over +-12.5 rad
CAN_TORQUE_STEP = 24.0 / 4095    # N m: its 12-bit torque over +-12 N m
CAN_LATENCY = 0.001              # s from the poll's sample to the command acting (docs/can.md)
ATTEMPTS = 3
STARVED_MISSES = 5               # deadlines missed by more than half a period, of 401
STARVED_TIMEOUTS = 1             # late or missing replies (CAN: per joint), of 401 ticks
_channels = itertools.count()


def scenario(**transport):
    return build(Scenario.load(SWAP, {"transport": transport})) if transport else build(Scenario.load(SWAP))


def position_rms(log) -> float:
    keep = log["t"] >= SECOND_HALF - 1e-9
    e = (log["q_true"] - log["q_ref"])[keep]
    return float(np.sqrt(np.mean(np.sum(e ** 2, axis=1))))


def measured(log) -> dict:
    s = metrics.summarize(log)
    return {"status": s["status"], "ticks": log.size, "pos": position_rms(log), "bound": s["tracking_bound"]}


def run_sim(**transport) -> dict:
    return measured(loop.run(scenario(name="sim", **transport)))


def run_board_model(delay: int = 1, pwm_levels: int = protocol.DUTY_FULL, sign_flip: int | None = None) -> dict:
    """The simulator seen through the serial board, deterministically: DC motors driven by
    duties in 1/``pwm_levels`` of full scale, positions as ADC counts through the shipped
    calibration, ``delay`` periods old (1: a STATE answers the previous COMMAND).
    ``sign_flip``: the host believes that joint's sign is the opposite (a calibration error)."""
    exp = scenario(name="sim")
    tr, ctx = exp.transport, exp.context
    joints = tuple(ctx.nominal.names[i] for i in ctx.actuated)
    cal = Calibration.load(None, joints)
    board = BoardPlant(tr.plant, cal, DCMotor(DCMotorParams()))
    full = board.motor.full_scale_torque
    host_sign = np.ones(len(joints))
    if sign_flip is not None:
        host_sign[sign_flip] = -1.0
    samples: deque = deque(maxlen=delay + 1)
    read = tr.read

    def read_through_adc():
        m = read()
        samples.append(host_sign * cal.to_radians(cal.to_counts(m.true_q)))
        return Measurement(m.t, samples[0].copy(), m.true_q, m.true_v, m.tip_forces)

    def write_as_duty(u):
        duty = np.asarray(protocol.duties(np.asarray(u) / full), dtype=float) / protocol.DUTY_FULL
        board.step(np.rint(duty * pwm_levels) / pwm_levels, ctx.period)

    tr.read, tr.write = read_through_adc, write_as_duty
    return measured(loop.run(exp))


def run_can_model(latency: float = CAN_LATENCY) -> dict:
    """The simulator seen through MIT torque actuators polled at the tick: positions in
    steps of CAN_STEP, torques in steps of CAN_TORQUE_STEP, each command acting ``latency``
    after the sample it answers (the previous torque is held until then)."""
    exp = scenario(name="sim", quantization=CAN_STEP)
    plant, period = exp.transport.plant, exp.context.period
    held = np.zeros(exp.context.m)

    def write_late(u):
        nonlocal held
        if latency > 0:
            plant.step(held, latency, latency)
        held = np.rint(np.asarray(u) / CAN_TORQUE_STEP) * CAN_TORQUE_STEP
        plant.step(held, period - latency, period - latency)

    exp.transport.write = write_late
    return measured(loop.run(exp))


def run_paced(**transport) -> tuple[dict, list]:
    """A paced run, repeated (at most ATTEMPTS in all) while the machine starves it; the
    last run's metrics and every run's (missed deadlines, timeouts)."""
    reports = []
    for _ in range(ATTEMPTS):
        exp = scenario(**transport)
        pacer = Pacer(exp.context.period)
        log = loop.run(exp, pacer=pacer)
        missed, timeouts = pacer.report()["missed_deadlines"], exp.transport.counters.timeouts
        reports.append((missed, timeouts))
        if missed <= STARVED_MISSES and timeouts <= STARVED_TIMEOUTS:
            break
    return measured(log), reports


def need_simavr() -> None:
    try:
        build_harness()
        build_firmware(1_000_000)
    except ToolchainMissing as exc:
        if IN_CI:
            pytest.fail(f"CI must build and run the firmware: {exc}")
        pytest.skip(str(exc))


def assert_close(name: str, got: dict, model: dict, pos_factor: float, bound_factor: float, reports=()) -> None:
    why = (f"{name}: pos {got['pos']:.5f} rad, bound {got['bound']:.4f} (model pos {model['pos']:.5f}, "
           f"bound {model['bound']:.4f}); (missed deadlines, timeouts) per attempt {list(reports)}")
    assert got["status"] == "completed" and got["ticks"] == TICKS, why
    assert model["pos"] / pos_factor < got["pos"] < model["pos"] * pos_factor, why
    assert model["bound"] / bound_factor < got["bound"] < model["bound"] * bound_factor, why


@pytest.fixture(scope="module")
def sim() -> dict:
    return run_sim()


# --- the models, deterministic --------------------------------------------------------------------

def test_what_each_difference_costs_on_the_simulator(sim):
    """The ladder from the plain simulator to the board model: each step costs, in the
    direction its physics says, so that comparing a backend with its model is sharper than
    with the plain simulator."""
    quantised = run_sim(quantization=ADC_STEP)
    board = run_board_model()
    fresh_board = run_board_model(delay=0)
    fine_can = run_sim(quantization=CAN_STEP)
    assert sim["status"] == "completed" and sim["pos"] < 0.001          # 0.81 rad RMS reference
    assert quantised["pos"] > 3 * sim["pos"]                              # ADC steps: a limit cycle
    assert board["pos"] > 1.3 * fresh_board["pos"]                       # the one-period delay: 0.0082 vs 0.0056
    assert sim["pos"] <= fine_can["pos"] < 2 * sim["pos"]                # 0.38 mrad: nearly nothing


def test_the_tolerances_catch_a_stale_or_mis_signed_measurement():
    """The serial tolerance (factor 1.5 on ``pos``) must reject a measurement three periods
    old and a calibration whose sign is wrong on one joint."""
    board = run_board_model()
    stale = run_board_model(delay=3)
    flipped = run_board_model(sign_flip=0)
    assert stale["status"] != "completed" or not stale["pos"] < 1.5 * board["pos"], stale
    assert flipped["status"] != "completed" or not flipped["pos"] < 1.5 * board["pos"], flipped


# --- the backends, paced ----------------------------------------------------------------------

def test_serial_python_board_tracks_like_its_model():
    got, reports = run_paced(name="serial", emulate="python")
    assert_close("serial/python", got, run_board_model(), 1.5, 1.5, reports)


def test_serial_simavr_firmware_tracks_like_its_model():
    need_simavr()
    got, reports = run_paced(name="serial", emulate="simavr")
    assert_close("serial/simavr", got, run_board_model(pwm_levels=255), 1.5, 2.0, reports)


def test_can_emulated_actuators_track_like_their_model():
    got, reports = run_paced(name="can", emulate=True, channel=f"swap-{next(_channels)}")
    assert_close("can/poll", got, run_can_model(), 1.5, 2.0, reports)
