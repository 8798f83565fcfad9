"""The CAN backend: MIT frame codec, the transport's lifecycle and faults, and closed loops
against emulated actuators driving the real Plant.

The emulated motors run in lockstep (framework/core/clock.py): the host stamps its frames with
its tick's time, the emulator serves them on that clock, and a read waits until every frame
sent has been served, so every count below -- frames, replies, timeouts, the tick a link is
lost at -- is exact, on any machine. Faults are injected between a tick's read and its write,
when the motors are idle. On the wall clock only a deadline's bound on a read is checked."""

import itertools
import math
import os
import time
import warnings
from pathlib import Path

import can
import numpy as np
import pytest
from faults import faults_before_write

from biped_adrc.core import loop
from biped_adrc.core.clock import Clock
from biped_adrc.core.errors import ConfigError
from biped_adrc.core.transport import LinkLost, State, TransportError
from biped_adrc.plugins.transports.can import mit
from biped_adrc.plugins.transports.can.bus_load import BusLoadWarning, bus_load
from biped_adrc.plugins.transports.can.emulator import ActuatorEmulator
from biped_adrc.plugins.transports.can.mit import frame_bits
from biped_adrc.plugins.transports.can.pipe_bus import PipeBus, socket_pair
from biped_adrc.plugins.transports.can.transport import CanTransport
from biped_adrc.run.scenario import Scenario, build

SUPPORTED = {"robot.torso": "supported", "contact.model": "none"}
_channels = itertools.count()


def _channel() -> str:
    return f"test-can-{next(_channels)}"


def _experiment(duration=1.0, transport=None, **over):
    cfg = {**SUPPORTED, "duration": duration, "actuation.limit": 65.0, **over}
    if transport is not None:
        cfg["transport"] = {"name": "can", "emulate": True, "model": "ak10-9", "channel": _channel(), **transport}
    return build(Scenario.load(None, cfg))


class Listener:
    """What a node listening on the emulated buses would have seen: the frames the host's end
    of each link sent and received (pipe_bus.py keeps them), in the order they were sent."""

    def __init__(self, transport):
        self.transport = transport

    def frames(self):
        out = [msg for link in self.transport.links for msg in link.history]
        return sorted(out, key=lambda msg: msg.timestamp)


def _tracking(log, actuated, after=0.5):
    e = np.abs(log["q_true"] - log["q_ref"])[:, actuated][log["t"] > after].max(axis=1)
    return e


# --- the MIT codec ---------------------------------------------------------------------
def test_command_and_reply_bit_layout():
    L = mit.MODELS["mini-cheetah"]
    # p = P_MAX (0xFFFF), v = V_MIN (0x000), kp = KP_MAX (0xFFF), kd = KD_MIN (0x000), t = T_MAX (0xFFF)
    data = mit.encode_command(L.p_max, L.v_min, L.kp_max, L.kd_min, L.t_max, L)
    assert data == bytes.fromhex("FFFF000FFF000FFF")
    # byte 0 id, p = P_MIN (0x0000), v = V_MAX (0xFFF), t = T_MIN (0x000)
    assert mit.encode_reply(5, L.p_min, L.v_max, L.t_min, L) == bytes.fromhex("050000FFF000")
    mid = mit.decode_reply(bytes([7, 0x80, 0x00, 0x80, 0x08, 0x00]), L)
    assert mid.motor_id == 7
    assert mid.position == pytest.approx(0.0, abs=L.p_max / 0xFFFF)
    assert mid.velocity == pytest.approx(0.0, abs=2 * L.v_max / 0xFFF)
    assert mid.torque == pytest.approx(0.0, abs=2 * L.t_max / 0xFFF)


