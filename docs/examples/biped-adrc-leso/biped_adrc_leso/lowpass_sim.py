"""A simulator behind a simple sensor model (entry point ``lowpass-sim``, kind ``simulator``):
the scenario's plant read through potentiometers with an RC filter.

Each measured position follows the true one through a first-order lag of time constant
tau, sampled once a period: y_k = y_(k-1) + a (q_k - y_(k-1)), a = 1 - exp(-T / tau), the
lag's exact discretisation for a position held over the period (the first sample is q_0);
tau = 0 reads q itself. The command is held over the period while the plant integrates,
in RK4 sub-steps of ``physics_dt``, as the built-in simulator does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from biped_adrc.api import SIMULATOR, Clock, Measurement, SimulatedRobot, Transport, TransportError


@dataclass(frozen=True)
class LowPassParams:
    time_constant: float = field(default=0.002, metadata={
        "help": "the sensors' RC time constant tau; 0 = the true positions", "unit": "s"})
    physics_dt: float | None = field(default=None, metadata={
        "help": "RK4 step of the plant; none = one step per control period", "unit": "s"})

    def validate(self) -> None:
        if not (self.time_constant >= 0 and math.isfinite(self.time_constant)):
            raise ValueError(f"key 'time_constant' must be a finite number >= 0, got {self.time_constant!r}")
        if self.physics_dt is not None and not (self.physics_dt > 0 and math.isfinite(self.physics_dt)):
            raise ValueError(f"key 'physics_dt' must be a positive number of seconds, got {self.physics_dt!r}")


class LowPassSim(Transport):
    """The plant (``self.plant``), its positions through an RC filter each."""

    Params = LowPassParams
    kind = SIMULATOR

    @classmethod
    def needs_plant(cls, params) -> bool:
        return True

    def allowed_clocks(self) -> tuple[Clock, ...]:
        return (Clock.FREE,)

    def clock_note(self) -> str:
        return "this simulator runs free"

    def __init__(self, params: LowPassParams, context, plant: SimulatedRobot | None = None):
        super().__init__(params, context, plant)
        tau = params.time_constant
        self.gain = 1.0 - math.exp(-context.period / tau) if tau > 0 else None      # None: no lag
        self.physics_dt = params.physics_dt or context.period
        self._y: np.ndarray | None = None

    def on_configure(self) -> None:
        if self.plant is None:
            raise TransportError("lowpass-sim needs the scenario's plant; none was built")
        if not self.plant.stable_at(self.physics_dt):
            raise TransportError(f"an RK4 step of {self.physics_dt:g} s exceeds the stable step "
                                 f"{self.plant.max_stable_step():.3g} s of the ground model; set [transport] physics_dt")

    def on_activate(self) -> None:
        self._y = None

    def on_read(self, t: float, deadline: float | None) -> Measurement:
        plant = self.plant
        q = plant.q
        self._y = q if self.gain is None or self._y is None else self._y + self.gain * (q - self._y)
        self.counters.frames_received += 1
        return Measurement(t, self._y.copy(), q, plant.v, plant.tip_forces, plant.tip_positions)

    def on_write(self, u: np.ndarray) -> None:
        self.plant.step(u, self.period, self.physics_dt)
        self.counters.frames_sent += 1
