"""The CAN backend: one MIT-mode actuator (mini cheetah, T-motor AK series) per joint.

Every period ``write(u)`` sends each motor a pure torque command (kp = kd = 0, t_ff = u_i,
clamped to the model's torque limit) and ``read()`` returns the joint positions the motors
reported (eq. 12's output y = q; velocities are reported too but the observer does not use
them). Two ways of sampling (``sample``):

- ``poll`` (default): ``read`` first re-sends the command being held (the torque does not
  change) and waits for the replies, so y_k is the position at the tick. Two frame pairs per
  joint per period.
- ``reply``: ``read`` returns the replies to the previous ``write``, the usual MIT-protocol
  loop (one frame pair per joint per period), so y_k is the position one period old -- a
  delay the observer (eq. 12) does not model: fine at 2 ms, ruinous at the paper's 5 ms
  (docs/can.md).

A reply that has not arrived ``reply_timeout`` after its request (or by the read's deadline,
a paced loop's, if that comes first; not in poll's wait for replies still owed) is missing: its coordinate
reads NaN for that tick (the loop predicts it from the estimate), and
``max_missed`` consecutive misses of one joint, or any CAN error frame, are a lost link.
Only a fully actuated robot can be measured this way (e.g. ``robot.torso = "supported"``):
the base coordinates of a free robot have no motor to report them.

``channel`` may list several channels: one bus per group of joints, the joints split in
that many equal, consecutive groups in the actuated order (the Brat: ``["can0", "can1"]``,
one leg a bus), as a real robot spreads its motors over buses to fit its rate.

``emulate = true`` runs an :class:`ActuatorEmulator` coupled to (a copy of) the scenario's
plant in a process of its own (actuator_process.py); the host reaches it over one socket
pair per channel (pipe_bus.py) instead of a real interface (hardware-in-the-loop without
hardware). Emulated motors run in ``lockstep`` by default (framework/core/clock.py): the host
stamps every frame with its tick's time k T instead of the wall clock, the emulator moves
its plant to each frame's arrival on that clock, and a read waits for its replies -- or
until the motors have served every frame sent and every reply they sent is in, when no
reply is coming -- with no deadline but the liveness timeout. The frames are the same; only
the waiting changes. On a real interface the clock is ``realtime``.

``Measurement.t`` is k T for the k-th read since activation, on either clock (the base class
stamps it; this backend's hooks are ``on_read`` and ``on_write``).
"""

from __future__ import annotations

import math
import time
import warnings

import can
import numpy as np

from biped_adrc.api import (DEVICE, LIVENESS_TIMEOUT_S, Clock, LinkLost, Measurement, Transport, TransportError,
                            missed_limit)

from . import mit
from .actuator_process import ActuatorProcess
from .bus_load import BusLoadWarning, bus_load
from .params import CanParams
from .pipe_bus import PipeBus, recv_any, socket_pair