@pytest.mark.parametrize("model", sorted(mit.MODELS))
def test_round_trips_are_within_half_a_step(model):
    L = mit.MODELS[model]
    step = mit.resolution(L)
    rng = np.random.default_rng(1)
    for _ in range(200):
        p, v, kp, kd, t = (rng.uniform(lo, hi) for lo, hi in (
            (L.p_min, L.p_max), (L.v_min, L.v_max), (L.kp_min, L.kp_max), (L.kd_min, L.kd_max), (L.t_min, L.t_max)))
        c = mit.decode_command(mit.encode_command(p, v, kp, kd, t, L), L)
        assert abs(c.position - p) <= step["position"] / 2 + 1e-12
        assert abs(c.velocity - v) <= step["velocity"] / 2 + 1e-12
        assert abs(c.kp - kp) <= step["kp"] / 2 + 1e-12
        assert abs(c.kd - kd) <= step["kd"] / 2 + 1e-12
        assert abs(c.torque - t) <= step["torque"] / 2 + 1e-12
        motor = int(rng.integers(0, 256))
        r = mit.decode_reply(mit.encode_reply(motor, p, v, t, L), L)
        assert r.motor_id == motor and r.temperature is None and r.error is None
        assert abs(r.position - p) <= step["position"] / 2 + 1e-12
        assert abs(r.velocity - v) <= step["velocity"] / 2 + 1e-12
        assert abs(r.torque - t) <= step["torque"] / 2 + 1e-12


def test_values_out_of_range_are_clamped_and_non_numbers_rejected():
    L = mit.MODELS["ak80-6"]
    c = mit.decode_command(mit.encode_command(100.0, -1e3, 1e4, -1.0, -50.0, L), L)
    assert (c.position, c.velocity, c.kp, c.kd, c.torque) == pytest.approx((L.p_max, L.v_min, L.kp_max, L.kd_min, L.t_min))
    r = mit.decode_reply(mit.encode_reply(1, -99.0, 99.0, 99.0, L), L)
    assert (r.position, r.velocity, r.torque) == pytest.approx((L.p_min, L.v_max, L.t_max))
    with pytest.raises(mit.FrameError, match="cannot encode nan"):
        mit.encode_command(0.0, 0.0, 0.0, 0.0, math.nan, L)
    with pytest.raises(mit.FrameError, match="8-bit motor id"):
        mit.encode_reply(256, 0.0, 0.0, 0.0, L)


def test_wrong_lengths_and_special_frames():
    L = mit.MODELS["ak80-6"]
    with pytest.raises(mit.FrameError, match="command frame has 8 bytes, got 6"):
        mit.decode_command(bytes(6), L)
    with pytest.raises(mit.FrameError, match="reply frame has 6 or 8 bytes, got 7"):
        mit.decode_reply(bytes(7), L)
    with pytest.raises(mit.FrameError, match="'enter'"):
        mit.decode_command(mit.ENTER_MOTOR_MODE, L)
    assert [mit.special_kind(f) for f in (mit.ENTER_MOTOR_MODE, mit.EXIT_MOTOR_MODE, mit.SET_ZERO)] == ["enter", "exit", "zero"]
    assert mit.special_kind(bytes(8)) is None
    # every field at its maximum would read as a mode switch: the encoder steps the torque down
    for raw in (0xFFC, 0xFFD, 0xFFE):
        t = L.t_min + raw * (L.t_max - L.t_min) / 0xFFF
        data = mit.encode_command(L.p_max, L.v_max, L.kp_max, L.kd_max, t, L)
        assert mit.special_kind(data) is None and data == bytes.fromhex("FFFFFFFFFFFFFFFB")
    # T-motor's 8-byte reply: temperature + 40, then an error code
    r = mit.decode_reply(mit.encode_reply(3, 1.0, 2.0, 3.0, L) + bytes([65, 2]), L)
    assert (r.motor_id, r.temperature, r.error) == (3, 25.0, 2)


def test_model_presets_and_overrides():
    L = mit.limits_for("ak10-9", t_max=30.0, t_min=None)
    assert (L.t_min, L.t_max, L.p_max, L.kp_max, L.kd_max) == (-65.0, 30.0, 12.5, 500.0, 5.0)
    assert mit.limits_for("ak80-6").t_max == 12.0 and mit.limits_for("mini-cheetah").v_max == 65.0
    with pytest.raises(ValueError, match="unknown motor model 'ak99'; known: "):
        mit.limits_for("ak99")
    with pytest.raises(ValueError, match="p_min < p_max"):
        mit.limits_for("ak80-6", p_min=20.0)


