"""PID on the estimated state, with anti-windup: the paper's ST+PID baseline (section 8, Fig. 4).

    nu = a* - k_p e - k_i int(e) - k_d e',   e = q-hat - q*,  e' = v-hat - v*
    u  = g_aa(x_a)^-1 nu   (model_scaling = true)   or   u = nu   (gains in N m per rad)

There is no disturbance cancellation: the integral must absorb gravity, coupling and contact.
Default gains place the closed loop of each double-integrator coordinate at (s + w)^3
(k_d = 3w, k_p = 3w^2, k_i = w^3) with the same bandwidth as the ADRC controller, so the two
differ only in how they treat the lumped disturbance. Anti-windup: conditional integration
(the integrator of a coordinate freezes while its command is saturated in the direction
the error pushes).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from biped_adrc.api import Controller

from .adrc import feedforward


@dataclass(frozen=True)
class PIDParams:
    bandwidth: float = field(default=20.0, metadata={"help": "closed-loop poles at -bandwidth (triple)", "unit": "rad/s"})
    gains: tuple[float, ...] = field(default=(), metadata={"help": "explicit [k_p, k_i, k_d] for every coordinate"})
    model_scaling: bool = field(default=True, metadata={"help": "multiply by g_aa(q)^-1 so gains are in acceleration units"})
    feedforward: str = field(default="hold", metadata={
        "help": "reference acceleration added: 'hold' (mean over the period), 'sample' (at t_k) or 'none'"})
    integral_limit: float = field(default=1.0, metadata={"help": "bound on |int(e)| per coordinate", "unit": "rad s"})

    def validate(self) -> None:
        if self.gains and len(self.gains) != 3:
            raise ValueError(f"key 'gains' needs 3 values [k_p, k_i, k_d], got {len(self.gains)}")
        if not self.bandwidth > 0:
            raise ValueError(f"key 'bandwidth' must be positive, got {self.bandwidth}")
        if self.feedforward not in ("hold", "sample", "none"):
            raise ValueError(f"key 'feedforward' = {self.feedforward!r} is not allowed; allowed: 'hold', 'sample', 'none'")
        if self.gains and min(self.gains) < 0:
            raise ValueError(f"key 'gains' must be non-negative, got {list(self.gains)}")


class PIDController(Controller):
    Params = PIDParams

    def __init__(self, params: PIDParams, context):
        super().__init__(params, context)
        w = params.bandwidth
        self.kp, self.ki, self.kd = params.gains if params.gains else (3 * w * w, w ** 3, 3 * w)
        self.act = context.actuated
        self.dt = context.period
        self.reset()

    def reset(self) -> None:
        self.integral = np.zeros(len(self.act))
        self._e = np.zeros(len(self.act))
        self._u = np.zeros(len(self.act))
        self._frozen = np.zeros(len(self.act), dtype=bool)

    def compute(self, t, estimate, ref, g_inv):
        a = self.act
        e = estimate.q[a] - ref.q[a]
        self.integral = np.where(self._frozen, self.integral, self.integral + e * self.dt)
        np.clip(self.integral, -self.params.integral_limit, self.params.integral_limit, out=self.integral)
        nu = -self.kp * e - self.ki * self.integral - self.kd * (estimate.v[a] - ref.v[a])
        if self.params.feedforward != "none":
            nu = nu + feedforward(ref, self.params.feedforward)[a]
        u = g_inv @ nu if self.params.model_scaling else nu
        self._e, self._u = e, u
        return u

    def gains(self) -> dict[str, np.ndarray]:
        m = len(self.act)
        return {name: np.full(m, float(k)) for name, k in (("kp", self.kp), ("ki", self.ki), ("kd", self.kd))}

    def saturated(self, u_applied):
        # Freeze where saturation clipped the command and the error would wind it further.
        clipped = np.abs(u_applied - self._u) > 1e-12
        self._frozen = clipped & (np.sign(self._u) == -np.sign(self._e))
