"""The simulator as a transport: the loop cannot tell it from a robot.

``read`` samples the plant (joint positions only, eq. 12's output y = q), like a sensor with
optional seeded Gaussian noise, quantisation (an encoder's resolution), a delay of whole
periods and dropouts (a coordinate that reads NaN: a missed reply); ``write`` holds u over
one control period -- or, with ``command_delay_ticks``, the command of that many ticks
before, as a link that delivers it late -- while the plant integrates (RK4 sub-steps of ``physics_dt``, the paper's
fixed-step scheme of section 8). Its clock is ``free`` (no clock is read, runs are
deterministic) or, to watch a run as it happens (``simulate --meshcat``), ``realtime``:
paced by the loop, which changes when a tick runs, never what it computes.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from biped_adrc.api import SIMULATOR, Clock, Measurement, Transport, TransportError


@dataclass(frozen=True)
class SimParams:
    physics_dt: float | None = field(default=None, metadata={
        "help": "RK4 step of the plant; none = one step per control period (the paper's 5 ms)", "unit": "s"})
    noise_std: float = field(default=0.0, metadata={
        "help": "standard deviation of the Gaussian noise added to each measured position", "unit": "rad or m"})
    quantization: float = field(default=0.0, metadata={
        "help": "measured positions rounded to multiples of this (encoder resolution); 0 = none", "unit": "rad or m"})
    delay_ticks: int = field(default=0, metadata={
        "help": "each measurement is this many control periods old (the first ones repeat the initial state)"})
    command_delay_ticks: int = field(default=0, metadata={
        "help": "each command acts this many control periods after it was written (zero until then)"})
    dropout: float = field(default=0.0, metadata={
        "help": "probability that a coordinate of a measurement reads NaN (a missed reply; seeded)"})

    def validate(self) -> None:
        if self.physics_dt is not None and not (self.physics_dt > 0 and math.isfinite(self.physics_dt)):
            raise ValueError(f"key 'physics_dt' must be a positive number of seconds, got {self.physics_dt!r}")
        for key in ("noise_std", "quantization"):
            value = getattr(self, key)
            if not (value >= 0 and math.isfinite(value)):
                raise ValueError(f"key '{key}' must be a finite number >= 0, got {value!r}")
        for key in ("delay_ticks", "command_delay_ticks"):
            if getattr(self, key) < 0:
                raise ValueError(f"key '{key}' must be a whole number of periods >= 0, got {getattr(self, key)}")
        if not 0.0 <= self.dropout < 1.0:
            raise ValueError(f"key 'dropout' must be a probability in [0, 1), got {self.dropout!r}")


class SimTransport(Transport):
    """The scenario's plant (a :class:`biped_adrc.model.plant.Plant`, already reset)."""

    Params = SimParams
    kind = SIMULATOR

    @classmethod
    def needs_plant(cls, params) -> bool:
        return True

    def allowed_clocks(self) -> tuple[Clock, ...]:
        return (Clock.FREE, Clock.REALTIME)

    def clock_note(self) -> str:
        return "the simulator runs free, or paced to watch it"

    def __init__(self, params: SimParams, context, plant=None):
        super().__init__(params, context, plant)
        self._measured = self._commands = None
        self.physics_dt = float(params.physics_dt) if params.physics_dt is not None else float(context.period)
        self._rng = np.random.default_rng(context.seed)
        self._hold = self.period             # each command is held one control period

    def on_configure(self) -> None:
        if self.plant is None:
            raise TransportError("the sim transport needs a plant; none was built for this scenario")
        if self.physics_dt > self.period * (1 + 1e-9):
            raise TransportError(f"[transport] physics_dt = {self.physics_dt:g} s is longer than the control period "
                                 f"{self.period:g} s")
        if not self.plant.stable_at(self.physics_dt):
            limit = self.plant.max_stable_step()
            step = (f"[transport] physics_dt = {self.physics_dt:g} s" if self.params.physics_dt is not None else
                    f"the plant's RK4 step, one control period ([transport] control_period = {self.period:g} s),")
            raise TransportError(f"{step} exceeds the stable RK4 step {limit:.3g} s of the ground model for this "
                                 "robot (its lightest tip); set [transport] physics_dt below it or soften [contact] "
                                 "stiffness/damping")
        self._rng = np.random.default_rng(self.context.seed)   # same seed, same noise, every run
        self._dropouts = np.random.default_rng([self.context.seed, 2])     # a stream of its own

    def on_activate(self) -> None:
        p = self.params
        self._measured = deque(maxlen=p.delay_ticks + 1) if p.delay_ticks else None
        self._commands = deque([np.zeros(self.context.m)] * p.command_delay_ticks) if p.command_delay_ticks else None

    def on_read(self, t: float, deadline: float | None) -> Measurement:
        plant = self.plant
        q = plant.q
        y = q
        p = self.params
        if p.noise_std > 0.0:
            y = y + self._rng.normal(0.0, p.noise_std, q.shape)
        if p.quantization > 0.0:
            y = np.round(y / p.quantization) * p.quantization
        if self._measured is not None:             # a sample delay_ticks periods old
            self._measured.append(y)
            y = self._measured[0]
        if p.dropout > 0.0:
            lost = self._dropouts.random(q.shape) < p.dropout
            if lost.any():
                y = np.where(lost, np.nan, y)
        self.counters.frames_received += 1
        return Measurement(t, y if y is not q else q.copy(), q, plant.v, plant.tip_forces, plant.tip_positions)

    def on_write(self, u: np.ndarray) -> None:
        if self._commands is not None:             # the command of command_delay_ticks ago acts now
            self._commands.append(np.array(u, dtype=float))
            u = self._commands.popleft()
        self.plant.step(u, self._hold, self.physics_dt)
        self.counters.frames_sent += 1
