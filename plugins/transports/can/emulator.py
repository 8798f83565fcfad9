"""MIT-mode actuators on python-can's ``virtual`` bus, driving a simulated robot in real time.

Each emulated motor answers every frame addressed to it, as the motor firmware does: a mode
switch (enter / exit / set zero) or an impedance command, then one reply with its position,
velocity and applied torque. Each motor's torque

    tau = kp (p_des - p) + kd (v_des - v) + t_ff,   clamped to [t_min, t_max],

is re-evaluated at every physics step (at most ``dt``), as the motor's controller does at
its loop rate, and held in between (framework.plant.Plant, RK4 with the torque held).

Time. A frame acts at the instant it would reach the motor on a real bus: the host's send
time (the virtual bus's timestamp) plus its wire time at ``bitrate``, frames queueing behind
one another and each reply following its command (the host's id wins arbitration). The motor
samples its state and applies the command at that instant; the plant (advanced in ticks of
dt/16) is stepped to those instants, in order, so the emulated timing is the bus's,
not this process's thread scheduling. A physics thread keeps the plant following the wall
clock ``lag`` behind when no frames come. Replies are sent as soon as they are computed --
up to ``backlog`` earlier than the bus would deliver them -- except when the modelled bus is
more than ``backlog`` behind (overload): then each waits for its modelled time, and replies
come later and later, as on hardware. ``bitrate = None`` is an ideal bus (no wire time).
A frame served after the physics thread moved past its instant reads the state at service
time (``late_frames``).

Lockstep (``lockstep = True``: the ``can`` transport's ``clock = "lockstep"``). The host
stamps its frames with its virtual time (t_k = k T) instead of the wall clock, and nothing
here follows the wall clock: no physics thread, no waiting. Frames are served a round at a
time -- a round is one frame for each motor, as the host always addresses all its motors
together -- in the order they would arrive on their buses, so that frames of several buses,
which reach this process in any order, move the plant in one order only. Each served frame
and each reply is counted (``on_served``), so the host knows when no reply is coming.

The plant stays at its initial state until the first motor enters motor mode (a robot
released from its stand at that instant). Motor j (``ids[j]``) drives the plant's actuated
coordinate j; it reports ``direction_j * (q_j - offset_j) - zero_j`` (set-zero sets zero_j).

Buses. By default the motors listen on ``channel`` of python-can's in-process virtual bus;
``buses`` (with ``bus_of``, the bus index of each motor) gives them buses of the caller's --
the ends of the socket pairs (pipe_bus.py) that reach the host from the emulator's own
process (:func:`serve`), one bus per group of motors, each with its own wire time.

Fault injection for tests: ``silence`` (no replies: timeouts), ``reply_with_id`` (replies
carrying another id) and ``send_error_frame``.
"""

from __future__ import annotations

import math
import select
import threading
import time
from typing import Iterable, Sequence

import can
import numpy as np

from . import mit
from .pipe_bus import ERROR_FRAME, Frame, PipeBus

REMOTE_FRAME = 2