def test_bus_load_formula():
    assert frame_bits(8) == 135 and frame_bits(6) == 115     # worst-case stuffing, 11-bit id
    assert bus_load(4, 0.001, 1e6, polled=False) == pytest.approx(1.0)
    assert bus_load(4, 0.005, 1e6, polled=True) == pytest.approx(0.4)
    assert bus_load(6, 0.002, 1e6, polled=True) == pytest.approx(1.5)
    # six joints at 1 kHz: 3.0 / 1.5 on one bus, polled / reply; one leg a bus halves it
    assert bus_load(6, 0.001, 1e6, polled=True) == pytest.approx(3.0)
    assert bus_load(6, 0.001, 1e6, polled=False, buses=2) == pytest.approx(0.75)
    assert bus_load(6, 0.001, 1e6, polled=True, buses=2) == pytest.approx(1.5)
    assert bus_load(5, 0.001, 1e6, polled=False, buses=2) == pytest.approx(0.75)   # the busier bus


# --- the transport: configuration and lifecycle -------------------------------------------
def test_scenario_builds_the_transport_and_rejects_bad_keys():
    exp = _experiment(transport={"ids": [11, 12, 13, 14], "torque_limit": 20.0})
    tr = exp.transport
    assert isinstance(tr, CanTransport) and tr.clock is Clock.LOCKSTEP
    assert tr.ids == (11, 12, 13, 14) and tr.torque_limit == 20.0
    assert tr.reply_timeout == pytest.approx(0.5 * exp.context.period)
    assert tr.max_missed == 2                             # 10 ms at 200 Hz (framework/core/transport.py)
    assert _experiment(transport={"control_period": 0.001}).transport.max_missed == 10
    with pytest.raises(ConfigError, match="max_missed"):
        _experiment(transport={"max_missed": 0})
    with pytest.raises(ConfigError, match="unknown motor model"):
        _experiment(transport={"model": "ak99"})
    with pytest.raises(ConfigError, match=r"\[transport\] sample: 'sometimes' is not allowed"):
        _experiment(transport={"sample": "sometimes"})
    with pytest.raises(ConfigError, match="must contain zero"):
        _experiment(transport={"t_min": 1.0})
    with pytest.raises(ConfigError, match=r"\[transport\] directions: takes \+1 or -1 per joint"):
        _experiment(transport={"directions": [1, 2, 1, 1]})


def test_a_robot_with_unmeasured_coordinates_is_refused():
    exp = build(Scenario.load(None, {"actuation.mode": "joints", "transport": {"name": "can", "channel": _channel()}}))
    with pytest.raises(TransportError, match="x0, y0, alpha have none.*supported"):
        exp.transport.configure()
    assert exp.transport.state is State.ERROR


def test_an_interface_that_cannot_open_names_interface_and_channel():
    exp = _experiment(transport={"interface": "socketcan", "channel": "nocan7", "emulate": False})
    with pytest.raises(TransportError, match="cannot open CAN interface 'socketcan' channel 'nocan7'"):
        exp.transport.configure()


def test_activation_without_motors_times_out():
    exp = _experiment(transport={"emulate": False, "activate_timeout": 0.05})
    tr = exp.transport
    tr.configure()
    with pytest.raises(TransportError, match=r"motors \[1, 2, 3, 4\] did not answer enter motor mode within 0.05 s"):
        tr.activate()
    tr.close()
    assert tr.bus is None


def test_an_overloaded_bus_warns_and_reports_its_load():
    exp = _experiment(transport={"emulate": False, "control_period": 0.001})
    tr = exp.transport
    assert tr.bus_load == pytest.approx(2.0)                 # 4 joints polled every 1 ms at 1 Mbit/s
    with pytest.warns(BusLoadWarning, match="200% of 1 Mbit/s"):
        tr.configure()
    tr.close()


