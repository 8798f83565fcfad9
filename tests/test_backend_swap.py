"""One scenario (tests/data/swap.toml: the Brat on a stand, 2 s at 200 Hz), four backends: the
simulator, the serial board emulated in Python, the real firmware on simavr, and emulated CAN
actuators. Swapping the transport must not change how well the loop (eq. 12 observer, eq. 13
controller) tracks, beyond what the backend itself explains.

The emulated backends run in lockstep (framework/core/clock.py): each emulator advances its plant
(simavr its AVR cycles) one control period per command and the host waits for every answer,
so a run depends on nothing but the scenario -- the same on any machine, under any load,
and two runs give the same log to the last bit. The bytes and frames are those of the real
links (the serial protocol through a pty, the firmware on simavr, MIT frames through
python-can); only the waiting differs from a real-time run.

Metrics: ``pos`` = RMS over t >= 1 s of the joint position tracking error ||q - q*|| (the
reference is 0.81 rad RMS), ``bound`` = the tracking bound of framework/analysis/metrics.py (max of
||(q - q*, q' - q'*)|| over the last second; the velocity error dominates it).

Each backend is compared with a deterministic simulated model of what it does differently,
so that the tolerance only has to cover what the model leaves out:

- serial (Python board) vs ``board model``: the Plant stepped through the board's own
  BoardPlant (the DC motor: torque = tau_s (duty - w / w_0), back-EMF 0.061 N m s/rad, versus
  a pure torque on the simulator), its duties in 1/1000 (COMMAND), its positions read as
  10-bit ADC counts through the calibration (4.6 mrad a count: round(q / 0.004602)), and one
  period old (a STATE answers the previous COMMAND, so y_k = q((k-1)T)). Left out: the
  COMMAND's byte time (0.19 ms at 1 Mbaud: its duty acts that much after the tick, and its
  STATE samples then) and the board's 1-ms physics steps. Measured: ``pos`` 0.00820 against
  the model's 0.00817, ``bound`` 0.403 against 0.438. Tolerance: both within a factor 1.15.
- serial (firmware on simavr) vs ``board model`` with 8-bit PWM (OCR = |d| 255 / 1000, one
  step of 1.6 mN m instead of 0.4): also left out, the PWM itself (the plant is driven by the
  pins' average over each step of at most 1.024 ms, not by a constant duty) and the
  firmware's own latency. Measured: ``pos`` 0.00942 against 0.00848, ``bound`` 0.573 against
  0.525. Tolerance: both within a factor 1.3.
- CAN (``sample = "poll"``: the position at the tick, torque actuators, no back-EMF) vs
  ``CAN model``: the simulator with the motors' position resolution (16 bits over 25 rad:
  0.38 mrad), their 12-bit torques (5.9 mN m) and each command acting 1 ms after its sample
  (the poll round trip plus the computation, docs/can.md); model ``pos`` 0.00062, ``bound``
  0.054. Left out: the joints sampled one after another on the modelled bus (each frame
  queues behind the others), so each joint's latency differs. Measured: ``pos`` 0.00070,
  ``bound`` 0.064. Tolerance: ``pos`` within a factor 1.25, ``bound`` within 1.4.

A real break is far outside these: a stale measurement of three periods, or one joint's
calibration sign flipped, multiplies ``pos`` by more than 3 (and a wrong sign makes the loop
unstable: ~8 rad); test_the_tolerances_catch_a_stale_or_mis_signed_measurement checks it on
the model. (On the emulated boards a wrong sign must be the host's alone: the emulator reads
the same calibration file, so a sign flipped in that file is consistent at both ends.)

On the realtime clock, each emulated backend must run the scenario at 200 Hz to the end
with no safe stop when its link may miss many periods (``max_missed`` = 100: half a second);
what it tracks then depends on the machine, so nothing else is asserted (its rate, misses
and jitter are benchmarks: ``biped-adrc bench --transport``).
"""

from __future__ import annotations

import itertools
import os
from collections import deque
from pathlib import Path

import numpy as np
import pytest

