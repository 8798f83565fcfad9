"""The classic HZD law (Westervelt, Grizzle & Koditschek 2003, eq. 49): input-output
linearisation of the virtual constraints' outputs on the nominal model in single support,
with a PD on y,

    u = D^-1 (-k_p y^ - k_d y^' - L_f^2 h),   L_f^2 h = H a + H' q^',   D = H B,

q'' = a + B u the stance-pinned model (stance.py), at the observer's estimate. The baseline
of hzd_adrc.py: the same outputs, gains and estimate, the drift from the model instead of
from the observer's disturbance estimate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._hzd_outputs import OutputController, OutputGains


@dataclass(frozen=True)
class HZDPDParams(OutputGains):
    pass


class HZDPDController(OutputController):
    Params = HZDPDParams
    name = "hzd-pd"

    def compute(self, t, estimate, ref, g_inv):
        r = self.reference
        stance = r.stance
        y, dy, H, Hv = r.constraints.evaluate(estimate.q, estimate.v, stance)
        a, B = r.pinned.pinned(estimate.q, estimate.v, stance)
        u_out = np.linalg.solve(H @ B, -self.kp * y - self.kd * dy - H @ a - Hv)
        return self.to_command(u_out, stance)