# --- the emulator on its own ----------------------------------------------------------------
class Rounds:
    """A host end of an emulator in lockstep, by hand: one frame for each motor (a round),
    stamped with the virtual time ``t``, and the replies once the round is served."""

    def __init__(self, emulator_buses: list, ids):
        self.ids = ids
        self.t = 0.0
        host_end, emu_end = socket_pair()
        self.bus = PipeBus(host_end.detach(), channel="host", clock=lambda: self.t)
        emulator_buses.append(PipeBus(emu_end.detach(), channel="motors", history=0))
        self.served = [0, 0]

    def on_served(self, consumed, written):
        self.served[0] += consumed
        self.served[1] += written

    def __call__(self, frames: list, L) -> dict:
        """Send ``frames`` (one per motor, in id order); motor id -> its decoded reply."""
        for cid, data in zip(self.ids, frames):
            self.bus.send(can.Message(arbitration_id=cid, data=data, is_extended_id=False))
        sent = len(frames) * (1 + self.rounds())
        self._rounds = self.rounds() + 1
        replies = {}
        give_up = time.monotonic() + 10.0
        while self.served[0] < sent or self.bus.received < self.served[1]:
            msg = self.bus.recv(0.01)
            if msg is not None:
                r = mit.decode_reply(msg.data, L)
                replies[r.motor_id] = r
            assert time.monotonic() < give_up, "the emulator did not serve the round"
        while (msg := self.bus.recv(0.0)) is not None:
            r = mit.decode_reply(msg.data, L)
            replies[r.motor_id] = r
        return replies

    def rounds(self) -> int:
        return getattr(self, "_rounds", 0)


def test_emulator_modes_zero_and_impedance_law():
    exp = _experiment(transport={})
    plant, L = exp.plant, mit.MODELS["ak10-9"]
    step = mit.resolution(L)
    buses: list = []
    ask = Rounds(buses, [1, 2, 3, 4])
    zero = mit.encode_command(0.0, 0.0, 0.0, 0.0, 0.0, L)
    with ActuatorEmulator(plant, [1, 2, 3, 4], L, buses=buses, lockstep=True, on_served=ask.on_served) as em:
        q0 = plant.q.copy()
        r = ask([mit.encode_command(0.0, 0.0, 0.0, 0.0, 30.0, L)] * 4, L)     # rest mode: ignored
        assert sorted(r) == [1, 2, 3, 4] and r[1].position == pytest.approx(q0[0], abs=step["position"])
        assert plant.t == 0.0 and not em.enabled.any()                         # still on its stand
        assert sorted(ask([mit.ENTER_MOTOR_MODE] * 4, L)) == [1, 2, 3, 4]
        assert em.enabled.all()
        assert ask([zero, zero, mit.SET_ZERO, zero], L)[3].position == pytest.approx(0.0, abs=step["position"])
        assert em.zero[2] == pytest.approx(plant.q[2], abs=0.01)
        # joint 1: kp (p_des - p) with p_des 0.1 rad ahead; joint 2: a law asking for 500 N m
        r = ask([zero] * 4, L)
        p1, p2 = r[1].position, r[2].position
        c1 = mit.encode_command(p1 + 0.1, 0.0, 100.0, 0.0, 0.0, L)
        c2 = mit.encode_command(p2 + 1.0, 0.0, 500.0, 0.0, 0.0, L)
        ask([c1, c2, zero, zero], L)
        ask.t += 0.002                                                         # 2 ms later
        r = ask([c1, c2, zero, zero], L)
        assert r[1].torque == pytest.approx(100.0 * (p1 + 0.1 - r[1].position), abs=0.5)
        assert r[1].torque > 5.0
        assert r[2].torque == pytest.approx(L.t_max, abs=step["torque"])      # clamped to the model
        assert plant.t > 0.0
        ask([mit.EXIT_MOTOR_MODE, zero, zero, zero], L)
        assert not em.enabled[0] and em.applied[0] == 0.0
    ask.bus.shutdown()


