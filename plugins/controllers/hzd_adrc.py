"""ADRC on the virtual constraints' outputs: eq. (13) applied to y = h(q) instead of q.

In single support the outputs obey

    y'' = L_f^2 h + L_g L_f h u = rho_y + D u,     D = H B(q),

H = dh/dq and B the input matrix of the nominal model with its stance foot pinned
(stance.py): D is the classic HZD law's decoupling matrix. Everything else -- the drift of
gravity and of the zero dynamics, the masses the nominal model gets wrong, the floor, a push --
is the lumped disturbance rho_y, estimated, not modelled: a GPI observer of eq. (10-12), the
GPI plugin's sampled-data design, runs on each output, fed the measured y = h(q_k) and the
input D u that acted, and gives y^, y^' and rho_y^. The law is eq. (13) on them:

    u = D^-1 (-k_p y^ - k_d y^' - rho_y^).

At the start and at a touchdown, where the legs swap roles and the outputs become other
functions of q, the observer starts again: from the new y, from H q^' of the coordinates'
observer for y' (at a touchdown that of the tick before it through the nominal impact map,
stance.py: the coordinates' observer has not seen the jump yet), and from the nominal drift L_f^2 h = H a + H' q^' for rho_y (q'' = a + B u
pinned), so that only what the model gets wrong is left to estimate.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from biped_adrc.api import bandwidth_poles, observer_gains

from ..observers.gpi import sampled_design
from ._hzd_outputs import OutputController, OutputGains


@dataclass(frozen=True)
class HZDADRCParams(OutputGains):
    observer_order: int = field(default=2, metadata={"help": "extension order p of the outputs' GPI observer", "unit": ""})
    observer_bandwidth: float = field(default=60.0, metadata={
        "help": "the outputs' observer poles at -observer_bandwidth (all p + 3)", "unit": "rad/s"})

    def validate(self) -> None:
        super().validate()
        if isinstance(self.observer_order, bool) or not 0 <= self.observer_order <= 6:
            raise ValueError(f"key 'observer_order' must be an integer from 0 to 6, got {self.observer_order!r}")
        if not self.observer_bandwidth > 0:
            raise ValueError(f"key 'observer_bandwidth' must be positive, got {self.observer_bandwidth}")


class HZDADRCController(OutputController):
    Params = HZDADRCParams
    name = "hzd-adrc"

    def __init__(self, params, context):
        super().__init__(params, context)
        states = params.observer_order + 3
        F, gy, gu = sampled_design(observer_gains(bandwidth_poles(params.observer_bandwidth, states)), float(context.period))
        self._F, self._gy, self._gu = F, gy[:, None], gu[:, None]
        self.reset()

    def reset(self) -> None:
        super().reset()
        self.X = None                 # (p + 3, 4): [y^, y^', rho_y^, ...] of each output
        self._stance, self._D, self._v_prev = None, None, None

    def compute(self, t, estimate, ref, g_inv):
        r = self.reference
        stance = r.stance
        q_meas = estimate.y if estimate.y is not None else estimate.q
        v = estimate.v
        if self._stance is not None and stance != self._stance:
            v = r.pinned.impact(estimate.q, self._v_prev, stance)[0]
        y, _, H, Hv = r.constraints.evaluate(q_meas, v, stance)
        a, B = r.pinned.pinned(estimate.q, v, stance)
        if self.X is None or stance != self._stance:
            self.X = np.zeros_like(self._gy * y)
            self.X[0], self.X[1], self.X[2] = y, H @ v, H @ a + Hv
        else:
            self.X = self._F @ self.X + self._gy * y + self._gu * (self._D @ self.u_prev[self.order[stance]])
        self._D, self._stance, self._v_prev = H @ B, stance, estimate.v
        y_hat, dy_hat, rho_hat = self.X[0], self.X[1], self.X[2]
        return self.to_command(np.linalg.solve(self._D, -self.kp * y_hat - self.kd * dy_hat - rho_hat), stance)