from biped_adrc.analysis import metrics
from biped_adrc.core import loop
from biped_adrc.core.clock import Clock
from biped_adrc.core.types import Measurement
from biped_adrc.model.actuators.dc_motor import DCMotor, DCMotorParams
from biped_adrc.plugins.transports.arduino import protocol
from biped_adrc.plugins.transports.arduino.board_model import BoardPlant
from biped_adrc.plugins.transports.arduino.calibration import Calibration
from biped_adrc.plugins.transports.arduino.simavr_board import ToolchainMissing, build_firmware, build_harness
from biped_adrc.run.scenario import Scenario, build

SWAP = str(Path(__file__).resolve().parent / "data" / "swap.toml")
IN_CI = os.environ.get("CI", "").lower() == "true"
TICKS = 401                      # 2 s at 200 Hz, both ends included
SECOND_HALF = 1.0                # s: the metrics' window starts here
ADC_STEP = 0.004602              # rad a count (plugins/transports/arduino/brat_calibration.toml)
CAN_STEP = 25.0 / 65535          # rad: the AK80-6's 16-bit position over +-12.5 rad
CAN_TORQUE_STEP = 24.0 / 4095    # N m: its 12-bit torque over +-12 N m
CAN_LATENCY = 0.001              # s from the poll's sample to the command acting (docs/can.md)
PATIENT = 100                    # max_missed on the realtime clock: half a second of silence
_channels = itertools.count()
BACKENDS = {"serial/python": {"name": "serial", "emulate": "python"},
            "serial/simavr": {"name": "serial", "emulate": "simavr"},
            "can/poll": {"name": "can", "emulate": True}}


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


def transport_of(backend: str) -> dict:
    table = dict(BACKENDS[backend])
    if table["name"] == "can":
        table["channel"] = f"swap-{next(_channels)}"
    return table


def run_emulated(backend: str, **more):
    """One run of the scenario on an emulated backend (lockstep unless ``clock`` is given):
    (metrics, log, transport)."""
    if backend == "serial/simavr":
        need_simavr()
    exp = scenario(**transport_of(backend), **more)
    log = loop.run(exp)
    return measured(log), log, exp.transport


def need_simavr() -> None:
    try:
        build_harness()
        build_firmware(1_000_000)
    except ToolchainMissing as exc:
        if IN_CI:
            pytest.fail(f"CI must build and run the firmware: {exc}")
        pytest.skip(str(exc))


def assert_close(name: str, got: dict, model: dict, pos_factor: float, bound_factor: float) -> None:
    why = (f"{name}: pos {got['pos']:.5f} rad, bound {got['bound']:.4f} (model pos {model['pos']:.5f}, "
           f"bound {model['bound']:.4f})")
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


# --- the backends, in lockstep -------------------------------------------------------------------

def test_serial_python_board_tracks_like_its_model():
    got, _, tr = run_emulated("serial/python")
    assert tr.clock is Clock.LOCKSTEP and tr.counters.timeouts == 0 and tr.counters.crc_errors == 0
    assert_close("serial/python", got, run_board_model(), 1.15, 1.15)


def test_serial_simavr_firmware_tracks_like_its_model():
    got, _, tr = run_emulated("serial/simavr")
    assert tr.clock is Clock.LOCKSTEP and tr.counters.timeouts == 0 and tr.counters.crc_errors == 0
    assert_close("serial/simavr", got, run_board_model(pwm_levels=255), 1.3, 1.3)


def test_can_emulated_actuators_track_like_their_model():
    got, _, tr = run_emulated("can/poll")
    assert tr.clock is Clock.LOCKSTEP and tr.counters.timeouts == 0 and tr.counters.crc_errors == 0
    assert_close("can/poll", got, run_can_model(), 1.25, 1.4)


@pytest.mark.parametrize("backend", list(BACKENDS))
def test_two_lockstep_runs_give_the_same_log(backend):
    _, a, _ = run_emulated(backend)
    _, b, _ = run_emulated(backend)
    for key in ("t", "y", "q_true", "v_true", "q_hat", "v_hat", "rho_hat", "u_cmd", "u", "flags"):
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    assert a.events == b.events


# --- the backends, paced to the wall clock ------------------------------------------------------

@pytest.mark.parametrize("backend", list(BACKENDS))
def test_each_backend_runs_to_the_end_on_the_realtime_clock(backend):
    got, log, tr = run_emulated(backend, clock="realtime", max_missed=PATIENT)
    assert tr.clock is Clock.REALTIME
    assert got["status"] == "completed" and got["ticks"] == TICKS, log.events