# --- closed loops ------------------------------------------------------------------------
def test_closed_loop_on_emulated_actuators_tracks_like_the_simulator():
    """gpi + adrc at 200 Hz on a supported-torso biped, 1 s: the same scenario on the
    simulator and on four emulated AK10-9 motors, in lockstep. The observer runs at 60 rad/s
    here: at the paper's 150 rad/s the sample-to-command delay of a poll (docs/can.md) costs
    more than the comparison below allows."""
    gains = {"observer.bandwidth": 60.0, "controller.bandwidth": 10.0}
    sim = _experiment(**gains)
    sim_err = _tracking(loop.run(sim), sim.context.actuated)
    exp = _experiment(transport={}, **gains)
    tr = exp.transport
    log = loop.run(exp)
    assert tr.state is State.UNCONFIGURED and tr.bus is None and tr.emulator is None
    assert not tr.finished_emulator.alive                  # its process has ended
    assert tr.counters.crc_errors == tr.wrong_ids == tr.clamps == tr.counters.timeouts == 0
    assert log.size == 201 and not log.events
    # Every measured position is the true one up to the 16-bit position quantisation.
    step = mit.resolution(tr.limits)["position"]
    assert np.max(np.abs(log["y"] - log["q_true"])) <= step / 2 + 1e-9
    # Close to the simulator, which has no quantisation, no sampling skew between the joints
    # and no delay from sample to command (sim: max 0.029 rad, 90th pct 0.020 rad).
    err = _tracking(log, exp.context.actuated)
    assert err.max() < 3.0 * sim_err.max() and np.percentile(err, 90) < 1.5 * np.percentile(sim_err, 90), \
        (err.max(), sim_err.max())
    # Activation (enter, zero torque), every tick a poll and a command, safe stop (zero
    # torque, exit) and deactivation (exit).
    assert tr.counters.frames_sent == 4 * (2 + 2 * 201 + 3)
    # read: activation's, every poll's, every command's but the last (no read follows it) and the stop's
    assert tr.counters.frames_received == 4 * (2 + 201 + 200)


def test_two_missing_replies_in_a_row_are_a_lost_link():
    exp = _experiment(transport={})
    tr = exp.transport
    with tr:
        assert np.all(np.isfinite(tr.read().q))
        tr.emulator.silence([3])
        tr.write(np.zeros(4))
        y = tr.read().q                                 # one miss: that joint reads NaN
        assert np.isnan(y[2]) and np.isfinite(y[[0, 1, 3]]).all()
        tr.write(np.zeros(4))
        with pytest.raises(LinkLost, match=r"motor 3 \(gamma_L\) has not replied for 2 period"):
            tr.read()
    # the first command's reply owed at the next read, the poll, then that poll's and the
    # second command's owed at the last read, and its poll
    assert tr.counters.timeouts == 1 + 1 + 2 + 1


def test_reply_sampling_sends_half_the_frames():
    exp = _experiment(duration=0.3, transport={"sample": "reply"})
    log = loop.run(exp)
    tr = exp.transport
    assert log.size == 61 and not log.events and tr.counters.timeouts == 0
    assert tr.counters.frames_sent == 4 * (2 + 61 + 3)     # activation, one command a tick, stop
    assert tr.bus_load == pytest.approx(0.2)


def _zero_torque_then_exit(frames, limits, ids):
    """True when, for every id, the last torque command before its exit frame is ~zero."""
    step = mit.resolution(limits)["torque"]
    for cid in ids:
        mine = [bytes(f.data) for f in frames if f.arbitration_id == cid]
        exits = [i for i, d in enumerate(mine) if d == mit.EXIT_MOTOR_MODE]
        if not exits:
            return False
        cmds = [d for d in mine[:exits[0]] if mit.special_kind(d) is None]
        if abs(mit.decode_command(cmds[-1], limits).torque) > step:
            return False
    return True


def _run_with_fault(max_missed, tick, fault):
    """A 0.5-s run in which ``fault(transport)`` happens before tick ``tick``'s write:
    (transport, log, the frames on the buses)."""
    exp = _experiment(duration=0.5, transport={"max_missed": max_missed})
    tr = exp.transport
    listener = Listener(tr)
    faults_before_write(exp, {tick: fault})
    log = loop.run(exp)
    return tr, log, listener.frames()


def test_missing_replies_make_a_safe_stop():
    tr, log, frames = _run_with_fault(3, 40, lambda tr: tr.emulator.silence())
    kinds = [e["kind"] for e in log.events]
    assert kinds[-1] == "safe_stop" and "has not replied for 3 period(s)" in log.events[-1]["detail"]
    # silenced before tick 40's write: ticks 41 and 42 predicted, tick 43 lost the link; the log is kept
    assert log.size == 43 and kinds.count("nan_measurement") == 2
    # per motor: tick 41, the command owed and the poll; ticks 42 and 43, the poll and command
    # before owed and the poll
    assert tr.counters.timeouts == 4 * (2 + 3 + 3)
    assert _zero_torque_then_exit(frames, tr.limits, tr.ids)