class ActuatorEmulator:
    """Motors ``ids`` on ``channel`` of the virtual bus, coupled to ``plant``."""

    TICKS_PER_STEP = 16

    def __init__(self, plant, ids: Sequence[int], limits: mit.Limits, channel: str = "biped-adrc",
                 dt: float = 0.001, host_id: int = 0, directions: Sequence[float] | None = None,
                 offsets: Sequence[float] | None = None, bitrate: float | None = 1_000_000,
                 lag: float = 0.003, backlog: float = 0.002, buses: Sequence[can.BusABC] | None = None,
                 bus_of: Sequence[int] | None = None, on_sample=None, lockstep: bool = False, on_served=None):
        m = len(plant.actuated)
        if len(ids) != m:
            raise ValueError(f"{len(ids)} motor ids for the plant's {m} actuated coordinates")
        if not (dt > 0 and math.isfinite(dt)):
            raise ValueError(f"dt must be a positive number of seconds, got {dt!r}")
        self.plant = plant
        self.ids = tuple(int(i) for i in ids)
        self.index = {cid: j for j, cid in enumerate(self.ids)}
        self.limits = limits
        self.channel = channel
        self.dt = float(dt)
        self.host_id = int(host_id)
        self.lag = float(lag)
        self.backlog = float(backlog)
        self.direction = np.ones(m) if directions is None else np.asarray(directions, dtype=float)
        self.offset = np.zeros(m) if offsets is None else np.asarray(offsets, dtype=float)
        self._coords = np.asarray(plant.actuated, dtype=int)
        # Wire time of a command and of a reply (worst-case bit stuffing).
        self._t_cmd = mit.frame_bits(mit.COMMAND_LENGTH) / bitrate if bitrate else 0.0
        self._t_reply = mit.frame_bits(6) / bitrate if bitrate else 0.0
        self._given = list(buses) if buses is not None else None
        self.bus_of = tuple(bus_of) if bus_of is not None else (0,) * m
        if len(self.bus_of) != m or (self._given is not None and max(self.bus_of) >= len(self._given)):
            raise ValueError(f"bus_of {list(self.bus_of)} does not give each of the {m} motors one of the buses")
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self._buses: list[can.BusABC] = []
        self.on_sample = on_sample             # called (lock held) with (wall time, q, v) at each sample
        self.lockstep = bool(lockstep)
        self.on_served = on_served             # lockstep: called with (frames served, replies sent)
        # Motor state (motor frame): mode, held command, zero offset, applied torque.
        self.enabled = np.zeros(m, dtype=bool)
        self._p_des = np.zeros(m)
        self._v_des = np.zeros(m)
        self._kp = np.zeros(m)
        self._kd = np.zeros(m)
        self._t_ff = np.zeros(m)
        self.zero = np.zeros(m)
        self.applied = np.zeros(m)             # motor-frame torque of the latest physics step
        self._u = np.zeros(m)                  # the plant's input (robot frame)
        self._impedance = False                # some motor has kp or kd != 0
        # The wall-clock instant (perf_counter) the plant state belongs to; the plant is
        # advanced in ticks of dt/16, a finite set of RK4 step sizes (the plant caches them).
        self._released = False
        self._wall = 0.0
        self._tick = self.dt / self.TICKS_PER_STEP
        self._h = [k * self._tick for k in range(self.TICKS_PER_STEP + 1)]
        self._clock_offset = 0.0               # perf_counter() - time.time()
        self._stamp = 0.0                      # lockstep: the modelled time of the reply being sent
        # Faults.
        self._silent: set[int] = set()
        self._wrong_id: dict[int, list] = {}   # id -> [id to report, replies left]
        # Statistics.
        self.steps = 0
        self.commands = 0
        self.replies = 0
        self.late_frames = 0
        self.fault: str | None = None          # why the emulated robot stopped, if it did
        # Each coordinate's true position and velocity at the instant its motor last sampled.
        self._true_q = plant.q.copy()
        self._true_v = plant.v.copy()

    # --- lifecycle ---------------------------------------------------------------------
    def start(self) -> "ActuatorEmulator":
        if self._threads:
            return self
        self._buses = self._given if self._given is not None else [can.Bus(interface="virtual", channel=self.channel)]
        self._io = [_frame_io(bus, self.host_id) for bus in self._buses]
        self._stop.clear()
        if self.lockstep:
            self._clock_offset = 0.0           # the host's stamps are virtual time already
            for bus in self._buses:
                if hasattr(bus, "clock"):      # a reply is stamped with its arrival on the modelled wire
                    bus.clock = lambda: self._stamp
            self._threads = [threading.Thread(target=self._serve_rounds, name="can-emulator-lockstep", daemon=True)]
        else:
            self._clock_offset = time.perf_counter() - time.time()
            self._threads = [threading.Thread(target=self._serve, args=(i,), name=f"can-emulator-bus-{i}", daemon=True)
                             for i in range(len(self._buses))]
            self._threads.append(threading.Thread(target=self._physics, name="can-emulator-physics", daemon=True))
        for th in self._threads:
            th.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        for th in self._threads:
            th.join(timeout=2.0)
        self._threads = []
        for bus in self._buses:
            bus.shutdown()
        self._buses = []

    def __enter__(self) -> "ActuatorEmulator":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    # --- fault injection -----------------------------------------------------------------
    def silence(self, ids: Iterable[int] | None = None) -> None:
        """Stop replying (all motors, or ``ids``); commands are still applied."""
        with self._lock:
            self._silent |= set(self.ids if ids is None else ids)

    def resume(self) -> None:
        """Undo every injected fault."""
        with self._lock:
            self._silent.clear()
            self._wrong_id.clear()

    def reply_with_id(self, motor_id: int, reported: int, count: int = 1) -> None:
        """The next ``count`` replies of ``motor_id`` carry ``reported`` in their id byte."""
        with self._lock:
            self._wrong_id[motor_id] = [int(reported), int(count)]

    def send_error_frame(self, bus: int = 0) -> None:
        """Put one CAN error frame on a bus (what a controller reports for a bus error)."""
        self._buses[bus].send(can.Message(is_error_frame=True, arbitration_id=0, is_extended_id=False, dlc=0))

    # --- observation ----------------------------------------------------------------------
    def snapshot(self) -> tuple[float, np.ndarray, np.ndarray]:
        """(plant time, q, v) as the plant stands, declared order."""
        with self._lock:
            return self.plant.t, self.plant.q, self.plant.v

    def sampled_truth(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, v), declared order: each actuated coordinate as its motor's latest reply sampled
        it -- what the replies report, before quantisation (other coordinates: at that time)."""
        with self._lock:
            return self._true_q.copy(), self._true_v.copy()

    # --- the motors' CAN side --------------------------------------------------------------
    def _serve(self, which: int) -> None:
        (recv, send), stop, clock = self._io[which], self._stop, time.perf_counter
        index, L = self.index, self.limits
        wire_free = 0.0                        # this bus's own wire
        while not stop.is_set():
            try:
                msg = recv(0.02)
            except can.CanError:
                return
            if msg is None or msg.flags & (ERROR_FRAME | REMOTE_FRAME):
                continue
            j = index.get(msg.arbitration_id)
            data = msg.data
            if j is None or len(data) != mit.COMMAND_LENGTH or self.bus_of[j] != which:
                continue                       # another node's frame
            kind = mit.special_kind(data)
            cmd = None if kind else mit.decode_command(data, L)
            # The bus: this frame reaches the motor after those before it, then its reply
            # follows; the state is sampled and the command applied at the arrival.
            arrival = max(msg.timestamp + self._clock_offset, wire_free) + self._t_cmd
            wire_free = release = arrival + self._t_reply
            wait = release - clock()
            if wait > self.backlog:
                time.sleep(wait)               # the bus is backed up: the reply comes that late
            with self._lock:
                if not self._released and kind == "enter":
                    self._released, self._wall = True, arrival
                if arrival < self._wall - self._tick:
                    self.late_frames += 1      # served after the physics moved past it
                if not self._step_to(arrival):
                    return
                reply = self._handle(j, kind, cmd)
            if reply is None:
                continue
            try:
                send(reply)
            except can.CanError:
                return

    def _serve_rounds(self) -> None:
        """Lockstep: collect a round (one frame per motor, from whichever buses), then serve it
        in the order of the frames' arrivals on their own wires (module docstring)."""
        index = self.index
        wire_free = [0.0] * len(self._buses)
        m = len(self.ids)
        round_: list = []                      # (bus, joint, message), each bus's in its order
        while not self._stop.is_set():
            msg, which = self._next_frame(0.2)
            if msg is None:
                continue
            j = index.get(msg.arbitration_id)
            if (msg.flags & (ERROR_FRAME | REMOTE_FRAME) or j is None or len(msg.data) != mit.COMMAND_LENGTH
                    or self.bus_of[j] != which):
                if self.on_served is not None:
                    self.on_served(1, 0)       # another node's frame: nothing to serve
                continue
            if any(jj == j for _, jj, _ in round_):
                self._serve_round(round_, wire_free)       # a motor addressed twice: the round was short
                round_ = []
            round_.append((which, j, msg))
            if len(round_) == m:
                if not self._serve_round(round_, wire_free):
                    return
                round_ = []

    def _next_frame(self, timeout: float):
        """(frame, bus index) of the next frame on any bus, or (None, None) after ``timeout``."""
        for _ in range(2):
            for i, (recv, _) in enumerate(self._io):
                msg = recv(0.0)
                if msg is not None:
                    return msg, i
            try:
                select.select([b.fileno() for b in self._buses], [], [], timeout)
            except (NotImplementedError, ValueError, OSError):
                time.sleep(min(timeout, 1e-3))     # a bus without a descriptor (python-can virtual)
        return None, None

    def _serve_round(self, round_: list, wire_free: list) -> bool:
        """Serve one round of frames in arrival order; False when the plant failed."""
        timed = []
        for n, (which, j, msg) in enumerate(round_):
            arrival = max(msg.timestamp, wire_free[which]) + self._t_cmd
            wire_free[which] = arrival + self._t_reply
            timed.append((arrival, which, n, j, msg))
        timed.sort(key=lambda x: x[:3])
        replies = 0
        for arrival, which, _, j, msg in timed:
            data = msg.data
            kind = mit.special_kind(data)
            cmd = None if kind else mit.decode_command(data, self.limits)
            with self._lock:
                if not self._released and kind == "enter":
                    self._released, self._wall = True, arrival
                if not self._step_to(arrival):
                    return False
                reply = self._handle(j, kind, cmd)
            if reply is not None:
                self._stamp = arrival + self._t_reply
                try:
                    self._io[which][1](reply)
                except can.CanError:
                    return False
                replies += 1
        if self.on_served is not None:
            self.on_served(len(round_), replies)
        return True

    def _handle(self, j: int, kind: str | None, cmd: mit.Command | None) -> bytes | None:
        """Apply one frame to motor j (lock held); the reply, or None when silenced."""
        self.commands += 1
        q, v = self.plant.q, self.plant.v
        c = self._coords[j]
        p = self.direction[j] * (q[c] - self.offset[j]) - self.zero[j]
        if kind == "enter":
            self.enabled[j] = True
        elif kind == "exit":
            self.enabled[j] = False
            self.applied[j] = 0.0
        elif kind == "zero":
            self.zero[j] += p
            p = 0.0
        elif self.enabled[j]:                  # commands in rest mode are ignored, as in the firmware
            self._p_des[j], self._v_des[j] = cmd.position, cmd.velocity
            if cmd.kp or cmd.kd or self._impedance:
                self._kp[j], self._kd[j] = cmd.kp, cmd.kd
                self._impedance = bool(self._kp.any() or self._kd.any())
            self._t_ff[j] = cmd.torque
        if self._impedance:
            self._update_torque()
        else:                                  # pure torques: only this motor's changes
            tau = min(max(self._t_ff[j], self.limits.t_min), self.limits.t_max) if self.enabled[j] else 0.0
            self.applied[j] = tau
            self._u[j] = self.direction[j] * tau
        motor = self.ids[j]
        if motor in self._silent:
            return None
        reported = motor
        fault = self._wrong_id.get(motor)
        if fault is not None:
            reported = fault[0]
            fault[1] -= 1
            if fault[1] <= 0:
                del self._wrong_id[motor]
        if j == 0:
            self._true_q[:], self._true_v[:] = q, v
        else:
            self._true_q[c], self._true_v[c] = q[c], v[c]
        if self.on_sample is not None:
            self.on_sample(self._wall, self._true_q, self._true_v)
        self.replies += 1
        return mit.encode_reply(reported, p, self.direction[j] * v[c], self.applied[j], self.limits)

    # --- the robot ------------------------------------------------------------------------
    def _step_to(self, until: float) -> bool:
        """``_advance``; a plant that fails (diverges) silences the motors for good: the host
        sees its replies stop, as from a robot that died. False then."""
        try:
            self._advance(until)
            return True
        except Exception as exc:
            self.fault = f"{type(exc).__name__}: {exc}"
            self._stop.set()
            return False

    def _advance(self, until: float) -> None:
        """Step the plant (lock held) from its instant up to ``until``, in steps of at most
        dt, re-evaluating each motor's torque law at every step (pure torque commands, kp = kd
        = 0 for every motor, need no re-evaluation: their torque is set by ``_handle``)."""
        if not self._released:
            return
        ticks = int(round((until - self._wall) / self._tick))
        plant, per_step = self.plant, self.TICKS_PER_STEP
        while ticks > 0:
            k = per_step if ticks >= per_step else ticks
            h = self._h[k]
            if self._impedance:
                self._update_torque()
            plant.step(self._u, h, h)
            self.steps += 1
            self._wall += h
            ticks -= k

    def _update_torque(self) -> None:
        """tau of every motor from the state now, clamped to the model; the plant's input u."""
        L, coords, direction = self.limits, self._coords, self.direction
        p = direction * (self.plant.q[coords] - self.offset) - self.zero
        tau = self._kp * (self._p_des - p) + self._kd * (self._v_des - direction * self.plant.v[coords]) + self._t_ff
        np.minimum(np.maximum(tau, L.t_min, out=tau), L.t_max, out=tau)
        tau[~self.enabled] = 0.0
        self.applied[:] = tau
        np.multiply(direction, tau, out=self._u)

    def _physics(self) -> None:
        dt, stop, clock = self.dt, self._stop, time.perf_counter
        deadline = clock()
        while not stop.is_set():
            deadline += dt
            now = clock()
            if deadline > now:
                time.sleep(deadline - now)
            else:
                deadline = now                 # fell behind: re-anchor rather than race
            with self._lock:
                if not self._step_to(clock() - self.lag):
                    return