class CanTransport(Transport):
    """One MIT-mode motor per actuated joint, over python-can (``can.Bus``)."""

    Params = CanParams
    kind = DEVICE

    @classmethod
    def needs_plant(cls, params: CanParams) -> bool:
        return bool(params.emulate)

    def allowed_clocks(self) -> tuple[Clock, ...]:
        return (Clock.LOCKSTEP, Clock.REALTIME) if self.params.emulate else (Clock.REALTIME,)

    def clock_note(self) -> str:
        return ("emulated motors run in lockstep or in real time" if self.params.emulate
                else f"motors on '{self.params.interface}' run on the wall clock")

    def __init__(self, params: CanParams, context, plant=None):
        super().__init__(params, context, plant)
        self.limits = params.limits()
        self.m = context.m
        self.ids = tuple(params.ids) if params.ids is not None else tuple(range(1, self.m + 1))
        self.torque_limit = min(params.torque_limit or math.inf, -self.limits.t_min, self.limits.t_max)
        self.reply_timeout = params.reply_timeout if params.reply_timeout is not None else 0.5 * context.period
        self.max_missed = missed_limit(params.max_missed, context.period)
        self.direction = np.ones(self.m) if params.directions is None else np.asarray(params.directions, float)
        self.offset = np.zeros(self.m) if params.offsets is None else np.asarray(params.offsets, float)
        self.channels = (params.channel,) if isinstance(params.channel, str) else tuple(params.channel)
        self.bus = None                       # the first bus (the only one, usually)
        self.buses: list = []
        self.links: list = []                 # the emulator's socket-pair buses (kept after the run: their history)
        self.emulator = None                  # ActuatorProcess when emulating
        self.finished_emulator = None         # the last one, after cleanup (its process has ended)
        k = max(len(self.channels), 1)
        self.bus_of = tuple(j * k // self.m for j in range(self.m)) if self.m else ()
        self.bus_load = bus_load(self.m, context.period, params.bitrate, polled=params.sample == "poll", buses=k)
        # Counted here as well as in ``counters``: torque commands clamped to the limit, and
        # received frames rejected for a wrong id (also counted in counters.crc_errors, which
        # on CAN -- where the controller checks the CRC -- counts every rejected frame).
        self.clamps = 0
        self.wrong_ids = 0
        self._slot = {cid: j for j, cid in enumerate(self.ids)}
        self._coords = np.asarray(context.actuated, dtype=int)
        self._q = np.full(context.n, np.nan)
        self._missed = np.zeros(self.m, dtype=int)
        # Requests each motor has not answered yet: MIT replies carry no sequence number, so
        # this count tells a reply to the newest request from a late one (see _collect).
        self._pending = np.zeros(self.m, dtype=int)
        # Torque frames: the constant fields (p = v = kp = kd = 0) once, the torque's 12 bits
        # clamped in integer space to the codes that decode within +-torque_limit.
        L = self.limits
        self._base_word = int.from_bytes(mit.encode_command(0.0, 0.0, 0.0, 0.0, L.t_min, L), "big")
        self._t_lo, self._t_scale = L.t_min, 0xFFF / (L.t_max - L.t_min)
        self._raw_min = math.ceil((-self.torque_limit - L.t_min) * self._t_scale - 1e-9)
        self._raw_max = math.floor((self.torque_limit - L.t_min) * self._t_scale + 1e-9)
        self._held = [self._torque_frame(0.0)] * self.m
        self._sent_at = 0.0
        self._vt = 0.0                         # lockstep: the host's virtual time, stamped on each frame
        self._pending_first = False

    # --- lifecycle ---------------------------------------------------------------------
    def on_configure(self) -> None:
        ctx, p = self.context, self.params
        names = list(ctx.nominal.names)
        if self.m != ctx.n or sorted(self._coords.tolist()) != list(range(ctx.n)):
            missing = [names[i] for i in range(ctx.n) if i not in set(self._coords.tolist())]
            raise TransportError(f"the CAN backend measures joints through their motors, so every coordinate "
                                 f"needs one; {', '.join(missing)} have none. Use a fully actuated robot "
                                 "(e.g. robot.torso = \"supported\")")
        if len(self.ids) != self.m:
            raise TransportError(f"[transport] ids lists {len(self.ids)} motors for {self.m} actuated joints "
                                 f"({', '.join(names[i] for i in self._coords)})")
        if len(set(self.ids)) != self.m or not all(1 <= i <= 0xFF and i != p.host_id for i in self.ids):
            raise TransportError(f"[transport] ids must be distinct 8-bit motor ids (1..255) other than "
                                 f"host_id {p.host_id}, got {list(self.ids)}")
        for key in ("directions", "offsets"):
            value = getattr(p, key)
            if value is not None and len(value) != self.m:
                raise TransportError(f"[transport] {key} needs {self.m} values (one per joint), got {len(value)}")
        if p.emulate and self.plant is None:
            raise TransportError("emulate = true needs a simulated plant; none was built for this scenario")
        if p.emulate and p.emulator_dt > self.plant.max_stable_step():
            raise TransportError(f"emulator_dt = {p.emulator_dt:g} s exceeds the stable RK4 step "
                                 f"{self.plant.max_stable_step():.3g} s of the ground model; lower it")
        k = len(self.channels)
        if not self.channels or self.m % k or len(set(self.channels)) != k:
            raise TransportError(f"[transport] channel lists {k} buses for {self.m} joints: give distinct channels, "
                                 f"as many as divide the joints in equal groups (e.g. one per leg)")
        if self.bus_load > 1.0:
            per_bus = f"{self.m // k} joints on each of {k} buses" if k > 1 else f"{self.m} joints"
            warnings.warn(f"CAN bus overloaded: {per_bus} every {ctx.period * 1e3:g} ms "
                          f"('{p.sample}' sampling) need {self.bus_load:.0%} of {p.bitrate / 1e6:g} Mbit/s "
                          "(worst-case bit stuffing); lengthen the period, raise the bit rate, use "
                          "sample = \"reply\" or spread the joints over more buses (channel = [...])",
                          BusLoadWarning, stacklevel=2)
        if p.emulate:
            self.emulator = self.start_emulator()
        else:
            for channel in self.channels:
                try:
                    self.buses.append(can.Bus(interface=p.interface, channel=channel, bitrate=p.bitrate))
                except (can.CanError, OSError, ValueError, ImportError, NotImplementedError) as exc:
                    detail = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
                    self._shutdown_buses()
                    raise TransportError(f"cannot open CAN interface '{p.interface}' channel '{channel}': "
                                         f"{detail}") from None
        self.bus = self.buses[0]

    def start_emulator(self) -> ActuatorProcess:
        """The motors in their own process on this transport's plant, one socket pair per
        channel (the host's ends become ``links``, its buses), on its clock."""
        p = self.params
        lockstep = self.clock is Clock.LOCKSTEP
        pairs = [socket_pair() for _ in self.channels]
        try:
            emulator = ActuatorProcess(self.plant, self.ids, self.limits, [b.fileno() for _, b in pairs],
                                       self.bus_of, dt=p.emulator_dt, host_id=p.host_id, bitrate=p.bitrate,
                                       directions=self.direction.tolist(), offsets=self.offset.tolist(),
                                       lockstep=lockstep)
        except BaseException:
            for a, b in pairs:
                a.close()
                b.close()
            raise
        for _, b in pairs:
            b.close()
        stamp = (lambda: self._vt) if lockstep else time.time
        self.links = [PipeBus(a.detach(), channel=channel, clock=stamp) for (a, _), channel in zip(pairs, self.channels)]
        self.buses = list(self.links)
        return emulator

    def _shutdown_buses(self) -> None:
        for bus in self.buses:
            try:
                bus.shutdown()
            except Exception:
                pass
        self.buses = []
        self.bus = None

    def on_activate(self) -> None:
        self._drain()
        timeout = self.params.activate_timeout
        # Enter motor mode, then at once a zero-torque command: a motor may hold the last
        # command it got before its previous exit and would apply it on entry.
        self._send_all([mit.ENTER_MOTOR_MODE] * self.m)
        self._await_all(timeout, "enter motor mode")
        self._held = [self._torque_frame(0.0)] * self.m
        self._send_all(self._held)
        self._await_all(timeout, "a zero-torque command")
        self._missed[:] = 0
        self._pending[:] = 0
        self._vt = 0.0
        # 'reply' sampling: the first read returns these replies; 'poll' polls as always.
        self._pending_first = self.params.sample == "reply"

    def on_safe_stop(self) -> None:
        if not self.buses:
            return
        zero = self._torque_frame(0.0)
        self._held = [zero] * self.m
        for data in (zero, mit.EXIT_MOTOR_MODE):
            for cid in self.ids:
                try:
                    self._send(cid, data)
                except Exception:
                    pass

    def on_deactivate(self) -> None:
        try:
            for cid in self.ids:
                self._send(cid, mit.EXIT_MOTOR_MODE)
        except LinkLost:
            pass                                   # the link is gone: nothing more can be sent

    def on_cleanup(self) -> None:
        try:
            if self.emulator is not None:
                self.finished_emulator = self.emulator
                self.emulator.stop()
        finally:
            self.emulator = None
            self._shutdown_buses()

    # --- data -------------------------------------------------------------------------
    def on_read(self, t: float, deadline: float | None) -> Measurement:
        self._vt = t
        if self._pending_first:
            self._pending_first = False
        else:
            self._sample(self.reads == 0, deadline)
        if self.emulator is None:
            return Measurement(t, self._q.copy())
        true_q, true_v = self.emulator.sampled_truth()
        return Measurement(t, self._q.copy(), true_q, true_v)

    def on_write(self, u: np.ndarray) -> None:
        held = [self._torque_frame(t) for t in self.direction * np.asarray(u, dtype=float)]
        self._held = held
        self._send_all(held)

    def _sample(self, first: bool, deadline: float | None) -> None:
        """The joints' positions into ``_q``: polled, or ('reply') the answers to the last write."""
        poll = self.params.sample == "poll"
        if poll:
            self._poll()
        # The first sample has no earlier one to fall back on: it gets activation's patience.
        timeout = self.params.activate_timeout if first else self.reply_timeout
        got = self._collect(self.answer_by(self._sent_at + timeout, None if first else deadline))
        missing = [j for j in range(self.m) if j not in got]
        if missing:
            self._missing(missing, first, poll)
        self._missed[list(got)] = 0

    def _poll(self) -> None:
        """Re-send the held command (the torque does not change), for a fresh position."""
        self._drain()                     # the replies to the last write: superseded
        # A motor still owing replies (late, or lost) is polled once they are in, or after a
        # reply timeout (then they are lost): so a late reply can never pass for the answer
        # to the poll (MIT replies carry no sequence number).
        owed = np.flatnonzero(self._pending > 0)
        if owed.size:
            self._collect(self.answer_by(time.perf_counter() + self.reply_timeout, None), owed)
            self.counters.timeouts += int(self._pending[owed].sum())
            self._pending[owed] = 0
        self._send_all(self._held)

    def _missing(self, missing: list, first: bool, poll: bool) -> None:
        """Joints that did not answer this tick: NaN, counted; ``max_missed`` misses in a row
        of one joint (any, at the first read) are a lost link."""
        if self.emulator is not None:
            self.emulator.raise_ending()
        if not poll:
            # Late or lost, the replies still owed are forgotten; a late one may then pass
            # for the answer to the next command: a sample one period older.
            self._pending[missing] = 0
        self.counters.timeouts += len(missing)
        self._missed[missing] += 1
        self._q[self._coords[missing]] = np.nan
        worst = int(np.argmax(self._missed))
        if first or self._missed[worst] >= self.max_missed:
            why = f" (emulator: {self.emulator.fault})" if self.emulator and self.emulator.fault else ""
            raise LinkLost(f"motor {self.ids[worst]} ({self.context.nominal.names[self._coords[worst]]}) "
                           f"has not replied for {self._missed[worst]} period(s) on "
                           f"'{self.channels[self.bus_of[worst]]}'{why}; [transport] max_missed sets how "
                           "many make a lost link")

    def _torque_frame(self, t: float) -> bytes:
        """A pure torque command (p = v = kp = kd = 0): t clamped to +-torque_limit (counted),
        quantised so that the value the motor decodes never exceeds the limit either."""
        lim = self.torque_limit
        if not -lim <= t <= lim:                     # also NaN
            self.clamps += 1
            t = 0.0 if t != t else (lim if t > 0 else -lim)
        raw = int((t - self._t_lo) * self._t_scale + 0.5)
        raw = self._raw_min if raw < self._raw_min else self._raw_max if raw > self._raw_max else raw
        return (self._base_word | raw).to_bytes(8, "big")

    # --- frames -----------------------------------------------------------------------
    def _send(self, cid: int, data: bytes) -> None:
        j = self._slot[cid]
        try:
            self.buses[self.bus_of[j]].send(can.Message(arbitration_id=cid, data=data, is_extended_id=False))
        except can.CanError as exc:
            raise LinkLost(f"cannot send to motor {cid} on '{self.channels[self.bus_of[j]]}': {exc}") from None
        self.counters.frames_sent += 1
        self._pending[j] += 1

    def _send_all(self, frames) -> None:
        for cid, data in zip(self.ids, frames):
            self._send(cid, data)
        self._sent_at = time.perf_counter()

    def _accept(self, msg) -> tuple[int, float] | None:
        """(joint, reported position) of one of our motors' replies; None for anything else
        (counted when it was meant for the host but is malformed or from an unknown id)."""
        if msg.is_error_frame:
            raise LinkLost(f"CAN error frame on '{msg.channel or self.channels[0]}' (bus error: wiring, "
                           "termination or bit rate)")
        if msg.arbitration_id != self.params.host_id or msg.is_remote_frame:
            return None                            # not addressed to the host (another node's traffic)
        self.counters.frames_received += 1
        try:
            reply = mit.decode_reply(msg.data, self.limits)
        except mit.FrameError:
            self.counters.crc_errors += 1
            return None
        j = self._slot.get(reply.motor_id)
        if j is None:
            self.wrong_ids += 1
            self.counters.crc_errors += 1
            return None
        return j, reply.position

    def _collect(self, deadline: float | None, joints=None) -> set:
        """Those of ``joints`` (default all) whose newest request was answered by ``deadline``;
        their positions are put in ``self._q``. A motor answers in order, so a reply answers
        the newest request when it leaves none unanswered; earlier ones are late answers to
        older requests (counted in ``overruns``, never used). ``deadline`` None (lockstep):
        until every one is in or the emulator has served everything (``_served``)."""
        want = set(range(self.m)) if joints is None else set(joints)
        got: set = set()
        buses, pending = self.buses, self._pending
        give_up = time.perf_counter() + LIVENESS_TIMEOUT_S
        while want - got:
            if deadline is None:
                msg = recv_any(buses, 0.0)
                if msg is None:
                    if self._served():
                        msg = recv_any(buses, 0.0)
                        if msg is None:
                            break
                    elif self.emulator.ending() is not None:
                        break                       # no answer is coming: the caller ends the run
                    elif not self.emulator.alive:
                        raise LinkLost(f"the emulated motors are gone: their process ended "
                                       f"(exit code {self.emulator.process.poll()})")
                    elif time.perf_counter() > give_up:
                        raise LinkLost(f"the emulated motors have not answered for {LIVENESS_TIMEOUT_S:g} s (lockstep)")
                    else:
                        msg = recv_any(buses, 0.002)
                        if msg is None:
                            continue
            else:
                left = deadline - time.perf_counter()
                msg = recv_any(buses, left if left > 0 else 0.0)    # past the deadline: only what is already here
                if msg is None:
                    if left <= 0:
                        break
                    continue
            hit = self._accept(msg)
            if hit is None:
                continue
            j, p = hit
            pending[j] = max(pending[j] - 1, 0)
            if pending[j]:
                self.counters.overruns += 1
                continue
            got.add(j)
            self._q[self._coords[j]] = self.direction[j] * p + self.offset[j]
        return got & want

    def _served(self) -> bool:
        """Lockstep: the emulator has served every frame sent, and every reply it sent is in."""
        consumed, written = self.emulator.progress()
        return consumed >= self.counters.frames_sent and sum(link.received for link in self.links) >= written

    def _drain(self) -> None:
        """Consume what has arrived (the answers to earlier requests) without waiting."""
        pending = self._pending
        for bus in self.buses:
            msg = bus.recv(0.0)
            while msg is not None:
                hit = self._accept(msg)
                if hit is not None:
                    pending[hit[0]] = max(pending[hit[0]] - 1, 0)
                msg = bus.recv(0.0)

    def _await_all(self, timeout: float, what: str) -> None:
        got = self._collect(self.answer_by(time.perf_counter() + timeout, None))
        if len(got) < self.m:
            silent = [self.ids[j] for j in range(self.m) if j not in got]
            raise TransportError(f"motors {silent} did not answer {what} within {timeout:g} s on "
                                 f"'{self.params.interface}' channel '{', '.join(self.channels)}' "
                                 "(powered? ids? bit rate?)")