def test_an_error_frame_makes_a_safe_stop():
    tr, log, frames = _run_with_fault(4, 30, lambda tr: tr.emulator.send_error_frame())
    assert log.events[-1]["kind"] == "safe_stop" and "error frame" in log.events[-1]["detail"]
    assert log.size == 31                                   # tick 31's read met it
    assert _zero_torque_then_exit(frames, tr.limits, tr.ids)


def test_a_reply_with_a_wrong_id_is_rejected_and_counted():
    exp = _experiment(transport={"sample": "reply"})
    tr = exp.transport
    listener = Listener(tr)
    with tr:
        tr.read()
        tr.emulator.reply_with_id(2, 0x42)              # motor 2 answers the next command as 0x42
        tr.write(np.zeros(4))
        y = tr.read().q
        assert np.isnan(y[1]) and np.isfinite(y[[0, 2, 3]]).all()   # beta_R not read from it
        assert tr.wrong_ids == 1 and tr.counters.crc_errors == 1
        tr.write(np.zeros(4))
        assert np.all(np.isfinite(tr.read().q))          # the next command is answered properly
    frames = listener.frames()
    assert [f.data[0] for f in frames if f.arbitration_id == 0 and f.data[0] not in tr.ids] == [0x42]
    assert tr.counters.crc_errors == 1


def test_directions_and_offsets_map_motor_to_robot_coordinates():
    exp = _experiment(transport={"directions": [-1, 1, 1, 1], "offsets": [0.1, 0.0, 0.0, -0.2]})
    tr, L = exp.transport, mit.MODELS["ak10-9"]
    listener = Listener(tr)
    with tr:
        m = tr.read()
        tr.write(np.array([5.0, 0.0, 0.0, 5.0]))
        tr.read()
    frames = listener.frames()
    step = mit.resolution(L)
    assert np.max(np.abs(m.q - m.true_q)) <= step["position"] / 2 + 1e-9     # robot coordinates
    # each motor's replies: enter, zero torque, the first read's poll, ...; the poll's, in the
    # motor's own frame, is p = direction (q - offset)
    polled = {cid: [mit.decode_reply(f.data, L) for f in frames if f.arbitration_id == 0 and f.data[0] == cid][2]
              for cid in (1, 4)}
    assert polled[1].position == pytest.approx(-(m.true_q[0] - 0.1), abs=step["position"] / 2 + 1e-9)
    assert polled[4].position == pytest.approx(m.true_q[3] + 0.2, abs=step["position"] / 2 + 1e-9)
    sent = [mit.decode_command(f.data, L).torque for f in frames
            if f.arbitration_id in (1, 4) and mit.special_kind(f.data) is None]
    assert pytest.approx(-5.0, abs=step["torque"]) in sent and pytest.approx(5.0, abs=step["torque"]) in sent


def test_the_torque_limit_is_never_exceeded_on_the_wire():
    exp = _experiment(transport={"model": "ak80-6", "torque_limit": 10.0, "max_missed": 10**6})
    tr = exp.transport
    listener = Listener(tr)
    rng = np.random.default_rng(3)
    asked = [np.array([1e9, -1e9, np.nan, np.inf]), np.array([-np.inf, 10.0, -10.0, 10.0001]),
             *rng.normal(0.0, 30.0, (20, 4))]
    over = sum(int(np.sum(~(np.abs(u) <= 10.0))) for u in asked)
    with tr:
        for u in asked:
            tr.read()
            tr.write(u)
    frames = listener.frames()
    torques = [mit.decode_command(f.data, tr.limits).torque for f in frames
               if f.arbitration_id in tr.ids and mit.special_kind(f.data) is None]
    assert len(torques) >= 4 * len(asked)
    assert max(abs(t) for t in torques) <= 10.0
    assert max(abs(t) for t in torques) > 9.99           # the limit itself is reachable
    assert tr.clamps == over