def _frame_io(bus, host_id: int):
    """(recv(timeout) -> Frame | None, send(reply bytes)) on ``bus``: a PipeBus's own frames,
    or any python-can bus through ``can.Message``."""
    if isinstance(bus, PipeBus):
        return bus.recv_frame, lambda data: bus.send_frame(host_id, data)

    def recv(timeout):
        msg = bus.recv(timeout)
        if msg is None:
            return None
        flags = (ERROR_FRAME if msg.is_error_frame else 0) | (REMOTE_FRAME if msg.is_remote_frame else 0)
        return Frame(msg.timestamp, msg.arbitration_id, flags, bytes(msg.data))
    return recv, lambda data: bus.send(can.Message(arbitration_id=host_id, data=data, is_extended_id=False))


def serve(plant, truth, ids, limits: mit.Limits, fds: Sequence[int], bus_of: Sequence[int], **kwargs):
    """In the emulator's process (emulator_process.py): the motors on the socket-pair ends
    ``fds`` (one bus each), coupled to ``plant``; each sample is published to ``truth`` (the
    state each motor's latest reply sampled, as :meth:`ActuatorEmulator.sampled_truth`), and
    in lockstep what was served is counted there."""
    buses = [PipeBus(fd, channel=f"bus {i}", history=0) for i, fd in enumerate(fds)]    # nobody listens here
    emulator = ActuatorEmulator(plant, ids, limits, buses=buses, bus_of=bus_of, on_sample=truth.publish,
                                on_served=truth.served, **kwargs).start()
    return emulator, {"buses": len(buses)}