# --- one bus a leg, and the emulator's process ------------------------------------------------
BRAT_HIL = str(Path(__file__).resolve().parents[1] / "framework" / "run" / "scenarios" / "brat_hil.toml")


def test_one_bus_a_leg_splits_the_joints_and_the_load():
    def brat(**transport):
        table = {"name": "can", "emulate": True, "control_period": 0.001, **transport}
        return build(Scenario.load(BRAT_HIL, {"duration": 0.2, "transport": table}))

    tr = brat(channel=_channel()).transport
    with pytest.warns(BusLoadWarning, match="6 joints every 1 ms \\('poll' sampling\\) need 300% of 1 Mbit/s"):
        tr.configure()
    tr.close()
    legs = [_channel(), _channel()]
    tr = brat(channel=legs, sample="reply").transport
    assert tr.bus_of == (0, 0, 0, 1, 1, 1) and tr.bus_load == pytest.approx(0.75)
    with warnings.catch_warnings():
        warnings.simplefilter("error", BusLoadWarning)        # 75 %: no warning
        tr.open()
    try:
        tr.read()
        tr.write(np.full(6, 0.1))
        m = tr.read()
        assert np.all(np.isfinite(m.q))
    finally:
        tr.close()
    frames = Listener(tr).frames()
    # every motor's frames went over its leg's bus only
    for msg in frames:
        motor = msg.arbitration_id if not msg.is_rx else msg.data[0]
        assert msg.channel == legs[(motor - 1) // 3], (motor, msg.channel)
    with pytest.raises(TransportError, match="channel lists 4 buses for 6 joints"):
        brat(channel=[_channel() for _ in range(4)]).transport.configure()
    bad = brat(channel=legs, sample="poll").transport
    with pytest.warns(BusLoadWarning, match="3 joints on each of 2 buses .* need 150%"):
        bad.configure()
    bad.close()


def test_the_emulator_process_ends_with_the_run_whatever_ends_it():
    # a lost link (every motor silenced)
    exp = _experiment(duration=0.3, transport={})
    tr = exp.transport
    faults_before_write(exp, {10: lambda tr: tr.emulator.silence()})
    log = loop.run(exp)
    assert log.events[-1]["kind"] == "safe_stop" and not tr.finished_emulator.alive
    # an exception inside the loop (a controller that fails)
    exp = _experiment(duration=0.3, transport={})
    tr = exp.transport
    calls = []

    def failing(*args):
        calls.append(1)
        if len(calls) > 5:
            raise RuntimeError("controller failed")
        return np.zeros(4)
    exp.controller.compute = failing
    with pytest.raises(RuntimeError, match="controller failed"):
        loop.run(exp)
    assert tr.finished_emulator is not None and not tr.finished_emulator.alive
    # the emulated robot dies: its replies stop, the host makes a safe stop
    exp = _experiment(duration=0.3, transport={"max_missed": 2})
    tr = exp.transport
    with tr:
        pid = tr.emulator.process.pid
        tr.read()
        tr.emulator.process.kill()
        tr.emulator.process.wait()
        with pytest.raises(LinkLost, match="cannot send to motor|the emulated motors are gone"):
            for _ in range(3):
                tr.write(np.zeros(4))
                tr.read()
    assert not tr.finished_emulator.alive
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)


def test_a_read_waits_for_replies_no_longer_than_its_deadline():
    """On the wall clock a paced loop gives each read a deadline: a late reply then costs a
    sample, not the next deadline; without one, the read waits the whole reply timeout."""
    exp = _experiment(duration=0.3, transport={"sample": "reply", "reply_timeout": 0.5, "max_missed": 10,
                                               "clock": "realtime"})
    tr = exp.transport
    with tr:
        tr.read()
        tr.emulator.silence()
        tr.write(np.zeros(4))
        before = tr.counters.timeouts
        start = time.perf_counter()
        q = tr.read(start + 0.02).q
        capped = time.perf_counter() - start
        missed = tr.counters.timeouts - before
        tr.write(np.zeros(4))
        start = time.perf_counter()
        tr.read()
        full = time.perf_counter() - start
    assert np.isnan(q).all() and missed == 4
    assert capped < 0.25 < 0.5 <= full
